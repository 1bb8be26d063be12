#!/usr/bin/env bash
# bounce view --brdf (issue 13, README "bounce view"): render --brdf's meaning in the viewer's modes. Refused with one
# line and exit 2 (before any window) where the start mode does not take the value; under Xvfb the viewer's first
# frame with --brdf gltf is render's image with the same options: rsm (glossy receivers) and raster on cornell, whose
# Lambertian materials default to lambert, and prt's glTF glossy transport on prt-object (the viewer bakes it, render
# then reads the same cache entry).
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache"
expect_one_error "view --brdf glossy (raster start)" "$B" view cornell --brdf glossy --frames 1
grep -q 'view: --brdf glossy applies to --mode prt only' "$T/err"; check "the line names --mode prt" "[ $? = 0 ]"
expect_one_error "view --mode rsm --brdf glossy" "$B" view cornell --mode rsm --brdf glossy --frames 1
expect_one_error "view --mode prt --brdf gltf --basis haar" "$B" view prt-object --mode prt --brdf gltf --basis haar --frames 1
grep -q 'view: --brdf gltf with --mode prt does not support --basis other than sh' "$T/err"; check "the line names --basis" "[ $? = 0 ]"
expect_one_error "view --brdf gltf --target-error" "$B" view prt-object --brdf gltf --target-error 0.05 --frames 1
expect_one_error "view --brdf phong" "$B" view cornell --brdf phong --frames 1
start_xvfb
Z=96x54
rel() { "$B" diff "$1" "$2" --json | sed -n 's/.*"rel_mse": \([^,]*\),.*/\1/p'; }
# The viewer draws render's frame with the same renderer and settings; only its camera differs, the orbit rebuilt in
# float (cornell: rel_mse 0 measured, cli_view_rsm; prt-object: 7e-8, cli_view_sun). TOL = 1e-6 is 14x the latter and
# far below what the BRDF changes on cornell (lambert against gltf, asserted > 10 TOL: 1.4e-3 rsm, 5.1e-4 raster
# measured 2026-12-25). The first rsm frame with temporal accumulation on is render --temporal 1's (cli_view_rsm).
TOL=1e-6
expect "view rsm --brdf gltf" 0 timeout 300 "$B" view cornell --mode rsm --brdf gltf --size $Z --frames 1 --verbose --dump "$T/v_rsm.exr"
grep 'rsm final - ' "$T/err" | tail -1 | grep -q 'receivers gltf'; check "the rsm title says receivers gltf" "[ $? = 0 ]"
expect "render rsm --brdf gltf" 0 "$B" render cornell --method rsm --brdf gltf --temporal 1 --size $Z --out "$T/r_rsm.exr"
expect "render rsm (the default: lambert)" 0 "$B" render cornell --method rsm --temporal 1 --size $Z --out "$T/r_rsm_l.exr"
a=$(rel "$T/v_rsm.exr" "$T/r_rsm.exr") far=$(rel "$T/v_rsm.exr" "$T/r_rsm_l.exr")
check "rsm: the view's first frame is render --brdf gltf's (rel_mse $a < $TOL; lambert: $far)" \
    "awk 'BEGIN { exit !($a < $TOL && $far > 10 * $TOL) }'"
expect "view raster --brdf gltf" 0 timeout 300 "$B" view cornell --brdf gltf --size $Z --frames 1 --verbose --dump "$T/v_ras.exr"
grep 'raster final - ' "$T/err" | tail -1 | grep -q 'brdf gltf'; check "the raster title says brdf gltf" "[ $? = 0 ]"
expect "render raster --brdf gltf" 0 "$B" render cornell --method raster --brdf gltf --size $Z --out "$T/r_ras.exr"
expect "render raster --brdf lambert" 0 "$B" render cornell --method raster --brdf lambert --size $Z --out "$T/r_ras_l.exr"
a=$(rel "$T/v_ras.exr" "$T/r_ras.exr") far=$(rel "$T/v_ras.exr" "$T/r_ras_l.exr")
check "raster: the view's first frame is render --brdf gltf's (rel_mse $a < $TOL; lambert: $far)" \
    "awk 'BEGIN { exit !($a < $TOL && $far > 10 * $TOL) }'"
# prt: --brdf gltf shows the glTF glossy transport at order 3 (no model chosen: render takes no default target for a
# glossy transport), baked by the viewer; T stays on it (said); render --transport glossy --brdf gltf finds the bake.
S="prt-object --env sky:sun=0"
expect "view prt --brdf gltf" 0 timeout 300 "$B" view $S --mode prt --brdf gltf --size $Z --frames 2 --keys T --verbose \
    --dump "$T/v_prt.exr"
check "the view bakes the glTF glossy transport once, chooses no model" \
    "[ \"\$(grep -c 'baking the glTF glossy transport' '$T/err')\" = 1 ] && ! grep -q 'default target' '$T/err'"
check "T is refused in one line" "[ \"\$(grep -c 'prt view: --brdf gltf shows the glossy transport only' '$T/err')\" = 1 ]"
grep 'prt final - ' "$T/err" | tail -1 | grep -q 'prt final - sh glossy L3 (loaded L3) vertex window none brdf gltf'
check "the prt title says glossy L3, brdf gltf" "[ $? = 0 ]"
expect "render prt --transport glossy --brdf gltf" 0 "$B" render $S --method prt --sun off --transport glossy --brdf gltf \
    --size $Z --out "$T/r_prt.exr"
check "render reads the view's glTF bake" "! grep -q 'baking' '$T/err'"
a=$(rel "$T/v_prt.exr" "$T/r_prt.exr")
check "prt: the view's frame is render --brdf gltf's (rel_mse $a < $TOL)" "awk 'BEGIN { exit !($a < $TOL) }'"
finish
