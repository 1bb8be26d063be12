#!/usr/bin/env bash
# bounce bake and render --method prt from the command line: caches are written, reused, refused without --force,
# rebaked with a message when missing, stale or corrupt (never a crash, never a silent wrong image), and bad input
# gets one error line and exit code 2. Small bakes (few rays, order <= 3) keep it fast.
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache"
R="--size 64x36 --rays 32"

# --order 3 throughout: without it bake makes render's default bake (order 10 and its noise partner, cli_prt_noise.sh).
expect "bake to the cache folder" 0 "$B" bake prt-object --rays 32 --order 3
cache=$(ls "$T"/cache/prt/*-shadowed-*.prt 2>/dev/null | head -1)
check "cache written" "[ -s '$cache' ]"
grep -q "bytes of transport per vertex" "$T/out"; check "bake reports the size per vertex" "[ $? = 0 ]"
expect "bake again: up to date" 0 "$B" bake prt-object --rays 32 --order 3
grep -q "up to date" "$T/out"; check "second bake says up to date" "[ $? = 0 ]"
sum=$(md5sum <"$cache")
# --order 3: the bake's order (without --order, render's default model bakes at order 10 for its selector).
expect "render reuses the cache" 0 "$B" render prt-object --method prt $R --order 3 --out "$T/a.exr"
check "image written" "[ -s '$T/a.exr' ] && [ -s '$T/a.png' ]"
grep -q "baking" "$T/err"; check "no bake when the cache matches" "[ $? != 0 ]"
check "cache untouched" "[ \"\$(md5sum <'$cache')\" = '$sum' ]"
expect "render is deterministic" 0 "$B" render prt-object --method prt $R --order 3 --out "$T/b.exr"
check "same image twice" "cmp -s '$T/a.exr' '$T/b.exr'"

# Lower orders are served by a higher-order cache; a higher order is stale and rebaked with a message.
expect "order 2 from the order-3 cache" 0 "$B" render prt-object --method prt $R --order 2 --out "$T/o2.exr"
grep -q "baking" "$T/err"; check "order 2 needs no bake" "[ $? != 0 ]"
expect "order 4 rebakes" 0 "$B" render prt-object --method prt $R --order 4 --out "$T/o4.exr"
grep -q "stale (baked at order 3, order 4 asked)" "$T/err"; check "stale order is said" "[ $? = 0 ]"

# Damage to the default cache: truncated, one flipped byte, garbage. Each time a message names the problem, the
# render rebakes, writes a good image and a good cache.
for damage in truncate flip garbage; do
    case $damage in
    truncate) head -c 1000 "$cache" >"$T/tmp" && cat "$T/tmp" >"$cache" ;;
    flip) size=$(stat -c %s "$cache"); printf '\xff' | dd of="$cache" bs=1 seek=$((size / 2)) conv=notrunc status=none ;;
    garbage) head -c 5000 /dev/urandom >"$cache" ;;
    esac
    expect "render after $damage" 0 "$B" render prt-object --method prt $R --order 4 --out "$T/d_$damage.exr"
    grep -q "is corrupt" "$T/err"; check "$damage: the message says corrupt" "[ $? = 0 ]"
    check "$damage: image = the good one" "cmp -s '$T/o4.exr' '$T/d_$damage.exr'"
done
expect "render after the repairs" 0 "$B" render prt-object --method prt $R --order 4 --out "$T/r.exr"
grep -q "baking" "$T/err"; check "repaired cache is used" "[ $? != 0 ]"

# An explicit --out file: refused without --force, replaced with it; render --cache FILE uses it even with other bake
# settings (rays), and leaves a stale one untouched.
expect "bake --out" 0 "$B" bake prt-object --rays 16 --order 2 --out "$T/mine.prt"
sum=$(md5sum <"$T/mine.prt")
expect_one_error "bake --out exists" "$B" bake prt-object --rays 16 --order 2 --out "$T/mine.prt"
grep -q "force" "$T/err"; check "error names --force" "[ $? = 0 ]"
expect "render --cache FILE" 0 "$B" render prt-object --method prt --size 64x36 --order 2 --cache "$T/mine.prt" --out "$T/m.exr"
grep -q "baking" "$T/err"; check "named cache used" "[ $? != 0 ]"
expect "render --cache FILE of a lower order" 0 "$B" render prt-object --method prt --size 64x36 --order 3 --cache "$T/mine.prt" --out "$T/m3.exr"
grep -q "left as it is" "$T/err"; check "named stale cache left alone" "[ $? = 0 ]"
check "named cache untouched" "[ \"\$(md5sum <'$T/mine.prt')\" = '$sum' ]"
expect "bake --out --force" 0 "$B" bake prt-object --rays 16 --order 3 --out "$T/mine.prt" --force
check "replaced" "[ \"\$(md5sum <'$T/mine.prt')\" != '$sum' ]"
expect "bake --compact --json" 0 "$B" bake prt-object --rays 16 --order 3 --compact --json --out "$T/c.prt"
grep -q '"encoding":"f16"' "$T/out"; check "json says f16" "[ $? = 0 ]"
check "compact is smaller" "[ \$(stat -c %s '$T/c.prt') -lt \$(stat -c %s '$T/mine.prt') ]"

# Every transport and shading, with windows.
expect "unshadowed" 0 "$B" render prt-object --method prt $R --order 3 --transport unshadowed --out "$T/u.exr"
expect "interreflected:1, per pixel" 0 "$B" render prt-object --method prt --size 64x36 --rays 16 --order 3 --transport interreflected:1 --shading pixel --out "$T/i.exr"
expect "glossy order 2, hann window" 0 "$B" render prt-object --method prt --size 64x36 --rays 16 --order 2 --transport glossy --window hann --out "$T/g.exr"
expect "auto window, rotated environment" 0 "$B" render prt-object --method prt $R --order 3 --window auto --rotate 90,10,0 --out "$T/rot.exr"
check "rotation changes the image" "! cmp -s '$T/a.exr' '$T/rot.exr'"
expect "bake with subdivision and a budget" 0 "$B" bake cornell --rays 16 --max-edge 0.3 --max-vertices 2000 --out "$T/cb.prt"
grep -qE "bake mesh +[0-9]+ vertices" "$T/out"; check "bake mesh reported" "[ $? = 0 ]"

# Bad input: one line, exit 2, nothing written.
expect_one_error "bake without a scene" "$B" bake
expect_one_error "bad order" "$B" bake prt-object --order 0
expect_one_error "glossy order 6" "$B" bake prt-object --transport glossy --order 6
expect_one_error "bad transport" "$B" bake prt-object --transport nope
expect_one_error "zero rays" "$B" bake prt-object --rays 0
expect_one_error "bounces on shadowed" "$B" bake prt-object --bounces 2
expect_one_error "bad max-edge" "$B" bake prt-object --max-edge banana
expect_one_error "budget below the scene" "$B" bake prt-object --max-vertices 10 --out "$T/x.prt"
expect_one_error "out folder missing" "$B" bake prt-object --out "$T/no/such/x.prt"
expect_one_error "unknown scene" "$B" bake no-such-scene
expect_one_error "render bad transport" "$B" render prt-object --method prt $R --transport interreflected:99 --out "$T/x.exr"
expect_one_error "render bad window" "$B" render prt-object --method prt $R --window banana --out "$T/x.exr"
expect_one_error "render glossy order 7" "$B" render prt-object --method prt $R --transport glossy --order 7 --out "$T/x.exr"
check "nothing partial left behind" "[ -z \"\$(ls -A '$T' | grep -E '\\.tmp\\.|^x\\.')\" ]"

# --target-error (docs/model-selection.md): the SH order from the predicted truncation error of a bake at order 10;
# an explicit --order wins and says so; a sun the orders cannot hold is said; the accuracy is test_prt_select's.
# (0.1: at 32 rays the bake's own noise is about 0.07, which no order removes; 5 % is said to be out of reach.)
expect "--target-error, low-frequency map" 0 "$B" render prt-object --method prt $R --env sky:sun=0 --target-error 0.1 --verbose --out "$T/te.exr"
grep -q 'target-error 0.1: SH order [1-9], window [a-z0-9.:]*, 32 rays, predicted error [0-9.e-]*: truncation' "$T/err"
check "--verbose names the chosen order below 10, the rays (--rays 32 given) and the predicted error" "[ $? = 0 ]"
grep -q 'bake noise [0-9.e-]* (sd' "$T/err"; check "--verbose gives the bake noise (prt/prt_noise.h) and its sd" "[ $? = 0 ]"
expect "--target-error 0.05 at 32 rays" 0 "$B" render prt-object --method prt $R --env sky:sun=0 --target-error 0.05 --out "$T/te5.exr"
grep -q 'no SH order below 10 is predicted to meet it (order 9: .* with the bake.s noise)' "$T/err"
check "32 rays: 5 % is out of reach for the bake's noise, said" "[ $? = 0 ]"
expect "--target-error with --order" 0 "$B" render prt-object --method prt $R --env sky:sun=0 --target-error 0.05 --order 3 --verbose --out "$T/to.exr"
grep -q -- '--order 3 given: it wins over --target-error 0.05' "$T/err"; check "an explicit --order wins, said" "[ $? = 0 ]"
grep -q 'shadowed transport, order 3, ' "$T/err"; check "order 3 rendered" "[ $? = 0 ]"
expect "--target-error under a sun, --sun off" 0 "$B" render prt-object --method prt $R --env sky --sun off --target-error 0.05 --out "$T/ts.exr"
grep -q 'no SH order below 10 is predicted to meet it' "$T/err"; check "a target no order meets is said" "[ $? = 0 ]"
expect "--target-error without an environment" 0 "$B" render cornell --method prt --size 32x18 --rays 16 --target-error 0.05 --out "$T/tn.exr"
grep -q 'no light, so there is no error to predict; using order 1' "$T/err"; check "no light: said, order 1" "[ $? = 0 ]"
for e in 0 2 nan -1 x; do
    expect_one_error "prt --target-error '$e'" "$B" render prt-object --method prt $R --target-error "$e" --out "$T/x.exr"
done
expect_one_error "--target-error with --basis haar" "$B" render prt-object --method prt --size 32x18 --basis haar --target-error 0.05 --out "$T/x.exr"
expect_one_error "--target-error with glossy" "$B" render prt-object --method prt $R --transport glossy --target-error 0.05 --out "$T/x.exr"
expect_one_error "--target-error under --method raster" "$B" render cornell --method raster --size 32x18 --target-error 0.05 --out "$T/x.exr" # rsm takes it since 2026-12-25 (cli_rsm_target)

expect "bake help" 0 "$B" bake --help
for o in order transport bounces rays max-edge max-vertices seed compact out json force; do
    grep -q -- "--$o" "$T/out"; check "bake --help lists --$o" "[ $? = 0 ]"
done
expect "render help" 0 "$B" render --help
for o in order transport shading window cache rebake bake-seed; do
    grep -q -- "--$o" "$T/out"; check "render --help lists --$o" "[ $? = 0 ]"
done

# Where the bake runs (docs/prt.md "CPU path"): the CPU path writes the same file for 1 and 3 threads (the bake time,
# informative, left out by SOURCE_DATE_EPOCH); --verbose and --json say which path ran; auto takes the CPU on a CPU
# device. The GPU path agrees with it to float rounding (test_prt_bake measures that), so its file is not compared.
export SOURCE_DATE_EPOCH=1
P="prt-object --rays 16 --order 2 --max-edge 0"
expect "bake on the CPU, 1 thread" 0 "$B" bake $P --bake-on cpu --threads 1 --out "$T/cpu1.prt" --verbose
grep -q "prt bake: CPU path, 1 thread (asked" "$T/err"; check "verbose says the CPU path ran, 1 thread" "[ $? = 0 ]"
grep -q "CPU path, 1 thread$" "$T/out"; check "the summary says the CPU path" "[ $? = 0 ]"
expect "bake on the CPU, 3 threads" 0 "$B" bake $P --bake-on cpu --threads 3 --json --out "$T/cpu3.prt"
grep -q '"bake_path": *"cpu"' "$T/out" && grep -q '"threads": *3' "$T/out"; check "json: bake_path cpu, 3 threads" "[ $? = 0 ]"
check "1 and 3 threads: the same cache, byte for byte" "cmp '$T/cpu1.prt' '$T/cpu3.prt'"
# The CPU path opens no Vulkan device (docs/scale.md "Memory"): with no driver at all it bakes the same file, and
# --json reports the memory budget's parts and the process's peak.
expect "bake on the CPU with no Vulkan driver" 0 env VK_ICD_FILENAMES=/nonexistent.json "$B" bake $P --bake-on cpu --threads 1 \
    --json --out "$T/cpu-nodev.prt"
check "no Vulkan driver: the same cache, byte for byte" "cmp '$T/cpu1.prt' '$T/cpu-nodev.prt'"
python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); sys.exit(not all(j[k] > 0 for k in ("mesh_bytes","bvh_bytes","transport_bytes","peak_rss_bytes")))' "$T/out"
check "json: mesh, BVH and transport bytes and the peak memory" "[ $? = 0 ]"
expect "bake on the GPU" 0 "$B" bake $P --bake-on gpu --json --out "$T/gpu.prt"
grep -q '"bake_path": *"gpu"' "$T/out"; check "json: bake_path gpu" "[ $? = 0 ]"
expect "bake, auto" 0 "$B" bake $P --json --out "$T/auto.prt"
if "$B" devices 2>/dev/null | grep -q '^selected: .*\[cpu\]'; then
    grep -q '"bake_path": *"cpu"' "$T/out"; check "auto on a CPU device: the CPU path" "[ $? = 0 ]"
    check "auto = --bake-on cpu, byte for byte" "cmp '$T/auto.prt' '$T/cpu1.prt'"
fi
expect "render bakes on the GPU when asked" 0 "$B" render prt-object --method prt --size 32x18 --rays 16 --order 2 --bake-on gpu \
    --rebake --verbose --out "$T/bg.exr"
grep -q "prt bake: GPU path (asked" "$T/err"; check "render: verbose says the GPU path ran" "[ $? = 0 ]"
expect "render bakes on the CPU, 2 threads" 0 "$B" render prt-object --method prt --size 32x18 --rays 16 --order 2 --bake-on cpu \
    --bake-threads 2 --rebake --verbose --out "$T/bc.exr"
grep -q "prt bake: CPU path, 2 threads" "$T/err"; check "render: verbose says the CPU path ran, 2 threads" "[ $? = 0 ]"
expect_one_error "bake --bake-on tpu" "$B" bake $P --bake-on tpu --out "$T/x.prt"
expect_one_error "bake --threads 0" "$B" bake $P --threads 0 --out "$T/x.prt"
expect_one_error "bake --threads with --basis haar" "$B" bake prt-object --basis haar --threads 2 --out "$T/x.prth"
expect_one_error "render --bake-threads with --basis haar" "$B" render prt-object --method prt --size 32x18 --basis haar \
    --bake-threads 2 --out "$T/x.exr"
# Adaptive subdivision (issue 12): its own cache entry (mode and --subdiv-error in the key), served to render, more
# vertices than its coarse mesh, and not the uniform bake's entry.
expect "bake --subdiv adaptive" 0 "$B" bake prt-object --rays 16 --order 2 --subdiv adaptive --json
grep -q '"subdiv": *"adaptive"' "$T/out"; check "json: subdiv adaptive" "[ $? = 0 ]"
expect "bake --subdiv adaptive again" 0 "$B" bake prt-object --rays 16 --order 2 --subdiv adaptive
grep -q "^up to date" "$T/out"; check "the adaptive bake is cached" "[ $? = 0 ]"
expect "bake --subdiv-error 0.3" 0 "$B" bake prt-object --rays 16 --order 2 --subdiv adaptive --subdiv-error 0.3
grep -q "^up to date" "$T/out"; check "another --subdiv-error is another cache entry" "[ $? = 1 ]"
expect "render --subdiv adaptive" 0 "$B" render prt-object --method prt --size 32x18 --rays 16 --order 2 --subdiv adaptive \
    --verbose --out "$T/adapt.exr"
grep -q "shadowed transport, order 2, 0 bounces, 16 rays" "$T/err" && ! grep -q "baking shadowed" "$T/err"
check "render uses the adaptive cache" "[ $? = 0 ]"
unset SOURCE_DATE_EPOCH
finish
