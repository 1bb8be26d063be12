#!/usr/bin/env bash
# The explicit target's ray ladder against brute force (docs/model-selection.md "The rays, against brute force").
# For prt-object under each map and target: every rung S of the ladder with --rays S (the selector's lowest order
# that meets E with the noise measured at S, its own criterion) and that model's achieved error against a
# path-traced reference (--bounces 0, 256 spp, its noise removed), then the pick of --target-error E (no --rays).
# Usage: select_ladder.sh BOUNCE OUTDIR [SHARED_ENV_DIR]; one cache (BOUNCE_CACHE_DIR=OUTDIR/cache) serves every run.
# Prints one line per run: map E S(or pick) order rays predicted noise met achieved sd. RUNGS="..." sets the rungs,
# SELECT=0 skips them; PICK=label names the pick's run (to compare two builds in one folder: RUNGS="" PICK=pick0 with the other binary).
set -u
B=$1 O=$2 ENV=${3:-../shared/data/env}
mkdir -p "$O"
export BOUNCE_CACHE_DIR="$O/cache"
SZ=64x36
num() { sed -n "s/.*\"$1\":\([^,}]*\).*/\1/p" "$2" | head -1; }
maps=("low|--env sky:sun=0" "studio|--env studio" "sun-removed|--env sky --sun auto" "apartment|--env $ENV/polyhaven_apartment_512.exr")
for mp in "${maps[@]}"; do
    name=${mp%%|*} args=${mp#*|}
    [ "${SELECT:-1}" = 1 ] || break # SELECT=0: the fixed models below only
    envarg=$(echo "$args" | sed 's/ --sun auto//')
    ref="$O/ref_$name.exr"
    [ -f "$ref" ] || "$B" render prt-object $envarg --method path --bounces 0 --spp 256 --size $SZ --out "$ref" 2>/dev/null >/dev/null
    for E in 0.05 0.02 0.01; do
        for S in ${RUNGS-64 128 256 512 1024 2048 4096} ${PICK:-pick}; do
            ra=(--rays $S); case $S in pick*) ra=() ;; esac
            j="$O/$name-$E-$S.json"
            $B render prt-object $args --method prt --target-error $E "${ra[@]}" --size $SZ --json --reference "$ref" \
                --out "$O/img.exr" --force > "$j" 2>"$O/err-$name-$E-$S.txt"
            echo "$name $E $S order $(num order "$j") rays $(num rays "$j") pred $(num predicted_error "$j") noise $(num predicted_noise "$j") met $(num predicted_meets_target "$j") achieved $(num achieved_error "$j") sd $(num achieved_error_sd "$j")"
        done
    done
done
# With ORDERS="2 3 ...": the achieved error of every order at every rung (--order n --rays S: the fixed model, no
# selection), for the cheapest model that meets E against the path tracer. One line per run: map S n achieved sd.
for mp in "${maps[@]}"; do
    [ -n "${ORDERS:-}" ] || break
    name=${mp%%|*} args=${mp#*|}
    case " ${MAPSEL:-$name} " in *" $name "*) ;; *) continue ;; esac # MAPSEL="low apartment": those maps only
    for S in ${RUNGS-64 128 256 512 1024 2048 4096}; do
        for n in $ORDERS; do
            j="$O/fixed-$name-$S-$n.json"
            $B render prt-object $args --method prt --order $n --rays $S --size $SZ --json --reference "$O/ref_$name.exr" \
                --out "$O/img.exr" --force > "$j" 2>/dev/null
            echo "fixed $name $S $n achieved $(num achieved_error "$j") sd $(num achieved_error_sd "$j")"
        done
    done
done
