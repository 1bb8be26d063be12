#!/usr/bin/env bash
# Shard scaling on one machine (docs/scale.md "Measured"): the one-machine bake against 1, 2 and 4 shards run through
# GNU parallel (-j JOBS, default 2), each followed by the merge; wall times of the whole command lines, medians of
# REPS runs (default 3), and a cmp of every merged cache against the one-machine one (a mismatch exits 1).
#   bench/shard_scaling.sh BOUNCE SCENE [bake options...]
#   e.g. bench/shard_scaling.sh build/bounce ../shared/data/gltf/Suzanne/glTF/Suzanne.gltf --order 5 --rays 1024
set -u
bounce=$1 scene=$2
shift 2
reps=${REPS:-3} jobs=${JOBS:-2}
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
export SOURCE_DATE_EPOCH=1 # bake time left out of the files, so that whole files compare
now() { date +%s.%N; }
median() { tr ' ' '\n' | grep . | sort -n | awk '{a[NR] = $1} END {print a[int((NR + 1) / 2)]}'; }
declare -A w
status=0
for rep in $(seq "$reps"); do
    t0=$(now)
    "$bounce" bake "$scene" "$@" --out "$dir/one.prt" --force >/dev/null 2>&1 || { echo "one-machine bake failed" >&2; exit 1; }
    w[one]+="$(echo "$(now) - $t0" | bc) "
    for n in 1 2 4; do
        rm -f "$dir"/p-*.prt
        t0=$(now)
        seq "$n" | BOUNCE_SHARD_COUNT=$n parallel --will-cite --halt now,fail=1 -j "$jobs" \
            "$bounce" bake "$scene" "$@" --shard auto --out "$dir/p-{#}.prt" >/dev/null 2>&1 || { echo "shards failed" >&2; exit 1; }
        t1=$(now)
        "$bounce" bake --merge "$dir"/p-*.prt --out "$dir/m.prt" --force >/dev/null || exit 1
        t2=$(now)
        cmp -s "$dir/m.prt" "$dir/one.prt" || { echo "$n shards: merged cache differs from the one-machine bake" >&2; status=1; }
        w[s$n]+="$(echo "$t1 - $t0" | bc) " w[m$n]+="$(echo "$t2 - $t1" | bc) "
    done
done
echo "| $(date -u +%F), $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg), medians of $reps | total | merge |"
echo "|---|---|---|"
printf '| one machine | %.2f s | - |\n' "$(echo "${w[one]}" | median)"
for n in 1 2 4; do
    s=$(echo "${w[s$n]}" | median) m=$(echo "${w[m$n]}" | median)
    printf '| %d shard%s (-j %d) + merge | %.2f s | %.3f s |\n' "$n" "$([ "$n" = 1 ] || echo s)" "$jobs" "$(echo "$s + $m" | bc)" "$m"
done
echo "cache: $(stat -c %s "$dir/one.prt") bytes"
exit $status
