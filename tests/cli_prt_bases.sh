#!/usr/bin/env bash
# render --method prt --basis zh|sg|pc from the command line (docs/bases.md "PRT in ZH, SG and PC"): each renders a
# finite image, --terms changes it, the verbose line names the basis, K and the bytes per vertex; bad or
# inapplicable values get one error line and exit code 2; --rotate turns the lighting (below). A small cube (R = 8)
# and no subdivision keep the bakes fast.
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache"
P="prt-object --method prt --size 48x27 --max-edge 0 --env sky"

expect "pc render" 0 "$B" render $P --basis pc --cube-size 8 --out "$T/pc.exr" -v
grep -q "pc basis, K = 24, shadowed transport" "$T/err"; check "pc names its basis and default K" "[ $? = 0 ]"
grep -q "96 bytes of transport per vertex" "$T/err"; check "pc's bytes per vertex" "[ $? = 0 ]"
grep -q "gpu prt.shade" "$T/err"; check "pc is shaded by the prt pass" "[ $? = 0 ]"
expect "pc K 6 (ambient cube)" 0 "$B" render $P --basis pc --cube-size 8 --terms 6 --out "$T/pc6.exr"
check "K changes the image" "! cmp -s '$T/pc.exr' '$T/pc6.exr'"
expect "sg render (nnls)" 0 "$B" render $P --basis sg --cube-size 8 --terms 12 --out "$T/sg.exr" -v
grep -q "sg basis, K = 12" "$T/err"; check "sg names its basis and K" "[ $? = 0 ]"
expect "sg render (ls)" 0 "$B" render $P --basis sg --cube-size 8 --terms 12 --fit ls --out "$T/sgls.exr"
check "the fit changes the image" "! cmp -s '$T/sg.exr' '$T/sgls.exr'"
expect "zh render" 0 "$B" render $P --basis zh --terms 2 --order 3 --rays 64 --out "$T/zh.exr" -v
grep -q "zh basis, 2 lobes at order 3" "$T/err"; check "zh names its lobes and order" "[ $? = 0 ]"
expect "zh render at order 6" 0 "$B" render $P --basis zh --terms 4 --order 6 --rays 64 --out "$T/zh6.exr" -v
grep -q "zh basis, 4 lobes at order 6" "$T/err"; check "zh fits 4 lobes at order 6" "[ $? = 0 ]"
for f in pc sg sgls zh zh6; do
    expect "$f image finite" 0 "$B" diff "$T/$f.exr" "$T/$f.exr" --json
    grep -q '"nonfinite_test": 0,' "$T/out"; check "$f has no non-finite value" "[ $? = 0 ]"
done

expect_one_error "pc K not 6 n^2" "$B" render $P --basis pc --cube-size 8 --terms 25 --out "$T/bad1.exr"
expect_one_error "pc K past the lighting block" "$B" render $P --basis pc --cube-size 8 --terms 150 --out "$T/bad2.exr"
expect_one_error "pc n not dividing R" "$B" render $P --basis pc --cube-size 8 --terms 54 --out "$T/bad3.exr"
expect_one_error "sg K past the lighting block" "$B" render $P --basis sg --terms 101 --out "$T/bad4.exr"
expect_one_error "--fit with pc" "$B" render $P --basis pc --fit ls --out "$T/bad5.exr"
expect_one_error "--fit unknown" "$B" render $P --basis sg --fit l1 --out "$T/bad6.exr"
expect_one_error "--order with sg" "$B" render $P --basis sg --order 4 --out "$T/bad7.exr"
expect_one_error "--cube-size with zh" "$B" render $P --basis zh --cube-size 8 --out "$T/bad8.exr"
expect_one_error "zh lobes past the limit" "$B" render $P --basis zh --terms 65 --out "$T/bad9.exr"
expect_one_error "glossy zh" "$B" render $P --basis zh --transport glossy --out "$T/bad10.exr"
expect_one_error "zh order past the limit" "$B" render $P --basis zh --order 11 --out "$T/bad15.exr"
expect_one_error "--shading pixel with pc" "$B" render $P --basis pc --shading pixel --out "$T/bad11.exr"
expect_one_error "--basis unknown" "$B" render $P --basis pca --out "$T/bad13.exr"
expect_one_error "interreflected pc" "$B" render $P --basis pc --transport interreflected --out "$T/bad14.exr"
check "nothing written for bad input" "! ls '$T'/bad*.exr >/dev/null 2>&1"

# ---- --rotate with sg and pc: the GPU lighting pass resamples the turned map (basis_light_project_rotated) ----------
# Yaw a about +Y takes the sky's sun from azimuth 30 to 30 - a (envmap.c: azimuth from -Z towards +X), so yaw 90 must
# render what the map generated with its sun at azimuth -60 renders (a map turned beforehand, analytically, on the
# CPU). A yaw keeps y exact (the to-map row for y is (0, 1, 0)), so every lookup stays in its lat-long row, and at
# 90 degrees on the 1024-wide map it moves by exactly 256 columns: the two cubes hold the same samples except where
# the float rounding of u (2^-24, 1e-4 of a texel) puts a sample in the neighbouring column. The dome depends on the
# row only, so such a neighbour changes nothing there; in the 20 degree sun (0.095 sr) one sample of the conversion
# weighs at most Omega_t / 8^2 = 9.8e-4 sr (a face-centre texel of R = 8, 8 x 8 samples per texel), so one such
# sample moves at most 1/97 of the sun's light, and the sun is at most all of it: relative rmse <= 1e-2. The wrong
# sign (azimuth 120) and no turn (30) move the sun by 180 and 90 degrees: far more (checked > 0.1). A sun-less sky
# is symmetric about y: any yaw leaves its rows, hence the cube and the image,
# equal up to the float rounding of the background's lookups (checked <= 1e-5). A turn of 0 is the identity matrix:
# bit for bit the render without --rotate.
R="prt-object --method prt --size 64x32 --max-edge 0 --cube-size 8"
expect "black reference" 0 "$B" env constant:0,0,0 --width 64 --out "$T/black.exr"
rmse() { "$B" diff "$1" "$2" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["rmse"])'; }
rel() { python3 -c "print(float('$(rmse "$1" "$2")') / float('$(rmse "$2" "$T/black.exr")'))"; }
le() { python3 -c "import sys; sys.exit(0 if float('$1') <= float('$2') else 1)"; }
for c in "sg --terms 12" "pc"; do
    n=${c%% *}
    expect "$n unrotated" 0 "$B" render $R --basis $c --env sky:sun=20 --out "$T/${n}_r0.exr"
    expect "$n --rotate 0,0,0" 0 "$B" render $R --basis $c --env sky:sun=20 --rotate 0,0,0 --out "$T/${n}_rz.exr"
    check "$n: --rotate 0,0,0 is bit for bit no --rotate" "cmp -s '$T/${n}_r0.exr' '$T/${n}_rz.exr'"
    expect "$n --rotate 90,0,0" 0 "$B" render $R --basis $c --env sky:sun=20 --rotate 90,0,0 --out "$T/${n}_r90.exr"
    expect "$n map turned beforehand" 0 "$B" render $R --basis $c --env sky:sun=20,azim=-60 --out "$T/${n}_m60.exr"
    expect "$n wrong sign" 0 "$B" render $R --basis $c --env sky:sun=20,azim=120 --out "$T/${n}_p120.exr"
    e=$(rel "$T/${n}_r90.exr" "$T/${n}_m60.exr"); w=$(rel "$T/${n}_p120.exr" "$T/${n}_m60.exr"); z=$(rel "$T/${n}_r0.exr" "$T/${n}_m60.exr")
    echo "  $n: yaw 90 against the turned map: relative rmse $e (wrong sign $w, unturned $z)"
    check "$n: yaw 90 = the map turned beforehand (rel rmse $e <= 1e-2)" "le '$e' 1e-2"
    check "$n: the wrong sign and no turn differ (rel rmse $w, $z > 0.1)" "le 0.1 '$w' && le 0.1 '$z'"
    expect "$n sun-less sky" 0 "$B" render $R --basis $c --env sky:illum=0 --out "$T/${n}_s0.exr"
    expect "$n sun-less sky, yaw 37" 0 "$B" render $R --basis $c --env sky:illum=0 --rotate 37,0,0 --out "$T/${n}_s37.exr"
    e=$(rel "$T/${n}_s37.exr" "$T/${n}_s0.exr")
    echo "  $n: sun-less sky, yaw 37 against no turn: relative rmse $e"
    check "$n: a yaw of the sun-less sky changes nothing (rel rmse $e <= 1e-5)" "le '$e' 1e-5"
done
finish
