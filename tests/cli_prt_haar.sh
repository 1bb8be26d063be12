#!/usr/bin/env bash
# render --method prt --basis haar from the command line (docs/wavelets.md "Relighting"): it renders (baking the
# Haar transport into the cache, then reusing it), the image is finite, --rotate resamples the rotated map (a
# different image), every Haar option changes what it says, and bad or inapplicable values get one error line and
# exit code 2. A small cube (R = 8) and no subdivision keep the bakes fast.
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache"
H="prt-object --method prt --basis haar --size 48x27 --cube-size 8 --max-edge 0 --env sky"

expect "haar render" 0 "$B" render $H --out "$T/h.exr"
check "image written" "[ -s '$T/h.exr' ] && [ -s '$T/h.png' ]"
grep -q "non-finite" "$T/err"; check "no non-finite values" "[ $? != 0 ]"
expect "diff against itself" 0 "$B" diff "$T/h.exr" "$T/h.exr" --json
grep -q '"nonfinite_test": 0,' "$T/out"; check "diff counts no non-finite value" "[ $? = 0 ]"
expect "haar render again, verbose" 0 "$B" render $H --out "$T/h2.exr" -v
grep -q "baking" "$T/err"; check "the cache is reused" "[ $? != 0 ]"
check "deterministic" "cmp -s '$T/h.exr' '$T/h2.exr'"
for scope in haar.resample haar.transform haar.select prt.shade prt.draw; do
    grep -q "gpu $scope" "$T/err"; check "verbose timing names $scope" "[ $? = 0 ]"
done
grep -q "K = 6 of 384" "$T/err"; check "default K = 1 % of 6 R^2 (at least 6)" "[ $? = 0 ]"

for rule in linear magnitude area transport; do
    expect "--select $rule" 0 "$B" render $H --terms 40 --select $rule --out "$T/s_$rule.exr"
done
check "K changes the image" "! cmp -s '$T/h.exr' '$T/s_area.exr'"
check "the rule changes the image" "! cmp -s '$T/s_linear.exr' '$T/s_magnitude.exr'"
expect "all terms" 0 "$B" render $H --terms 384 --out "$T/all.exr"
expect "--rotate" 0 "$B" render $H --rotate 90,0,0 --out "$T/rot.exr"
check "a rotated map lights differently" "! cmp -s '$T/h.exr' '$T/rot.exr'"

# Interreflected Haar transport (baked on the CPU, RGB rows): its own cache, another image than shadowed, reused.
expect "haar interreflected render" 0 "$B" render $H --transport interreflected:1 --out "$T/ir.exr" -v
grep -q "baking haar interreflected" "$T/err"; check "a shadowed cache is not used for interreflected" "[ $? = 0 ]"
check "interreflection changes the image" "! cmp -s '$T/h.exr' '$T/ir.exr'"
expect "interreflected again" 0 "$B" render $H --transport interreflected:1 --out "$T/ir2.exr" -v
grep -q "baking" "$T/err"; check "the interreflected cache is reused" "[ $? != 0 ]"
check "interreflected deterministic" "cmp -s '$T/ir.exr' '$T/ir2.exr'"
# Against the path tracer with one bounce: interreflected Haar must be closer than shadowed Haar. Measured 2026-12-25:
# PSNR 23.1 dB against 18.6 dB, while two 64-spp references differ at 38 dB (their noise is ~1 % of the shadowed
# error's MSE, so it cannot close a 4.5 dB gap); asserted: at least 1 dB better.
expect "path reference, 1 bounce" 0 "$B" render prt-object --method path --bounces 1 --spp 64 --size 48x27 --env sky --out "$T/p1.exr"
psnr() { "$B" diff "$1" "$T/p1.exr" --json | sed -n 's/.*"psnr_tonemapped_db": *\([0-9.]*\).*/\1/p'; }
ps=$(psnr "$T/h.exr"); pi=$(psnr "$T/ir.exr")
echo "against path --bounces 1: shadowed haar $ps dB, interreflected haar $pi dB"
check "interreflection brings haar closer to the path tracer" "awk -v a='$pi' -v b='$ps' 'BEGIN{exit !(a > b + 1)}'"
expect_one_error "interreflected bounces out of range" "$B" render $H --transport interreflected:9 --out "$T/bad14.exr"
# interreflected:0: the shadowed rows made by the bounce bake's own closest-hit rays (on the CPU here), a cache of its
# own. Against the shadowed image (GPU-baked rows) only the two bakes' rounding may differ, plus a visibility flip where
# a ray grazes an edge (test_prt_haar_bake allows 2 % of the rows, each flip moving a vertex by about one texel of
# 384, 1/384 relative): rel_mse <= 0.02 / 384^2 = 1.4e-7, asserted < 1e-6 (interreflection itself changes it ~1e-2).
# Measured 2026-12-25 on lavapipe: 1.6e-13.
expect "haar interreflected:0 render" 0 "$B" render $H --transport interreflected:0 --out "$T/ir0.exr" -v
grep -q "baking haar interreflected" "$T/err"; check "interreflected:0 bakes its own cache" "[ $? = 0 ]"
expect "interreflected:0 against shadowed" 0 "$B" diff "$T/ir0.exr" "$T/h.exr" --json
r0=$(sed -n 's/.*"rel_mse": *\([0-9.e+-]*\).*/\1/p' "$T/out"); echo "interreflected:0 vs shadowed: rel_mse $r0"
check "interreflected:0 renders the shadowed transport" "awk -v r='$r0' 'BEGIN{exit !(r != \"\" && r < 1e-6)}'"
# The GPU bounce pass (--bake-on gpu; auto is the CPU on lavapipe): the same image as the C twin's bake to its
# rounding (test_prt_haar_bounce_gpu's row bound, 3.8e-5 relative at one bounce, and 2 % grazing rows as above:
# asserted rel_mse < 1e-6). Measured 2026-12-25 on lavapipe: bit-identical.
expect "interreflected:1 baked on the GPU" 0 "$B" render $H --transport interreflected:1 --bake-on gpu --cache "$T/irg.prth" --out "$T/irg.exr"
expect "GPU bake against the C twin's" 0 "$B" diff "$T/irg.exr" "$T/ir.exr" --json
rg=$(sed -n 's/.*"rel_mse": *\([0-9.e+-]*\).*/\1/p' "$T/out"); echo "interreflected:1 GPU vs CPU bake: rel_mse $rg"
check "the GPU bake renders as the CPU bake" "awk -v r='$rg' 'BEGIN{exit !(r != \"\" && r < 1e-6)}'"

# Bad values and options of the other basis: one line, exit 2, nothing written.
expect_one_error "--cube-size not a power of two" "$B" render $H --cube-size 24 --out "$T/bad1.exr"
expect_one_error "--cube-size out of range" "$B" render $H --cube-size 256 --out "$T/bad2.exr"
expect_one_error "--terms past 6 R^2" "$B" render $H --terms 385 --out "$T/bad3.exr"
expect_one_error "--terms below 6" "$B" render $H --terms 5 --out "$T/bad4.exr"
expect_one_error "--select unknown" "$B" render $H --select biggest --out "$T/bad5.exr"
expect_one_error "--basis unknown" "$B" render prt-object --method prt --basis pca --out "$T/bad6.exr"
expect_one_error "--order with haar" "$B" render $H --order 4 --out "$T/bad7.exr"
expect_one_error "--window with haar" "$B" render $H --window hann --out "$T/bad8.exr"
expect_one_error "--shading pixel with haar" "$B" render $H --shading pixel --out "$T/bad9.exr"
expect_one_error "glossy haar transport" "$B" render $H --transport glossy --out "$T/bad10.exr"
expect_one_error "--terms with sh" "$B" render prt-object --method prt --terms 10 --out "$T/bad11.exr"
expect_one_error "--cube-size with sh" "$B" render prt-object --method prt --cube-size 16 --out "$T/bad12.exr"
expect_one_error "--basis with raster" "$B" render prt-object --method raster --basis haar --out "$T/bad13.exr"
check "nothing written for bad input" "! ls '$T'/bad*.exr >/dev/null 2>&1"
finish
