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
finish
