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
finish
