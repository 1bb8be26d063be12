#!/bin/sh
# A sharded PRT bake on one machine (or over ssh) with GNU parallel (Debian `parallel`; docs/scale.md). Every job gets
# PARALLEL_SEQ (1 .. N), which --shard auto turns into shard PARALLEL_SEQ - 1 of BOUNCE_SHARD_COUNT; the merge then
# joins the parts into the cache.
#   SHARDS=4 JOBS=2 docs/scale/parallel.sh SCENE OUT.prt [bake options...]
# To spread the jobs over machines that share the folder, add `--sshloginfile hosts` to the parallel line.
set -eu
scene=$1 out=$2
shift 2
shards=${SHARDS:-4} jobs=${JOBS:-2}
dir=$(mktemp -d "$out.parts.XXXXXX")
seq "$shards" | BOUNCE_SHARD_COUNT=$shards parallel --will-cite --halt now,fail=1 -j "$jobs" \
    bounce bake "$scene" "$@" --shard auto --out "$dir/part-{#}.prt"
bounce bake --merge "$dir"/part-*.prt --out "$out"
rm -r "$dir"
