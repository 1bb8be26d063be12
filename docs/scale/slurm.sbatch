#!/bin/bash
# A sharded PRT bake as a Slurm job array (docs/scale.md). Submit the shards, then the merge once they all succeeded:
#   jid=$(sbatch --parsable --array=0-15 docs/scale/slurm.sbatch)
#   sbatch --dependency=afterok:$jid --wrap 'bounce bake --merge parts/part-*.prt --out bake.prt'
# Each task bakes shard SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN of SLURM_ARRAY_TASK_COUNT: give --array a range
# without a step (bounce refuses 0-30:2). Change SCENE and the settings here; every task and the merge must agree.
# Interreflected (or glossy) bakes with B bounces take B + 1 such arrays in a chain: see BOUNCES below.
#SBATCH --job-name=bounce-bake
#SBATCH --output=parts/%x-%A_%a.log
#SBATCH --cpus-per-task=4
#SBATCH --gres=gpu:1
#SBATCH --time=02:00:00
set -euo pipefail
SCENE=${SCENE:-scene.gltf}
SETTINGS=${SETTINGS:---order 5 --rays 1024 --transport shadowed}
ROUND=${ROUND:-}                 # with bounces: the round (pass) this array bakes, 0 .. B
mkdir -p parts
if [ -z "$ROUND" ]; then
    exec bounce bake "$SCENE" $SETTINGS --shard auto --out "parts/part-$SLURM_ARRAY_TASK_ID.prt"
fi
# Round b > 0 gathers from the merged round b - 1 (parts/round-$((b-1)).prt, from `bounce bake --merge`).
previous=()
[ "$ROUND" -gt 0 ] && previous=(--previous "parts/round-$((ROUND - 1)).prt")
exec bounce bake "$SCENE" $SETTINGS --shard auto "${previous[@]}" --out "parts/round$ROUND-$SLURM_ARRAY_TASK_ID.prt"
# BOUNCES: a chain for B = 2 (three rounds; the last merge writes the cache):
#   S='--order 5 --rays 1024 --transport interreflected --bounces 2'
#   a=$(sbatch --parsable --array=0-15 --export=ALL,SETTINGS="$S",ROUND=0 docs/scale/slurm.sbatch)
#   m=$(sbatch --parsable -d afterok:$a --wrap 'bounce bake --merge parts/round0-*.prt --out parts/round-0.prt')
#   a=$(sbatch --parsable -d afterok:$m --array=0-15 --export=ALL,SETTINGS="$S",ROUND=1 docs/scale/slurm.sbatch)
#   m=$(sbatch --parsable -d afterok:$a --wrap 'bounce bake --merge parts/round1-*.prt --out parts/round-1.prt')
#   a=$(sbatch --parsable -d afterok:$m --array=0-15 --export=ALL,SETTINGS="$S",ROUND=2 docs/scale/slurm.sbatch)
#   sbatch -d afterok:$a --wrap 'bounce bake --merge parts/round2-*.prt --out bake.prt'
