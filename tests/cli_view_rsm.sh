#!/usr/bin/env bash
# The viewer's rsm mode, keys A (filter: the defaults <-> none) and V (indirect visibility none -> rsm -> screen ->
# both -> none, K the default 3) under Xvfb on the CPU driver (issue 14): the log lines name each setting, the last
# title shows it, and the --dump'ed frame after the key equals `render --method rsm` with that setting: with the
# temporal accumulation on, render --temporal F with F the frames since the last key (a key starts the history and
# the pattern's sequence afresh), or with it off (T) the plain frame. Validation stays silent throughout (exit 0).
source "$(dirname "$0")/cli.sh" "$@"
start_xvfb
S=cornell
Z=96x54
rel() { "$B" diff "$1" "$2" --json | sed -n 's/.*"rel_mse": \([^,]*\),.*/\1/p'; }
# The viewer draws render's frame with the same renderer and settings; only its camera differs, the orbit rebuilt in
# float from the scene's camera: on cornell rel_mse 0 measured (bit for bit), 7e-8 on prt-object (cli_view_sun).
# TOL = 1e-6 is 14x the latter and 100x below the smallest difference the checks must see: the accumulation with one
# frame more (a history or pattern sequence not restarted at the key) 1.1e-4, a setting not applied 2.7e-3 .. 1.9e-2
# (measured 2026-12-25, printed in each check).
TOL=1e-6
last_title() { grep 'rsm final - ' "$T/err" | tail -1; }

# A at frame 1 of 4: frames 1..3 without the filter = render --filter none --temporal 3.
expect "view rsm, A" 0 timeout 300 "$B" view $S --mode rsm --size $Z --frames 4 --keys .A --dump "$T/v_a.exr" --verbose
check "A says the filter is off" "grep -q 'rsm view: filter none$' '$T/err'"
last_title | grep -q 'temporal on sampling pattern filter none visibility none'; check "the last title shows filter none" "[ $? = 0 ]"
expect "render --filter none --temporal 3" 0 "$B" render $S --size $Z --method rsm --filter none --temporal 3 --out "$T/r_a.exr"
expect "render --temporal 3 (the defaults)" 0 "$B" render $S --size $Z --method rsm --temporal 3 --out "$T/r_d.exr"
expect "render --filter none --temporal 4" 0 "$B" render $S --size $Z --method rsm --filter none --temporal 4 --out "$T/r_a4.exr"
a=$(rel "$T/v_a.exr" "$T/r_a.exr") b=$(rel "$T/v_a.exr" "$T/r_d.exr") c=$(rel "$T/v_a.exr" "$T/r_a4.exr")
check "A: the frame is render --filter none --temporal 3 (rel_mse $a < $TOL; the defaults $b, 4 frames $c > $TOL)" \
    "awk 'BEGIN { exit !($a < $TOL && $b > $TOL && $c > $TOL) }'"
# A twice: the defaults again (atrous:2), the frame after the second key = render --temporal 2 of the defaults.
expect "view rsm, A A" 0 timeout 300 "$B" view $S --mode rsm --size $Z --frames 4 --keys .AA --dump "$T/v_aa.exr" --verbose
check "the second A says atrous:2" "grep -q 'rsm view: filter atrous:2$' '$T/err'"
expect "render --temporal 2" 0 "$B" render $S --size $Z --method rsm --temporal 2 --out "$T/r_d2.exr"
a=$(rel "$T/v_aa.exr" "$T/r_d2.exr")
check "A A: the frame is render --temporal 2 (rel_mse $a < $TOL)" "awk 'BEGIN { exit !($a < $TOL) }'"

# V (upper case: --keys' v is the down arrow): temporal off (T), then five V: rsm, screen, both, none, rsm.
expect "view rsm, T then V x5" 0 timeout 300 "$B" view $S --mode rsm --size $Z --frames 6 --keys TVVVVV --dump "$T/v_v.exr" --verbose
grep -o 'rsm view: visibility [a-z:0-9]*' "$T/err" | sed 's/.* //' | tr '\n' ' ' >"$T/vis"
check "V cycles rsm:3 screen:3 both:3 none rsm:3 ($(cat "$T/vis"))" "[ \"\$(cat '$T/vis')\" = 'rsm:3 screen:3 both:3 none rsm:3 ' ]"
last_title | grep -q 'temporal off sampling pattern filter atrous:2 visibility rsm:3'; check "the last title shows visibility rsm:3" "[ $? = 0 ]"
expect "render --visibility rsm" 0 "$B" render $S --size $Z --method rsm --visibility rsm --out "$T/r_v.exr"
expect "render (the defaults)" 0 "$B" render $S --size $Z --method rsm --out "$T/r_0.exr"
a=$(rel "$T/v_v.exr" "$T/r_v.exr") b=$(rel "$T/v_v.exr" "$T/r_0.exr")
check "V (temporal off): the frame is render --visibility rsm (rel_mse $a < $TOL; without visibility $b > $TOL)" \
    "awk 'BEGIN { exit !($a < $TOL && $b > $TOL) }'"
# Temporal on: V V at frames 1 and 2 of 6, then frames 2..5 = render --visibility screen --temporal 4; and V x3 (both).
expect "view rsm, V V" 0 timeout 300 "$B" view $S --mode rsm --size $Z --frames 6 --keys .VV --dump "$T/v_s.exr"
expect "render --visibility screen --temporal 4" 0 "$B" render $S --size $Z --method rsm --visibility screen --temporal 4 --out "$T/r_s.exr"
expect "render --temporal 4" 0 "$B" render $S --size $Z --method rsm --temporal 4 --out "$T/r_d4.exr"
a=$(rel "$T/v_s.exr" "$T/r_s.exr") b=$(rel "$T/v_s.exr" "$T/r_d4.exr")
check "V V: the frame is render --visibility screen --temporal 4 (rel_mse $a < $TOL; without visibility $b > $TOL)" \
    "awk 'BEGIN { exit !($a < $TOL && $b > $TOL) }'"
expect "view rsm, T then V x3" 0 timeout 300 "$B" view $S --mode rsm --size $Z --frames 4 --keys TVVV --dump "$T/v_b.exr"
expect "render --visibility both" 0 "$B" render $S --size $Z --method rsm --visibility both --out "$T/r_b.exr"
a=$(rel "$T/v_b.exr" "$T/r_b.exr") b=$(rel "$T/v_b.exr" "$T/r_0.exr")
check "V x3: the frame is render --visibility both (rel_mse $a < $TOL; without visibility $b > $TOL)" \
    "awk 'BEGIN { exit !($a < $TOL && $b > $TOL) }'"
# With flux sampling (X) V does not apply, as render refuses the two together: one line, the visibility stays none;
# X back to pattern, V (rsm:3), then X to flux is refused the same way and the sampling stays the pattern.
expect "view rsm, X V X V X" 0 timeout 300 "$B" view $S --mode rsm --size $Z --frames 5 --keys XVXVX --verbose
check "V under flux sampling says it does not apply" "grep -q 'rsm view: visibility does not apply with flux sampling' '$T/err'"
check "X under visibility says it does not apply" "grep -q 'rsm view: flux sampling does not apply with indirect visibility' '$T/err'"
check "one visibility change (rsm:3) in all" "[ \"\$(grep -c 'rsm view: visibility rsm:3' '$T/err')\" = 1 ]"
last_title | grep -q 'sampling pattern filter atrous:2 visibility rsm:3'; check "the last title: pattern sampling, visibility rsm:3" "[ $? = 0 ]"
finish
