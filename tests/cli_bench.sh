#!/usr/bin/env bash
# The benchmark harness in its smoke configuration: it runs every suite, and writes one well-formed JSON file
# that records the device, the commit and per-pass statistics. (Timings are never asserted.)
source "$(dirname "$0")/cli.sh" "$@"
bench="$(dirname "$B")/bounce_bench"
expect "bench --list" 0 "$bench" --list
expect "bench smoke" 0 "$bench" --smoke --out "$T"
f=$(ls "$T"/bench-*.json 2>/dev/null | head -1)
check "one JSON file" "[ -n '$f' ] && [ \$(ls '$T'/bench-*.json | wc -l) = 1 ]"
for key in '"git_commit"' '"device"' '"driver"' '"median"' '"p95"' '"min"' '"wall_ms"' '"gpu_ms"' '"peak_rss_mib"' '"width"' '"scene"'; do
    grep -q "$key" "$f"; check "JSON has $key" "[ $? = 0 ]"
done
if command -v python3 >/dev/null; then
    python3 -c "import json,sys; json.load(open(sys.argv[1]))" "$f"; check "JSON parses" "[ $? = 0 ]"
fi
expect "bench bad option" 2 "$bench" --frames zero
expect "bench unknown suite" 2 "$bench" --suite nope --out "$T"
finish
