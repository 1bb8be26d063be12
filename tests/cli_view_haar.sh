#!/usr/bin/env bash
# bounce view's T key in the prt mode's Haar basis under Xvfb (issue 10, docs/wavelets.md "Not done yet" item, done
# 2026-12-25): T cycles the Haar transport (unshadowed, shadowed, interreflected with the start's bounces), each one
# read from the cache or baked through the start's own function (render_prt_haar_load_or_bake); the title names it,
# and the frame after T is the frame `view --transport X` shows at the start. --keys presses one key per frame.
# view --basis haar starts without the SH basis (done 2026-12-25): no SH projection, model choice or bake before the
# first frame; the first B sets SH up (baked once, from the cache afterwards) and B goes back to haar without a bake.
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache" # the bakes stay in the test's folder
start_xvfb
V="prt-object --mode prt --basis haar --cube-size 8 --size 96x54 --verbose"
rel() { "$B" diff "$1" "$2" --json | sed -n 's/.*"rel_mse": \([^,]*\),.*/\1/p'; }
# The transports the run loaded (the start's and each T's "prt view: haar basis: the X transport" line), in order.
# Not the titles: the viewer writes its title every 0.5 s (and on the last frame), so a quick switch can leave none.
loaded() { sed -n 's/.*prt view: haar basis: the \([a-z]*\) transport\( (\([0-9]*\) bounce\)\?.*/\1\3/p' "$T/err" | paste -sd/; }
# 0. The haar start without SH: the default start (no --order: in SH the selector's model and its order-10 bake)
# loads, chooses and bakes nothing of SH; its only bake is the haar one.
C0="env BOUNCE_CACHE_DIR=$T/cache0" # its own cache: section 3 bakes the shadowed haar transport in its cycle
expect "view --basis haar: no SH at the start" 0 $C0 timeout 300 "$B" view $V --frames 2
check "the start's one bake is haar's" "[ \"\$(grep -c 'baking' '$T/err')\" = 1 ] && grep -q 'baking haar shadowed transport' '$T/err'"
check "no SH transport loaded or model chosen at the start" \
    "! grep -q 'prt: .*: shadowed transport, order\|prt view: the default target\|prt view: SH basis' '$T/err'"
check "the start says B sets up the SH basis" "grep -q 'B the SH basis (loaded or baked on the first switch)' '$T/err'"
# B to SH sets it up as an SH start does (the default target's model: its order-10 bake and the noise partner, baked
# once), B back to haar bakes nothing, B to SH again sets up nothing; the SH start afterwards finds B's bakes in the
# cache and chooses the same order (the map is not turned).
expect "view --basis haar, B B B" 0 $C0 timeout 600 "$B" view $V --frames 8 --keys '.B..B.B.'
check "the haar transport from the cache" "! grep -q 'baking haar' '$T/err'"
check "the first B bakes SH after the haar start" "sed -n '/SH basis: setting it up/,\$p' '$T/err' | grep -q 'baking shadowed transport'"
check "B sets SH up once" "[ \"\$(grep -c 'SH basis: setting it up' '$T/err')\" = 1 ] && [ \"\$(grep -c 'prt view: SH basis\$' '$T/err')\" = 2 ]"
check "B chooses the model once" "[ \"\$(grep -c 'prt view: the default target 0.02: SH order' '$T/err')\" = 1 ]"
bo=$(grep -o 'prt view: the default target 0.02: SH order [0-9]*' "$T/err" | grep -o '[0-9]*$')
check "the last title is SH at the chosen order ($bo)" "grep 'prt final - ' '$T/err' | tail -1 | grep -q 'prt final - sh shadowed L$bo (loaded L10)'"
check "no nan in the titles" "! grep -q nan '$T/err'"
expect "view --mode prt (SH start) after it" 0 $C0 timeout 300 "$B" view prt-object --mode prt --size 96x54 --frames 2 --verbose
check "the SH start reads B's bakes from the cache" "! grep -q 'baking' '$T/err'"
so=$(grep -o 'prt view: the default target 0.02: SH order [0-9]*' "$T/err" | grep -o '[0-9]*$')
check "the SH start chooses B's order ($so = $bo)" "[ -n '$bo' ] && [ '$so' = '$bo' ]"
# 1. Start interreflected with 1 bounce (baked), T: unshadowed, baked on first use (render's message).
expect "view --transport interreflected:1, T" 0 timeout 300 "$B" view $V --transport interreflected:1 --frames 4 --keys '.T..' \
    --dump "$T/t_un.exr"
check "two bakes: the start's and T's" "[ \"\$(grep -c 'baking haar' '$T/err')\" = 2 ] && grep -q 'baking haar unshadowed transport' '$T/err'"
check "T says what it loads or bakes" "grep -q 'prt view: haar basis: the unshadowed transport at R = 8' '$T/err'"
s=$(loaded)
check "T goes from interreflected (1 bounce) to unshadowed ($s)" "[ '$s' = 'interreflected1/unshadowed' ]"
check "the last title names the transport, K and the rule" \
    "grep 'prt final - ' '$T/err' | tail -1 | grep -q 'prt final - haar R8 K 6 (1.6 % of 384) area, unshadowed vertex - map'"
check "no nan in the titles" "! grep -q nan '$T/err'"
# 2. The starts T's transports are compared with, both from the cache now.
expect "view --transport unshadowed" 0 timeout 300 "$B" view $V --transport unshadowed --frames 2 --dump "$T/s_un.exr"
check "the start reads T's bake from the cache" "! grep -q 'baking' '$T/err' && grep -q 'prt: .*: haar unshadowed transport, R = 8' '$T/err'"
expect "view --transport interreflected:1" 0 timeout 300 "$B" view $V --transport interreflected:1 --frames 2 --dump "$T/s_ir.exr"
check "interreflected from the cache" "! grep -q 'baking' '$T/err'"
# 3. T round the cycle from interreflected: unshadowed (cache), shadowed (baked: the one bake), interreflected B1 (cache).
expect "view --transport interreflected:1, T T T" 0 timeout 300 "$B" view $V --transport interreflected:1 --frames 8 \
    --keys '.T.T.T..' --dump "$T/t_ir.exr"
check "one bake (shadowed) in the cycle" "[ \"\$(grep -c 'baking haar' '$T/err')\" = 1 ] && grep -q 'baking haar shadowed transport' '$T/err'"
check "the second switch to each transport reads the cache" \
    "[ \"\$(grep -c 'prt: .*: haar interreflected transport, R = 8' '$T/err')\" = 2 ] && grep -q 'prt: .*: haar unshadowed transport, R = 8' '$T/err'"
s=$(loaded)
check "T cycles interreflected (1 bounce), unshadowed, shadowed, interreflected ($s)" \
    "[ '$s' = 'interreflected1/unshadowed/shadowed/interreflected1' ]"
check "the last title names interreflected B1" "grep 'prt final - ' '$T/err' | tail -1 | grep -q 'area, interreflected B1 vertex'"
expect "view --transport shadowed after the cycle" 0 timeout 300 "$B" view $V --transport shadowed --frames 2
check "the cycle's shadowed bake serves the start" "! grep -q 'baking' '$T/err'"
# The frame after T against the start's frame: the same renderer, rows, K, rule, map and camera, so the same image up
# to float rounding (0 measured); 1e-6 is far below what a transport changes (unshadowed against interreflected:
# rel_mse $far, asserted > 1e-3), so it fails for a frame still showing the old transport or a K or rule reset.
TOL=1e-6
a=$(rel "$T/t_un.exr" "$T/s_un.exr") b=$(rel "$T/t_ir.exr" "$T/s_ir.exr") far=$(rel "$T/s_un.exr" "$T/s_ir.exr")
check "T's unshadowed frame is the start's (rel_mse $a < $TOL)" "awk 'BEGIN { exit !($a < $TOL) }'"
check "T's interreflected frame after the cycle is the start's (rel_mse $b < $TOL)" "awk 'BEGIN { exit !($b < $TOL) }'"
check "the transports differ (unshadowed against interreflected: rel_mse $far > 1e-3)" "awk 'BEGIN { exit !($far > 1e-3) }'"
# 4. view --hysteresis H (the selection's temporal coherence, haar_lighting.hysteresis; docs/wavelets.md "Stability
# when the map turns"), section 0's shadowed cache, K = 24 of 384, the map turned 15 degrees a frame (8 times: the
# sun moves 120 degrees). H = 0 multiplies every score by exactly 1: the frame is the default's bit for bit. A map
# that does not turn selects once (the first selection has no previous one; then the lighting is reused): H = 10 is
# then the default too. Turned, H = 10 keeps the first frame's terms unless a new one scores 11x (all but frozen), so
# its frame must differ from the default's (measured rel_mse: printed); the title names H.
H="$C0 timeout 300 $B view $V --terms 24"
expect "view --hysteresis: the default, turned" 0 $H --frames 10 --keys '.>>>>>>>>.' --dump "$T/h_def.exr"
expect "view --hysteresis 0, turned" 0 $H --hysteresis 0 --frames 10 --keys '.>>>>>>>>.' --dump "$T/h_0.exr"
expect "view --hysteresis 10, turned" 0 $H --hysteresis 10 --frames 10 --keys '.>>>>>>>>.' --dump "$T/h_10.exr"
check "the title names the hysteresis" "grep 'prt final - ' '$T/err' | tail -1 | grep -q 'K 24 (6.2 % of 384) area h 10, shadowed vertex'"
expect "view --hysteresis 10, still" 0 $H --hysteresis 10 --frames 3 --dump "$T/h_10s.exr"
expect "view, still" 0 $H --frames 3 --dump "$T/h_defs.exr"
a=$(rel "$T/h_0.exr" "$T/h_def.exr") b=$(rel "$T/h_10s.exr" "$T/h_defs.exr") c=$(rel "$T/h_10.exr" "$T/h_def.exr")
check "H = 0 is the default (rel_mse $a = 0)" "awk 'BEGIN { exit !($a == 0) }'"
check "H = 10 on a map that does not turn is the default (rel_mse $b = 0)" "awk 'BEGIN { exit !($b == 0) }'"
check "H = 10 changes the turned frame (rel_mse $c > 0)" "awk 'BEGIN { exit !($c > 0) }'"
echo "view --hysteresis 10 against 0 after 8 turns of 15 degrees, K 24 at R 8: rel_mse $c"
finish
