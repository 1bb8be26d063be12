#!/usr/bin/env bash
# bounce view --sun auto|off (docs/prt.md "Environment decomposition"): under Xvfb on the CPU driver, the raster, prt
# and rsm modes take the sky's sun out as a shadow-mapped directional light as render --sun auto does; --verbose reports
# the decomposition once, as render does; --dump writes the last frame, which is compared with render's frame of the
# same view; bad or inapplicable values get one error line and exit code 2 (before any window).
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache" # the prt mode's bake, then render's cache hit
S="prt-object --env sky"
Z=96x54
expect_one_error "view --sun maybe" "$B" view $S --sun maybe --frames 1
expect_one_error "view --sun auto without a map" "$B" view prt-object --env none --sun auto --frames 1
start_xvfb
rel() { "$B" diff "$1" "$2" --json | sed -n 's/.*"rel_mse": \([^,]*\),.*/\1/p'; }

expect "view raster --sun auto --dump" 0 timeout 300 "$B" view $S --size $Z --sun auto --frames 3 --dump "$T/v_sun.exr" --verbose
check "frame dumped (EXR and PNG)" "[ -s '$T/v_sun.exr' ] && [ -s '$T/v_sun.png' ]"
[ "$(grep -c 'sun: map 1024x512, median luminance' "$T/err")" = 1 ]; check "the decomposition is reported once" "[ $? = 0 ]"
grep -q "sun 0: towards (0.4094, 0.5737, -0.7094) (elevation 35.01 deg), solid angle 6.72e-05 sr" "$T/err"
check "direction, elevation and solid angle as render reports them" "[ $? = 0 ]"
grep -q "illuminance 10 lux (RGB 10 10 10)" "$T/err"; check "illuminance reported" "[ $? = 0 ]"
expect "view raster --sun off --dump" 0 timeout 300 "$B" view $S --size $Z --sun off --frames 3 --dump "$T/v_off.exr" --verbose
check "--sun off: no decomposition" "! grep -q 'sun: map' '$T/err'"
expect "render raster --sun auto" 0 "$B" render $S --size $Z --method raster --sun auto --out "$T/r_sun.exr"
expect "render raster --sun off" 0 "$B" render $S --size $Z --method raster --out "$T/r_off.exr"
# The viewer draws render's frame with the same renderer, settings and lights; only its camera differs, the orbit
# rebuilt in float from the scene's camera with its own depth range: float rounding, rel_mse 7e-8 measured (raster,
# prt and rsm alike). The bound TOL = 1e-4 is 1000x that and 2000x below what the sun's light and shadow change (--sun
# off against render --sun auto: 0.42 raster, 0.20 prt), so it fails for a missing, doubled or unturned sun only.
TOL=1e-4
a=$(rel "$T/v_sun.exr" "$T/r_sun.exr") b=$(rel "$T/v_off.exr" "$T/r_sun.exr") c=$(rel "$T/v_off.exr" "$T/r_off.exr")
check "raster: view --sun auto is render --sun auto (rel_mse $a < $TOL, --sun off $b > 0.1)" "awk 'BEGIN { exit !($a < $TOL && $b > 0.1) }'"
check "raster: view --sun off is render --sun off (rel_mse $c < $TOL)" "awk 'BEGIN { exit !($c < $TOL) }'"
# The sun turns with the map: the right arrow turns it by yaw 15 degrees (sh.h's Euler angles, render's --rotate), so
# the turned view is render --rotate 15,0,0's frame, and the unturned render is far from it.
expect "view raster --sun auto, map turned" 0 timeout 300 "$B" view $S --size $Z --sun auto --frames 3 --keys '>' --dump "$T/v_rot.exr"
expect "render raster --sun auto --rotate 15,0,0" 0 "$B" render $S --size $Z --method raster --sun auto --rotate 15,0,0 --out "$T/r_rot.exr"
a=$(rel "$T/v_rot.exr" "$T/r_rot.exr") b=$(rel "$T/v_rot.exr" "$T/r_sun.exr")
check "raster: the turned view is render --rotate 15,0,0 (rel_mse $a < $TOL, unturned $b > 0.05)" "awk 'BEGIN { exit !($a < $TOL && $b > 0.05) }'"

# prt: view --order 3 bakes the fixed model's transport (order 3), render --method prt --order 3 finds it in the cache
# (without --order both would choose the model of the order-10 bake: docs/model-selection.md).
expect "view prt --sun auto --dump" 0 timeout 300 "$B" view $S --size $Z --mode prt --sun auto --order 3 --frames 3 --dump "$T/vp_sun.exr" --verbose
grep 'prt final - ' "$T/err" | tail -1 | grep -q 'sh shadowed L3 .* + sun (raster) - map sky'
check "the prt title says the sun is the raster pass's" "[ $? = 0 ]"
grep 'final - ' "$T/err" | grep -qw 'nan'; check "no nan in the prt titles" "[ $? != 0 ]"
expect "render prt --sun auto" 0 "$B" render $S --size $Z --method prt --order 3 --sun auto --out "$T/rp_sun.exr"
grep -q 'baking' "$T/err"; check "render found the view's bake" "[ $? != 0 ]"
expect "render prt --sun off" 0 "$B" render $S --size $Z --method prt --order 3 --sun off --out "$T/rp_off.exr"
a=$(rel "$T/vp_sun.exr" "$T/rp_sun.exr") b=$(rel "$T/rp_off.exr" "$T/rp_sun.exr")
check "prt: view --sun auto is render --sun auto (rel_mse $a < $TOL, --sun off $b > 0.1)" "awk 'BEGIN { exit !($a < $TOL && $b > 0.1) }'"

# rsm falls out: the sun is one of the scene's lights (an RSM and its bounce) and PRT lights with the remainder.
# The viewer accumulates the indirect light over its frames (docs/rsm-temporal.md): its third frame is render --temporal 3.
expect "view rsm --sun auto" 0 timeout 300 "$B" view $S --size $Z --mode rsm --sun auto --frames 3 --dump "$T/vm_sun.exr" --verbose
expect "render rsm --sun auto" 0 "$B" render $S --size $Z --method rsm --sun auto --temporal 3 --out "$T/rm_sun.exr"
a=$(rel "$T/vm_sun.exr" "$T/rm_sun.exr")
check "rsm: view --sun auto is render --sun auto (rel_mse $a < $TOL)" "awk 'BEGIN { exit !($a < $TOL) }'"
# Every mode under the sun through --exercise's mode cycling (prt's raster pass and sum made on entry), environment
# turns, resize, minimise and restore: validation stays silent and the last prt title still has the sun's pass.
expect "view --sun auto --exercise" 0 timeout 300 "$B" view $S --size 120x68 --mode prt --sun auto --order 3 --frames 14 --exercise --verbose
grep 'prt final - ' "$T/err" | tail -1 | grep -q '+ sun (raster) .* | raster.lighting [0-9]'
check "the prt mode draws the sun after the resize and minimise" "[ $? = 0 ]"
# E keeps the decomposed map under --sun auto (its sources' shadow maps are made for it), with a line.
expect "view --sun auto, E" 0 timeout 300 "$B" view $S --size $Z --sun auto --frames 2 --keys e
grep -q 'view: --sun auto: the map stays the one decomposed' "$T/err"; check "E says the map stays" "[ $? = 0 ]"
expect_one_error "view --dump onto an existing file" "$B" view $S --size $Z --frames 1 --dump "$T/v_sun.exr"
finish
