#!/bin/bash
# Runs every fuzz target of a BOUNCE_FUZZ build for a bounded time (`make fuzz`, tests/fuzz/README.md):
#   tests/fuzz/run.sh BUILD_DIR SECONDS_PER_TARGET [TARGET...]
# Corpus of each target: BUILD_DIR/fuzz/corpus/<t> (new inputs; kept between runs), the seeds gathered from
# ../shared/data into BUILD_DIR/fuzz/seeds/<t> (links; nothing is copied into the repository) and
# tests/fuzz/regress/<t>. A crash, leak, timeout or out-of-memory input is written to BUILD_DIR/fuzz/artifacts/
# and the script exits 1 after running the remaining targets.
set -u
build=${1:?usage: run.sh BUILD_DIR SECONDS [TARGET...]}
seconds=${2:?usage: run.sh BUILD_DIR SECONDS [TARGET...]}
shift 2
here=$(cd "$(dirname "$0")" && pwd)
data=${BOUNCE_SHARED_DATA:-$here/../../../shared/data}
targets=${*:-gltf exr hdr prt_cache prt_part prt_haar_cache}
out=$build/fuzz
mkdir -p "$out/artifacts"
# -malloc_limit_mb above 4 GiB: a 16384 x 16384 image (the readers' limit, image.h) is a 4 GiB allocation that the
# readers may make for a file that declares it; zero pages it never writes do not count against -rss_limit_mb.

# Seeds: links to the shared data files of each kind (under 1 MiB: larger ones would only be cut at -max_len).
seed() { # seed TARGET FIND-ARGS...
    local t=$1 n=0
    shift
    rm -rf "$out/seeds/$t"
    mkdir -p "$out/seeds/$t"
    [ -d "$data" ] || return 0
    while IFS= read -r f; do
        n=$((n + 1))
        ln -s "$f" "$out/seeds/$t/$n-$(basename "$f" | tr -c 'A-Za-z0-9._-' _)"
    done < <(find "$data" "$@" -size -1024k | sort)
}
seed gltf \( -name '*.gltf' -o -name '*.glb' \) -type f
seed exr -name '*.exr' -type f
seed hdr -name '*.hdr' -type f
mkdir -p "$out/seeds/prt_cache" "$out/seeds/prt_part" "$out/seeds/prt_haar_cache"
[ -d "$data" ] || echo "run.sh: $data not found: fuzzing from tests/fuzz/regress only"

declare -A max_len=([gltf]=65536 [exr]=262144 [hdr]=262144 [prt_cache]=16384 [prt_part]=16384 [prt_haar_cache]=65536)
status=0
for t in $targets; do
    mkdir -p "$out/corpus/$t"
    echo "== fuzz_$t: ${seconds} s, $(ls "$out/seeds/$t" | wc -l) seeds, $(ls "$here/regress/$t" | wc -l) regression files"
    BOUNCE_SHARED_DATA=$data TMPDIR=${TMPDIR:-/tmp} \
    ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
        "$build/tests/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2560 -malloc_limit_mb=4400 -max_len="${max_len[$t]}" \
        -print_final_stats=1 -artifact_prefix="$out/artifacts/$t-" \
        "$out/corpus/$t" "$out/seeds/$t" "$here/regress/$t" 2>&1 | grep -v '^#[0-9]*.*\(NEW\|REDUCE\|pulse\)' | tail -n 40
    rc=${PIPESTATUS[0]}
    [ "$rc" = 0 ] || { echo "== fuzz_$t FAILED (exit $rc); inputs in $out/artifacts/"; status=1; }
done
exit $status
