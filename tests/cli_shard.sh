#!/usr/bin/env bash
# Sharded bakes (docs/scale.md): 4 shards through the shipped recipes (docs/scale/parallel.sh with GNU parallel, and
# docs/scale/slurm.sbatch with Slurm's variables set by hand), merged, equal byte for byte to the one-machine bake;
# the Kubernetes manifest's count; interreflection in rounds (Kubernetes' index set by hand);
# every refusal (damaged, missing, duplicated or mismatched parts, bad --shard, options that do not apply) is one
# error line and exit code 2. Order 2, 16 rays and the unsubdivided built-in scene keep each bake about a second.
source "$(dirname "$0")/cli.sh" "$@"
S="prt-object --order 2 --rays 16 --max-edge 0"
export SOURCE_DATE_EPOCH=1 # the informative bake time is left out: whole files compare (docs/scale.md)

expect "one-machine bake" 0 "$B" bake $S --out "$T/full.prt"

# The recipes of docs/scale/ as shipped, with this bounce first in PATH.
recipes="$(dirname "$0")/../docs/scale"
export PATH="$(cd "$(dirname "$B")" && pwd):$PATH"
check "bounce in PATH is the one under test" "[ \"\$(command -v bounce)\" -ef '$B' ]"

# GNU parallel (docs/scale/parallel.sh): the index from PARALLEL_SEQ (1-based), the count from BOUNCE_SHARD_COUNT.
check "GNU parallel is installed (make deps)" "parallel --version 2>/dev/null | grep -q 'GNU parallel'"
# Without SOURCE_DATE_EPOCH here: the merged cache then carries the parts' summed bake time, and everything else
# (header fields before and after it, device string, both sections) must still be equal.
(unset SOURCE_DATE_EPOCH; SHARDS=4 JOBS=2 sh "$recipes/parallel.sh" prt-object "$T/par.prt" --order 2 --rays 16 --max-edge 0 \
    >"$T/par.out" 2>"$T/par.err")
check "4 shards and the merge through docs/scale/parallel.sh" "[ $? = 0 ]" || sed 's/^/    /' "$T/par.err" | head -20 >&2
for i in 0 1 2 3; do
    grep -q "shard       $i of 4" "$T/par.out"; check "PARALLEL_SEQ gave shard $i of 4" "[ $? = 0 ]"
done
grep -q "merged      4 parts" "$T/par.out"; check "parallel.sh merged 4 parts" "[ $? = 0 ]"
check "parallel.sh removed its parts" "! ls -d '$T'/par.prt.parts.* >/dev/null 2>&1"
# Cache header (src/prt/prt_cache.c): bake_s is bytes 112..119, header_crc 220..223 (it covers bake_s).
check "merged = one-machine bake except bake_s and the header CRC" \
    "cmp -s -n 112 '$T/par.prt' '$T/full.prt' && cmp -s -i 120 -n 100 '$T/par.prt' '$T/full.prt' && cmp -s -i 224 '$T/par.prt' '$T/full.prt'"
check "the merged bake time is the parts' (not zero)" "! cmp -s -i 112 -n 8 '$T/par.prt' '$T/full.prt'"

# Two bakes at a time (the machine's 2 cores), each with its own output files; then each one's exit code is checked.
run_bg() { # TAG CMD...
    local tag=$1
    shift
    "$@" >"$T/$tag.out" 2>"$T/$tag.err"
    echo $? >"$T/$tag.rc"
}
ok_bg() { # NAME TAG
    check "$1" "[ \"\$(cat '$T/$2.rc')\" = 0 ]" || sed 's/^/    /' "$T/$2.err" | head -20 >&2
}

# Slurm (docs/scale/slurm.sbatch run as an array's tasks would run it: sbatch --array=10-13 sets these variables).
mkdir -p "$T/slurm"
for i in 0 1 2 3; do
    (cd "$T/slurm" && SLURM_ARRAY_TASK_ID=$((i + 10)) SLURM_ARRAY_TASK_MIN=10 SLURM_ARRAY_TASK_MAX=13 SLURM_ARRAY_TASK_COUNT=4 \
        SCENE=prt-object SETTINGS="--order 2 --rays 16 --max-edge 0" run_bg slurm-$i bash "$recipes/slurm.sbatch") &
    [ $i = 1 ] && wait
done
wait
for i in 0 1 2 3; do
    ok_bg "Slurm task $((i + 10)) of 10-13" slurm-$i
    grep -q "shard       $i of 4" "$T/slurm-$i.out"; check "Slurm task $((i + 10)) is shard $i" "[ $? = 0 ]"
    mv "$T/slurm/parts/part-$((i + 10)).prt" "$T/slurm-$i.prt"
done
expect "merge the Slurm parts" 0 "$B" bake --merge "$T"/slurm-3.prt "$T"/slurm-1.prt "$T"/slurm-0.prt "$T"/slurm-2.prt --out "$T/slurm.prt"
check "merged = one-machine bake, the whole file" "cmp '$T/slurm.prt' '$T/full.prt'"

# Kubernetes (docs/scale/k8s-indexed-job.yaml): the count the pods are told is the Job's number of completions.
k8s="$recipes/k8s-indexed-job.yaml"
completions=$(sed -n 's/^ *completions: *\([0-9]*\).*/\1/p' "$k8s")
count=$(grep -A1 'name: BOUNCE_SHARD_COUNT' "$k8s" | sed -n 's/.*value: *"\([0-9]*\)".*/\1/p')
check "the manifest's BOUNCE_SHARD_COUNT ($count) = its completions ($completions)" "[ -n '$count' ] && [ '$count' = '$completions' ]"
grep -q 'completionMode: Indexed' "$k8s" && grep -q -- '--shard auto' "$k8s"; check "the manifest is an Indexed Job with --shard auto" "[ $? = 0 ]"

# Interreflection in B + 1 rounds: round b's shards gather from the merged round b - 1 (Kubernetes' index by hand).
I="$S --transport interreflected --bounces 1"
expect "one-machine interreflected bake" 0 "$B" bake $I --out "$T/ifull.prt"
for i in 0 1; do
    JOB_COMPLETION_INDEX=$i BOUNCE_SHARD_COUNT=2 run_bg r0-$i "$B" bake $I --shard auto --out "$T/r0-$i.prt" &
done
wait
for i in 0 1; do ok_bg "round 0, Kubernetes index $i" r0-$i; done
expect "merge round 0" 0 "$B" bake --merge "$T"/r0-*.prt --out "$T/round0.prt"
grep -q "round file" "$T/out"; check "round 0 merges into a round file" "[ $? = 0 ]"
for i in 0 1; do run_bg r1-$i "$B" bake $I --shard $i/2 --previous "$T/round0.prt" --out "$T/r1-$i.prt" & done
wait
for i in 0 1; do ok_bg "round 1, shard $i" r1-$i; done
expect "merge round 1" 0 "$B" bake --merge "$T"/r1-*.prt --out "$T/iparts.prt"
check "interreflected merged = one-machine bake, the whole file" "cmp '$T/iparts.prt' '$T/ifull.prt'"

# Refusals of --shard (before any bake).
expect_one_error "shard index = count" "$B" bake $S --shard 4/4 --out "$T/x.prt"
expect_one_error "shard count 0" "$B" bake $S --shard 0/0 --out "$T/x.prt"
expect_one_error "shard not i/n" "$B" bake $S --shard 1 --out "$T/x.prt"
expect_one_error "shard without --out" "$B" bake $S --shard 0/4
expect_one_error "auto without variables" env -u SLURM_ARRAY_TASK_ID -u JOB_COMPLETION_INDEX -u PARALLEL_SEQ "$B" bake $S --shard auto --out "$T/x.prt"
grep -q "no shard index in the environment" "$T/err"; check "auto without variables says which it reads" "[ $? = 0 ]"
JOB_COMPLETION_INDEX=1 expect_one_error "Kubernetes index without a count" env -u BOUNCE_SHARD_COUNT "$B" bake $S --shard auto --out "$T/x.prt"
SLURM_ARRAY_TASK_ID=2 SLURM_ARRAY_TASK_MIN=0 SLURM_ARRAY_TASK_MAX=6 SLURM_ARRAY_TASK_COUNT=4 \
    expect_one_error "Slurm array with a step" "$B" bake $S --shard auto --out "$T/x.prt"
PARALLEL_SEQ=5 expect_one_error "PARALLEL_SEQ past the count" "$B" bake $S --shard auto/4 --out "$T/x.prt"
expect_one_error "--previous on a bake without bounces" "$B" bake $S --shard 0/2 --previous "$T/round0.prt" --out "$T/x.prt"
expect_one_error "--previous is a part, not a merged round" "$B" bake $I --shard 0/2 --previous "$T/r0-0.prt" --out "$T/x.prt"
expect_one_error "--previous without --shard" "$B" bake $I --previous "$T/round0.prt" --out "$T/x.prt"

# Refusals of --merge.
P="$T/slurm-0.prt $T/slurm-1.prt $T/slurm-2.prt $T/slurm-3.prt"
expect_one_error "missing part" "$B" bake --merge "$T/slurm-0.prt" "$T/slurm-1.prt" "$T/slurm-3.prt" --out "$T/x.prt"
grep -q "part 2 of 4 is missing" "$T/err"; check "the missing part is named" "[ $? = 0 ]"
cp "$T/slurm-1.prt" "$T/copy-1.prt"
expect_one_error "duplicated part" "$B" bake --merge $P "$T/copy-1.prt" --out "$T/x.prt"
grep -q "are both part 1 of 4" "$T/err"; check "the duplicate is named" "[ $? = 0 ]"
expect_one_error "the same file twice" "$B" bake --merge $P "$T/slurm-3.prt" --out "$T/x.prt"
cp "$T/slurm-2.prt" "$T/flip.prt"
printf '\x01' | dd of="$T/flip.prt" bs=1 seek=300 conv=notrunc status=none
expect_one_error "damaged part (one byte)" "$B" bake --merge "$T/slurm-0.prt" "$T/slurm-1.prt" "$T/flip.prt" "$T/slurm-3.prt" --out "$T/x.prt"
grep -q "damaged part (data checksum mismatch)" "$T/err"; check "the damage is named" "[ $? = 0 ]"
head -c 1000 "$T/slurm-0.prt" >"$T/short.prt"
expect_one_error "truncated part" "$B" bake --merge "$T/short.prt" "$T/slurm-1.prt" "$T/slurm-2.prt" "$T/slurm-3.prt" --out "$T/x.prt"
expect_one_error "a cache is not a part" "$B" bake --merge "$T/full.prt" --out "$T/x.prt"
expect_one_error "no such part" "$B" bake --merge "$T/nothing.prt" --out "$T/x.prt"
# Part 0 of 2 of round 0 and the merged round 0 (part 0 of 1): one bake and round, two counts.
expect_one_error "parts of different counts" "$B" bake --merge "$T/r0-0.prt" "$T/round0.prt" --out "$T/x.prt"
grep -q "different shard counts" "$T/err"; check "different counts are named" "[ $? = 0 ]"
# A part of the interreflected bake: the same scene, other settings.
expect_one_error "parts of different settings" "$B" bake --merge "$T/slurm-0.prt" "$T/r0-1.prt" "$T/slurm-2.prt" "$T/slurm-3.prt" --out "$T/x.prt"
grep -q "different settings" "$T/err"; check "different settings are named" "[ $? = 0 ]"
expect "a shard of another scene" 0 "$B" bake cornell --order 2 --rays 16 --max-edge 0 --shard 1/4 --out "$T/cornell.prt"
expect_one_error "parts of different scenes" "$B" bake --merge "$T/slurm-0.prt" "$T/cornell.prt" "$T/slurm-2.prt" "$T/slurm-3.prt" --out "$T/x.prt"
grep -q "different scenes" "$T/err"; check "different scenes are named" "[ $? = 0 ]"
expect_one_error "parts of different rounds" "$B" bake --merge "$T/r0-0.prt" "$T/r1-1.prt" --out "$T/x.prt"
expect_one_error "--merge with a scene option" "$B" bake --merge $P --order 3 --out "$T/x.prt"
grep -q -- "--order does not apply to --merge" "$T/err"; check "the option is named" "[ $? = 0 ]"
expect_one_error "--merge with --shard" "$B" bake --merge $P --shard 0/4 --out "$T/x.prt"
expect_one_error "--merge without --out" "$B" bake --merge $P
expect_one_error "--merge onto an existing file" "$B" bake --merge $P --out "$T/full.prt"
expect_one_error "--shard with --basis haar (not sharded yet)" "$B" bake prt-object --basis haar --shard 0/2 --out "$T/x.prt"
expect_one_error "--merge with --basis haar" "$B" bake --merge $P --basis haar --out "$T/x.prt"
expect_one_error "two scenes without --merge" "$B" bake prt-object cornell --out "$T/x.prt"
# A part where a cache is expected: the render says what it is (and bakes, leaving the named file as it is).
expect "render given a part as its cache" 0 "$B" render prt-object --method prt --order 2 --rays 16 --max-edge 0 --size 16x9 \
    --cache "$T/slurm-1.prt" --out "$T/r.exr"
grep -q "a part of a sharded bake, not a cache: bounce bake --merge joins the parts" "$T/err"; check "the render names the part" "[ $? = 0 ]"
check "the part is left as it was" "cmp -s '$T/slurm-1.prt' '$T/copy-1.prt'"
check "no refusal left an output" "[ ! -e '$T/x.prt' ]"

# Either bake path (docs/prt.md "CPU path"; auto, above, is the CPU path on lavapipe): shards merge into that path's
# one-machine bake byte for byte, on the GPU path, and on the CPU path whatever each shard's thread count.
expect "one-machine bake on the GPU path" 0 "$B" bake $S --bake-on gpu --out "$T/gfull.prt"
for i in 0 1; do
    expect "GPU path shard $i of 2" 0 "$B" bake $S --bake-on gpu --shard $i/2 --out "$T/g-$i.prt"
    expect "CPU path shard $i of 2, $((2 * i + 1)) threads" 0 "$B" bake $S --bake-on cpu --threads $((2 * i + 1)) --shard $i/2 --out "$T/c-$i.prt"
done
expect "merge the GPU path's shards" 0 "$B" bake --merge "$T/g-1.prt" "$T/g-0.prt" --out "$T/gmerged.prt"
check "GPU path: merged = one-machine bake, the whole file" "cmp '$T/gmerged.prt' '$T/gfull.prt'"
expect "one-machine bake on the CPU path, 2 threads" 0 "$B" bake $S --bake-on cpu --threads 2 --out "$T/cfull.prt"
expect "merge the CPU path's shards" 0 "$B" bake --merge "$T/c-0.prt" "$T/c-1.prt" --out "$T/cmerged.prt"
check "CPU path: merged (1 and 3 threads) = one-machine bake (2 threads), the whole file" "cmp '$T/cmerged.prt' '$T/cfull.prt'"
expect_one_error "--bake-on with --merge" "$B" bake --merge "$T/c-0.prt" "$T/c-1.prt" --bake-on cpu --out "$T/x.prt"
finish
