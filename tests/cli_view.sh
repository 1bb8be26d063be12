#!/usr/bin/env bash
# bounce view under Xvfb on the CPU driver: a few frames of each built-in scene with validation on, then a run
# that resizes and minimises the window; closing must be clean (exit 0, no validation message = not exit 3).
source "$(dirname "$0")/cli.sh" "$@"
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
expect "view resize + minimise" 0 timeout 300 "$B" view cornell --size 240x136 --frames 12 --exercise
expect "view help" 0 "$B" view --help
unset DISPLAY
expect "view without a display fails cleanly" 1 "$B" view --frames 1
finish
