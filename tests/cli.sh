# Helpers for the tests/cli_*.sh scripts (sourced). Usage in a script:
#   source "$(dirname "$0")/cli.sh" "$@"      # sets B (the bounce binary) and T (an empty scratch folder)
#   expect NAME RC CMD...                      # runs CMD, checks the exit code; stderr lands in $T/err
#   expect_one_error NAME CMD...               # exit code 2 and exactly one "bounce: error:" line, no other output on stderr
#   check NAME CONDITION                       # a shell condition
#   finish                                     # prints "N passed, N failed" and exits
#   start_xvfb                                 # a private X server as DISPLAY, stopped on exit; SKIPPED (77) without Xvfb
B=$1
T=$2
rm -rf "$T" && mkdir -p "$T" || exit 1
# Under ASan the test environment preloads the Vulkan driver (tests/CMakeLists.txt). Give it to bounce and
# bounce_bench only, through wrappers: loaded into every grep and python3 it costs seconds each.
if [ -n "${LD_PRELOAD:-}" ]; then
    mkdir -p "$T/bin"
    for exe in "$B" "$(dirname "$B")/bounce_bench"; do
        printf '#!/bin/sh\nLD_PRELOAD="%s" exec "%s" "$@"\n' "$LD_PRELOAD" "$exe" >"$T/bin/$(basename "$exe")"
        chmod +x "$T/bin/$(basename "$exe")"
    done
    BOUNCE_PRELOAD=$LD_PRELOAD # for scripts that run another bounce binary (cli_build.sh)
    unset LD_PRELOAD
    B="$T/bin/$(basename "$B")"
fi
PASS=0
FAIL=0
check() {
    if eval "$2"; then PASS=$((PASS + 1)); else echo "FAILED: $1" >&2; FAIL=$((FAIL + 1)); fi
}
expect() {
    local name=$1 want=$2
    shift 2
    "$@" >"$T/out" 2>"$T/err"
    local rc=$?
    if [ "$rc" = "$want" ]; then
        PASS=$((PASS + 1))
    else
        echo "FAILED: $name: exit code $rc, expected $want: $*" >&2
        sed 's/^/    /' "$T/err" | head -20 >&2
        FAIL=$((FAIL + 1))
    fi
}
expect_one_error() {
    local name=$1
    shift
    expect "$name" 2 "$@"
    local lines errs
    lines=$(wc -l <"$T/err")
    errs=$(grep -c '^bounce: error: ' "$T/err")
    if [ "$lines" = 1 ] && [ "$errs" = 1 ]; then
        PASS=$((PASS + 1))
    else
        echo "FAILED: $name: expected exactly one error line, got:" >&2
        sed 's/^/    /' "$T/err" | head -20 >&2
        FAIL=$((FAIL + 1))
    fi
}
finish() {
    echo "$PASS passed, $FAIL failed"
    [ "$FAIL" = 0 ]
    exit $?
}

start_xvfb() {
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
}
