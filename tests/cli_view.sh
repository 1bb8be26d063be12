#!/usr/bin/env bash
# bounce view under Xvfb on the CPU driver: a few frames of each built-in scene with validation on, then a run
# that cycles the modes, turns and switches the environment map (E), resizes and minimises the window; closing must
# be clean (exit 0, no validation message = not exit 3).
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache" # the modes' PRT bakes stay in the test's folder
if ! command -v Xvfb >/dev/null; then
    echo "SKIPPED: Xvfb is not installed (apt-get install xvfb)"
    exit 77
fi
display=:$((90 + RANDOM % 100))
Xvfb "$display" -screen 0 800x600x24 -nolisten tcp >"$T/xvfb.log" 2>&1 &
xvfb=$!
trap 'kill $xvfb 2>/dev/null; wait $xvfb 2>/dev/null' EXIT
for i in $(seq 50); do [ -e "/tmp/.X11-unix/X${display#:}" ] && break; sleep 0.1; done
export DISPLAY=$display
for s in cornell prt-object; do
    expect "view $s" 0 timeout 300 "$B" view "$s" --size 200x120 --frames 6
done
expect "view: modes, environment turned and switched, resize + minimise" 0 timeout 300 "$B" view cornell --size 240x136 --frames 12 --exercise --verbose
grep -q 'view: environment sky$' "$T/err"; check "E switched to the generated sky" "[ $? = 0 ]"
grep -q 'view: environment sky:sun=0$' "$T/err"; check "and on to the sun-less sky" "[ $? = 0 ]"
expect "view help" 0 "$B" view --help
grep -q 'E / Shift+E next / previous environment map' "$T/out"; check "view --help lists the environment key" "[ $? = 0 ]"
unset DISPLAY
expect "view without a display fails cleanly" 1 "$B" view --frames 1
finish
