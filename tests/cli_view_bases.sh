#!/usr/bin/env bash
# bounce view --basis zh|sg|pc under Xvfb (docs/bases.md "The viewer"): the prt mode starts in the basis through
# render's set-up, so its rows and fit are render's cache (render after the viewer bakes nothing); keys that do not
# apply say so in one line (zh: O refits at the new order); the map turned (arrows) and switched (E) relights without nan; the title shows the basis
# (zh: the SH path it is relit by, at the fit's order).
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache"
start_xvfb
V="prt-object --mode prt --size 160x90"
expect "view --basis pc" 0 timeout 300 "$B" view $V --basis pc --cube-size 8 --frames 6 --keys ".O>E.." --verbose
grep -q 'prt view: pc basis, K = 24, shadowed transport at R = 8' "$T/err"; check "pc says its basis, K and R" "[ $? = 0 ]"
grep -q 'baking pc rows' "$T/err"; check "the viewer bakes the pc rows once" "[ \$(grep -c 'baking pc rows' '$T/err') = 1 ]"
grep -q 'keys O T P W B K L act on the SH and haar bases' "$T/err"; check "O is refused in pc with a line" "[ $? = 0 ]"
grep -q 'view: environment ' "$T/err"; check "E switched the map" "[ $? = 0 ]"
grep 'final - ' "$T/err" | tail -1 | grep -q 'prt final - pc K 24 R8 shadowed vertex.*prt.draw [0-9]'
check "the title shows pc, K and R" "[ $? = 0 ]"
grep -q 'nan' "$T/err"; check "no nan in the pc titles" "[ $? != 0 ]"
expect "render --basis pc after the view" 0 "$B" render prt-object --method prt --basis pc --cube-size 8 --size 48x27 --env sky --out "$T/pc.exr"
grep -q 'baking' "$T/err"; check "the view's pc rows are render's cache" "[ $? != 0 ]"
expect "view --basis sg --fit ls" 0 timeout 300 "$B" view $V --basis sg --cube-size 8 --terms 12 --fit ls --frames 4 --keys ".<." --verbose
grep 'final - ' "$T/err" | tail -1 | grep -q 'prt final - sg K 12 R8 shadowed vertex ls'
check "the title shows sg, K and the fit" "[ $? = 0 ]"
expect "view --basis zh" 0 timeout 300 "$B" view $V --basis zh --terms 2 --order 3 --frames 5 --keys ".B.O." --verbose
grep -q 'prt view: zh basis, 2 lobes at order 3' "$T/err"; check "zh says its lobes and order" "[ $? = 0 ]"
check "B is refused in zh, in one line" "[ \$(grep -c 'the zh fit is made with view --terms lobes' '$T/err') = 1 ]"
grep -q 'prt view: zh basis, 2 lobes at order 4' "$T/err"; check "O (Shift+O) refits zh at order 4" "[ $? = 0 ]"
grep 'final - ' "$T/err" | tail -1 | grep -q 'prt final - sh shadowed L4'
check "the title shows the SH path at the refit's order" "[ $? = 0 ]"
expect "render --basis zh after the view" 0 "$B" render prt-object --method prt --basis zh --terms 2 --order 3 --size 48x27 --env sky -v --out "$T/zh.exr"
grep -q '(from the cache)' "$T/err"; check "the view's zh fit is render's cache" "[ $? = 0 ]"
# O twice in zh from a cold cache (docs/bases.md "The viewer"): the start bakes order 3 (no top-order file), the first
# Shift+O (order 4) bakes the top order 10 once, the SH mode's rule, and the second (5) only truncates it and fits:
# two SH bakes in all, one for both presses. The first 25 coefficients of the order-10 bake are an order-5 bake's bit
# for bit (docs/prt.md), so the last frame is render --order 5's, whose fit comes from the view's cache: the two differ
# by the viewer's camera rebuilt in float only (rel_mse 7e-8 measured in cli_view_sun.sh; TOL 1e-4 as there, far
# below the order's own change, 4 against 5: $far, asserted > 10 TOL). A render from an order-5 bake and a fresh fit
# (its own cache) must be render's frame from the truncated order-10 bake exactly: the same floats, the same lobes.
TOL=1e-4
rel() { "$B" diff "$1" "$2" --json | sed -n 's/.*"rel_mse": \([^,]*\),.*/\1/p'; }
export BOUNCE_CACHE_DIR="$T/cache_o"
expect "view --basis zh, O twice" 0 timeout 300 "$B" view $V --env sky --basis zh --terms 2 --order 3 --frames 6 --keys ".O.O.." \
    --verbose --dump "$T/zh_o.exr"
check "two SH bakes: the start's (order 3) and one for both O presses (order 10)" \
    "[ \$(grep -c 'baking shadowed transport' '$T/err') = 2 ] && [ \$(grep -c 'loading or baking order 10' '$T/err') = 1 ]"
grep -q 'prt view: zh basis, 2 lobes at order 5 (.*; SH source L10)' "$T/err"; check "the second O fits order 5 from the order-10 source" "[ $? = 0 ]"
grep 'final - ' "$T/err" | tail -1 | grep -q 'prt final - sh shadowed L5'; check "the last title is order 5" "[ $? = 0 ]"
expect "render --basis zh --order 5 after it" 0 "$B" render prt-object --method prt --basis zh --terms 2 --order 5 --size 160x90 \
    --env sky -v --out "$T/zh5.exr"
check "render finds the view's bake and fit" "! grep -q 'baking' '$T/err' && grep -q '(from the cache)' '$T/err'"
expect "render --basis zh --order 4" 0 "$B" render prt-object --method prt --basis zh --terms 2 --order 4 --size 160x90 --env sky --out "$T/zh4.exr"
BOUNCE_CACHE_DIR="$T/cache_5" expect "render --basis zh --order 5, an order-5 bake" 0 "$B" render prt-object --method prt --basis zh \
    --terms 2 --order 5 --size 160x90 --env sky --out "$T/zh5b.exr"
check "the order-5 bake is baked and fitted anew" "grep -q 'baking shadowed transport' '$T/err' && grep -q 'fitting 2 zh lobes' '$T/err'"
a=$(rel "$T/zh_o.exr" "$T/zh5.exr") far=$(rel "$T/zh4.exr" "$T/zh5.exr") b=$(rel "$T/zh5b.exr" "$T/zh5.exr")
check "the view's order-5 frame after O O is render --order 5's (rel_mse $a < $TOL; order 4: $far)" \
    "awk 'BEGIN { exit !($a < $TOL && $far > 10 * $TOL) }'"
check "the order-5 bake's fit renders as the truncated order-10 bake's (rel_mse $b = 0)" "awk 'BEGIN { exit !($b == 0) }'"
finish
