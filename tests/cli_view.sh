#!/usr/bin/env bash
# bounce view under Xvfb on the CPU driver: a few frames of each built-in scene with validation on, then a run
# that cycles the modes, turns and switches the environment map (E), resizes and minimises the window; closing must
# be clean (exit 0, no validation message = not exit 3).
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache" # the modes' PRT bakes stay in the test's folder
start_xvfb
for s in cornell prt-object; do
    expect "view $s" 0 timeout 300 "$B" view "$s" --size 200x120 --frames 6
done
expect "view: modes, environment turned and switched, resize + minimise" 0 timeout 300 "$B" view cornell --size 240x136 --frames 12 --exercise --verbose
grep -q 'view: environment sky$' "$T/err"; check "E switched to the generated sky" "[ $? = 0 ]"
grep -q 'view: environment sky:sun=0$' "$T/err"; check "and on to the sun-less sky" "[ $? = 0 ]"
# The rsm mode, with PRT's environment light on the open box (a bake, resize, mode cycling).
expect "view --mode rsm" 0 timeout 300 "$B" view cornell --mode rsm --size 160x90 --frames 4 --verbose
grep -q 'rsm final - .*indirect on N 224 F 4' "$T/err"; check "the rsm title shows N and F" "[ $? = 0 ]"
# X switches the texel choice to flux importance sampling and back (render --sampling; validation silent throughout).
expect "view --mode rsm, X: flux sampling" 0 timeout 300 "$B" view cornell --mode rsm --size 160x90 --frames 6 --keys ".X..X." --verbose
check "X turns flux sampling on, then off" "[ \"\$(grep -c 'rsm view: sampling flux' '$T/err')\" = 1 ] && grep -q 'rsm view: sampling pattern$' '$T/err'"
check "the title ends with pattern sampling again" "grep -q 'rsm final - .*sampling pattern' '$T/err'"
# (--order 3: the cycling's prt mode keeps the fixed model; without it, it would bake render's default model, as below.)
expect "view --mode rsm with PRT's environment light (bake, resize, mode cycling)" 0 timeout 300 "$B" view cornell-open --mode rsm \
    --size 160x90 --frames 8 --exercise --order 3
# The prt mode: without --order it enters at the model render --method prt chooses at the default target (issue 12:
# the order-10 bake with its noise partner, said once on stderr), so a default render afterwards finds both in the
# cache; the title names the transport, the order, the map, and has no nan from the first frame's timers.
expect "view --mode prt" 0 timeout 300 "$B" view prt-object --mode prt --size 160x90 --frames 6 --verbose
grep -Eq 'prt final - sh shadowed L([1-9]|10) \(loaded L10\) vertex window (none|auto)' "$T/err"
check "the prt title shows transport, order (the chosen one of the order-10 bake), shading, window" "[ $? = 0 ]"
check "the chosen model is said once" "[ \"\$(grep -c 'prt view: the default target 0.02: SH order' '$T/err')\" = 1 ]"
grep -q 'prt final - .* - map [^ ]' "$T/err"; check "the title names the map" "[ $? = 0 ]"
grep -q 'nan' "$T/err"; check "no nan in the title" "[ $? != 0 ]"
grep -q 'O lowers the order, Shift+O raises it' "$T/err"; check "the prt mode says which way O goes" "[ $? = 0 ]"
vo=$(grep -o 'prt view: the default target 0.02: SH order [0-9]*' "$T/err" | grep -o '[0-9]*$')
expect "render --method prt (default model) after the view" 0 "$B" render prt-object --method prt --sun off --size 32x18 --out "$T/d.exr" --verbose
grep -q 'baking' "$T/err"; check "render's default model finds the view's bake and its partner" "[ $? != 0 ]"
ro=$(grep -o 'prt: the default target 0.02: SH order [0-9]*' "$T/err" | grep -o '[0-9]*$')
check "the view's order ($vo) is render's (--sun off, the view's default: $ro)" "[ -n '$vo' ] && [ '$vo' = '$ro' ]"
expect "view --order 4" 0 timeout 300 "$B" view prt-object --mode prt --size 160x90 --frames 2 --order 4 --verbose
grep -q 'prt final - sh shadowed L4 (loaded L10)' "$T/err"; check "--order 4 wins, served by the order-10 cache" "[ $? = 0 ]"
grep -q 'prt view: the default target' "$T/err"; check "--order: no model chosen" "[ $? != 0 ]"
# The prt mode in the haar basis (--keys: one key per frame): B bakes render's haar transport at R = 16 (1536
# coefficients, default K = 1 % = 15), Shift+K doubles K to 30, the arrows turn the map (resampled every frame), E
# switches it, P is refused with a line, L picks the next rule (transport), k halves K to 15; back to SH and haar again.
# The last frame's title must show the basis, K and its share, the rule and every haar pass's time, without nan.
expect "view --mode prt, haar basis" 0 timeout 300 "$B" view prt-object --mode prt --size 160x90 --cube-size 16 --frames 14 \
    --keys '.BK><^eplk.bb' --verbose
grep -q 'prt view: haar basis: the shadowed transport at R = 16' "$T/err"; check "B says what it loads or bakes" "[ $? = 0 ]"
grep -q 'prt view: haar R16 K 30 (2 % of 1536) area' "$T/err"; check "Shift+K doubled K" "[ $? = 0 ]"
grep -q 'per-pixel shading is not available in the haar basis' "$T/err"; check "P says haar is per-vertex only" "[ $? = 0 ]"
grep -q 'view: environment sky$' "$T/err"; check "E switched the map in haar mode" "[ $? = 0 ]"
title=$(grep 'prt final - ' "$T/err" | tail -1)
echo "$title" | grep -q 'prt final - haar R16 K 15 (0.98 % of 1536) transport, shadowed vertex - map sky'
check "the last title shows haar, K, its share and the rule" "[ $? = 0 ]"
for pass in haar.resample haar.transform haar.select prt.shade prt.draw; do
    echo "$title" | grep -q "| $pass [0-9]"; check "the title times $pass" "[ $? = 0 ]"
done
grep -q 'nan' "$T/err"; check "no nan in the haar titles" "[ $? != 0 ]"
[ "$(grep -c 'baking haar' "$T/err")" = 1 ]; check "one bake: the second B finds the renderer" "[ $? = 0 ]"
expect "render --basis haar --cube-size 16 after the view" 0 "$B" render prt-object --method prt --basis haar --cube-size 16 \
    --size 32x18 --out "$T/h16.exr"
grep -q 'baking' "$T/err"; check "the view's haar bake is render's cache" "[ $? != 0 ]"
# The haar basis kept through --exercise's mode cycling (prt, raster, rsm, prt), resize, minimise and restore (frames
# 11..13 are prt again, after the resize at frame 4): the cache above, so no bake; validation stays silent.
expect "view --mode prt, haar basis through mode cycling, resize and minimise" 0 timeout 300 "$B" view prt-object --mode prt \
    --size 160x90 --cube-size 16 --frames 14 --exercise --keys B --verbose
grep 'final - ' "$T/err" | tail -1 | grep -q 'prt final - haar R16 K 15 .* | prt.draw [0-9]'
check "the haar prt mode draws after the resize and minimise" "[ $? = 0 ]"
# Interreflected haar in the viewer (view --transport interreflected:B, baked on the CPU on lavapipe): B loads or
# bakes render's interreflected transport, the title names it with its bounces, and render finds the same cache.
expect "view --mode prt --transport interreflected:1, haar basis" 0 timeout 300 "$B" view prt-object --mode prt --size 160x90 \
    --cube-size 8 --transport interreflected:1 --frames 4 --keys '.B..' --verbose
grep -q 'prt view: haar basis: the interreflected transport (1 bounces, baked on the CPU) at R = 8' "$T/err"
check "B says it loads or bakes interreflected haar" "[ $? = 0 ]"
grep 'prt final - ' "$T/err" | tail -1 | grep -q 'prt final - haar R8 K 6 (1.6 % of 384) area, interreflected B1 vertex - map'
check "the title names the interreflected transport and its bounces" "[ $? = 0 ]"
grep -q 'nan' "$T/err"; check "no nan in the interreflected haar titles" "[ $? != 0 ]"
expect "render the view's interreflected haar transport" 0 "$B" render prt-object --method prt --basis haar --cube-size 8 \
    --transport interreflected:1 --size 32x18 --out "$T/ir8.exr"
grep -q 'baking' "$T/err"; check "the view's interreflected bake is render's cache" "[ $? != 0 ]"
expect "view help" 0 "$B" view --help
grep -q 'E / Shift+E next / previous environment map' "$T/out"; check "view --help lists the environment key" "[ $? = 0 ]"
# A glTF PBR scene: the raster mode picks the glTF BRDF as render does (docs/raster.md) and prefilters the map
# (validation on); runs only where ../shared has the sample.
ET="${BOUNCE_SHARED_DATA:-$(dirname "$0")/../../shared/data}/gltf-pbr/EnvironmentTest/glTF/EnvironmentTest.gltf"
if [ -f "$ET" ]; then
    expect "view EnvironmentTest: glTF raster" 0 timeout 300 "$B" view "$ET" --size 160x90 --frames 4
fi
# view --target-error E (issue 12): without --mode it starts in the prt mode, at the selector's model for E with the
# rays from the ladder (prt_model_choose: render's code path), said once; render --sun off --target-error E (the
# view's --sun default) afterwards bakes nothing and chooses the same order and rays (the sun-less sky: 5 % is met at a
# rung below the top, as in cli_prt_noise).
expect "view --target-error 0.05" 0 timeout 300 "$B" view prt-object --env sky:sun=0 --target-error 0.05 --size 160x90 --frames 3 --verbose
check "the model for 5 % is said once" "[ \"\$(grep -c 'prt view: --target-error 0.05: SH order [0-9]*, window [a-z]*, [0-9]* rays (chosen)' '$T/err')\" = 1 ]"
grep -q 'prt final - sh shadowed' "$T/err"; check "--target-error starts in the prt mode" "[ $? = 0 ]"
to=$(grep -o 'prt view: --target-error 0.05: SH order [0-9]*' "$T/err" | grep -o '[0-9]*$')
tr=$(grep -o 'prt view: --target-error 0.05: SH order [0-9]*, window [a-z]*, [0-9]* rays' "$T/err" | grep -o '[0-9]* rays' | grep -o '[0-9]*')
expect "render --target-error 0.05 --sun off after the view" 0 "$B" render prt-object --env sky:sun=0 --method prt --sun off --target-error 0.05 \
    --size 32x18 --json --out "$T/t.exr"
grep 'baking' "$T/err" >&2; check "render finds the view's pilot, bake and partner" "[ $? != 0 ]"
check "the view chose render's order and rays ($to / $tr)" \
    "[ -n '$to' ] && grep -q '\"order\":$to[,}]' '$T/out' && grep -q '\"rays\":$tr[,}]' '$T/out'"
expect "view --target-error 0.05 --order 4: --order wins" 0 timeout 300 "$B" view prt-object --target-error 0.05 --order 4 \
    --size 160x90 --frames 2 --verbose
grep -q 'it wins over --target-error' "$T/err" && grep -q 'prt final - sh shadowed L4' "$T/err"
check "--order wins over --target-error (said)" "[ $? = 0 ]"
# The prt mode chooses its model again when the map has turned (issue 12, README "bounce view"): the selector's
# choice (order, window, rays: prt_model_choose, render's code path) is made for the map as it is turned, once the map
# is at rest (8 frames or 0.3 s without a turn), so a turn of several frames chooses once, at its end, and the model is
# the one `render --rotate YAW,PITCH,0` picks; O hands the order to the user (no choice after it). The default bake
# and its partner are the ones above (the shadowed transport does not depend on the map).
# sky:sun=0 on prt-object: the default target 0.02 takes SH order 4 as the map is (predicted 0.0141) and order 6 with
# the map pitched 90 degrees (measured 2026-12-25: the sky's horizon band then runs through the object's poles), so
# the start's model would miss the target on the turned map.
S="prt-object --env sky:sun=0"
Z=96x54
rel() { "$B" diff "$1" "$2" --json | sed -n 's/.*"rel_mse": \([^,]*\),.*/\1/p'; }
chosen() { sed -n "s/.*prt view: $1the default target 0.02: SH order \([0-9]*\), window \([a-z]*\), \([0-9]*\) rays.*/\1 \2 \3/p" "$T/err"; }
said() { sed -n 's/.*prt: the default target 0.02: SH order \([0-9]*\), window \([a-z]*\), \([0-9]*\) rays.*/\1 \2 \3/p' "$T/err"; }
# Six up arrows (pitch +15 each, one a frame: the map never rests between them), then 10 frames at rest.
expect "view prt, the map pitched 6 x 15 degrees, then at rest" 0 timeout 300 "$B" view $S --mode prt --size $Z --frames 17 \
    --keys '.^^^^^^' --verbose --dump "$T/v90.exr"
start=$(chosen '') again=$(chosen 'the map at yaw 0, pitch 90 (render --rotate 0,90,0): ')
check "the start's model is chosen once ($start)" "[ \"\$(grep -c 'prt view: the default target 0.02: SH order' '$T/err')\" = 1 ]"
check "the turn chooses once, at rest, for pitch 90 ($again)" \
    "[ \"\$(grep -c 'prt view: the map at .*SH order' '$T/err')\" = 1 ] && [ -n '$again' ]"
check "the turned model is not the start's ($start -> $again)" "[ '$start' != '$again' ]"
ao=${again%% *}
grep 'prt final - ' "$T/err" | tail -1 | grep -q "prt final - sh shadowed L$ao (loaded L10) vertex window [a-z]*, chosen for 0.02 (predicted 0"
check "the last title shows the new order and the target it was chosen for" "[ $? = 0 ]"
grep -q 'map turned: again at rest' "$T/err"; check "a title while the turn waits says so" "[ $? = 0 ]"
check "no nan in the titles" "! grep -q nan '$T/err'"
expect "render --rotate 0,90,0 after the view" 0 "$B" render $S --method prt --sun off --rotate 0,90,0 --size $Z --verbose \
    --out "$T/r90.exr"
check "render bakes nothing (the view's bake and partner)" "! grep -q 'baking' '$T/err'"
r90=$(said)
check "the view's model after the turn is render's for the rotation ($again = $r90)" "[ -n '$r90' ] && [ '$again' = '$r90' ]"
# The frame after the choice against render's: the same renderer, transport, order, window and lighting; only the
# camera differs, rebuilt in float from the scene's (3e-13 measured here, 7e-8 in cli_view_sun). TOL = 1e-6 is 14x
# the latter and far below what the order changes: the start's order 4 on the turned map differs from order 6 by
# $far (4.3e-5 measured), asserted > 10 TOL.
TOL=1e-6
expect "render --rotate 0,90,0 at the start's order" 0 "$B" render $S --method prt --sun off --rotate 0,90,0 --size $Z \
    --order "${start%% *}" --out "$T/r90o.exr"
a=$(rel "$T/v90.exr" "$T/r90.exr") far=$(rel "$T/r90o.exr" "$T/r90.exr")
check "the view's frame after the turn is render --rotate 0,90,0's (rel_mse $a < $TOL; the start's order: $far)" \
    "awk 'BEGIN { exit !($a < $TOL && $far > 10 * $TOL) }'"
# O makes the order the user's: the turn after it chooses nothing.
expect "view prt, O then the map turned" 0 timeout 300 "$B" view $S --mode prt --size $Z --frames 12 --keys '.O^' --verbose
check "O says the turns no longer choose" "grep -q 'the order and window are yours now' '$T/err'"
check "no choice after O" "! grep -q 'prt view: the map at' '$T/err'"
unset DISPLAY
expect "view without a display fails cleanly" 1 "$B" view --frames 1
finish
