#!/usr/bin/env bash
# bounce bake --basis haar from the command line: the Haar cache is written to the cache folder (its own name next to
# the SH caches), reused when up to date, --out refuses to replace a file without --force, JSON summary, and bad
# values or options of the other basis get one error line and exit code 2. R = 8 keeps it fast.
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache"
H="--basis haar --cube-size 8"

expect "haar bake to the cache folder" 0 "$B" bake prt-object $H
cache=$(ls "$T"/cache/prt/*-haar-shadowed-*.prth 2>/dev/null | head -1)
check "haar cache written" "[ -s '$cache' ]"
grep -q "bytes of transport per vertex" "$T/out"; check "bake reports the size per vertex" "[ $? = 0 ]"
expect "haar bake again: up to date" 0 "$B" bake prt-object $H
grep -q "up to date" "$T/out"; check "second bake says up to date" "[ $? = 0 ]"
expect "another threshold is another cache" 0 "$B" bake prt-object $H --threshold 1e-2 --bits 8
check "two haar caches" "[ \$(ls '$T'/cache/prt/*-haar-shadowed-*.prth | wc -l) = 2 ]"
expect "unshadowed to a file, json" 0 "$B" bake prt-object $H --transport unshadowed --out "$T/u.prth" --json
grep -q '"basis":"haar"' "$T/out"; check "json names the basis" "[ $? = 0 ]"
check "file written" "[ -s '$T/u.prth' ]"
expect "an existing --out needs --force" 2 "$B" bake prt-object $H --transport unshadowed --out "$T/u.prth"
expect "--force replaces it" 0 "$B" bake prt-object $H --transport unshadowed --out "$T/u.prth" --force

# Interreflected transport (baked on the CPU): its own cache (transport and bounces in the key), RGB rows.
expect "interreflected haar bake" 0 "$B" bake prt-object $H --transport interreflected --bounces 1 --json
grep -q '"channels":3' "$T/out"; check "interreflected rows are RGB" "[ $? = 0 ]"
check "interreflected cache written" "[ \$(ls '$T'/cache/prt/*-haar-interreflected-*.prth | wc -l) = 1 ]"
expect "another bounce count is another cache" 0 "$B" bake prt-object $H --transport interreflected --bounces 2
check "two interreflected caches" "[ \$(ls '$T'/cache/prt/*-haar-interreflected-*.prth | wc -l) = 2 ]"
expect_one_error "interreflection over the memory budget" "$B" bake prt-object --basis haar --transport interreflected --cube-size 128
grep -q "the largest that fits is --cube-size" "$T/err"; check "the refusal names the largest R" "[ $? = 0 ]"
# --bake-on gpu|cpu chooses where interreflected transport is baked (the GPU bounce pass or its C twin); the summary
# says which. No subdivision keeps the GPU gather short on lavapipe.
expect "interreflected on the GPU" 0 "$B" bake prt-object $H --max-edge 0 --transport interreflected --bounces 1 --bake-on gpu \
    --out "$T/ig.prth" --json
grep -q '"bake_on":"gpu"' "$T/out"; check "the GPU bounce pass ran" "[ $? = 0 ]"
expect "interreflected on the CPU" 0 "$B" bake prt-object $H --max-edge 0 --transport interreflected --bounces 1 --bake-on cpu \
    --out "$T/ic.prth"
grep -q "on the CPU (2 threads)" "$T/out"; check "the C twin ran" "[ $? = 0 ]"

# One error line and exit 2 for each bad value, and for options of the other basis.
for bad in "--cube-size 12" "--cube-size 256" "--bits 7" "--threshold 1" "--threshold -0.5" "--transport glossy" \
           "--transport interreflected --bounces 9" "--transport shadowed --bounces 1" "--order 4" "--rays 64" "--compact" \
           "--bake-on gpu" "--transport interreflected --bake-on tpu"; do
    expect_one_error "refused: $bad" "$B" bake prt-object --basis haar $bad
done
expect "sh refuses --cube-size" 2 "$B" bake prt-object --cube-size 16
grep -q "applies to --basis haar only" "$T/err"; check "the message names the basis" "[ $? = 0 ]"
expect_one_error "unknown basis" "$B" bake prt-object --basis wave
finish
