#!/usr/bin/env bash
# The benchmark harness in its smoke configuration: it runs every suite, and writes one well-formed JSON file
# that records the device, the commit and per-pass statistics, and the charts of the run as SVG. (Timings are never
# asserted.)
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
svg=$(ls "$T"/bench-*-rsm-error-time.svg 2>/dev/null | head -1)
check "the RSM error-against-time chart is written" "[ -n '$svg' ]"
check "the chart is a complete SVG with a line per series" "head -1 '$svg' | grep -q '^<svg' && tail -1 '$svg' | grep -q '^</svg>' && grep -q '<polyline' '$svg'"
if command -v python3 >/dev/null; then
    python3 -c "import xml.dom.minidom,sys; xml.dom.minidom.parse(sys.argv[1])" "$svg"; check "the chart parses as XML" "[ $? = 0 ]"
fi
expect "bench bad option" 2 "$bench" --frames zero
expect "bench unknown suite" 2 "$bench" --suite nope --out "$T"
finish
