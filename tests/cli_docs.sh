#!/usr/bin/env bash
# README.md stays true: every command that `bounce --help` lists, and every option that `bounce CMD --help`
# prints, appears in the README's command-line reference; every docs/ page the README links exists.
source "$(dirname "$0")/cli.sh" "$@"
readme="$(dirname "$0")/../README.md"
check "README.md exists" "[ -f '$readme' ]"
"$B" --help >"$T/help"
cmds=$(awk '/^commands:/{on=1;next} on&&/^  [a-z]/{print $1} on&&/^$/{on=0}' "$T/help")
check "bounce --help lists commands" "[ -n '$cmds' ]"
for c in $cmds; do
    grep -q "bounce $c" "$readme"; check "README documents 'bounce $c'" "[ $? = 0 ]"
    "$B" "$c" --help >"$T/h_$c" 2>&1
    for o in $(grep -oE '^  --[a-z0-9-]+' "$T/h_$c" | sed 's/^  //'); do
        grep -qE -- "$o([^a-z0-9-]|$)" "$readme"; check "README documents $c $o" "[ $? = 0 ]"
    done
done
for f in $(grep -oE '\(docs/[a-z0-9_-]+\.md\)' "$readme" | tr -d '()'); do
    check "README link $f exists" "[ -f '$(dirname "$0")/../$f' ]"
done
# docs/metrics.md's mask example runs as written (its commands, python3's mask writer included) and gives its numbers.
if command -v python3 >/dev/null; then
    metrics="$(dirname "$0")/../docs/metrics.md"
    sed -n '/^Example: two constant/,/^    {$/p' "$metrics" | grep '^    ' | grep -v '^    {$' | sed 's/^    //; s/^\$ //' >"$T/example.sh"
    check "metrics.md has the mask example" "grep -q -- '--mask left.exr' '$T/example.sh'"
    (cd "$T" && bounce() { "$B" "$@"; } && source ./example.sh) >"$T/example.json" 2>"$T/example.err"
    check "the example runs" "[ $? = 0 ]"
    python3 -c "
import json, math, sys
j = json.load(open('$T/example.json'))
d = 0.25
ok = j['pixels'] == 256 and j['mask'] == 'left.exr' and abs(j['rmse'] - d / math.sqrt(3)) < 1e-9 and abs(j['mae'] - d / 3) < 1e-9
sys.exit(0 if ok else 1)" 2>/dev/null
    check "the example's mask selects the left half (256 pixels) and its numbers hold" "[ $? = 0 ]"
fi
finish
