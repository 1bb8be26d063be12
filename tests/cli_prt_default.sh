#!/usr/bin/env bash
# The default PRT model (issue 12 "Defaults follow the scene"; docs/model-selection.md "The default model"):
# `bounce render prt-object --method prt`, the newcomer's command, used to render SH order 3 with the sky's sun in
# it, which rings to a navy underside (negative red and green). Without model flags, render now runs the selector at
# the default target 0.02: the sun is taken out, the remainder gets the order the prediction asks for, and the frame
# has no negative pixel and is closer to the path tracer. Every explicit flag (--order, --sun, --window,
# --target-error) still wins; --json and --verbose say what was chosen, the prediction, the cost and (--reference)
# the achieved error. The newcomer's bake settings (1024 rays, the automatic subdivision) at a small image.
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache"
S="prt-object --size 64x36"
num() { sed -n "s/.*\"$1\":\([^,}]*\).*/\1/p" "$2"; }

# The reference: shadowed transport is direct light, the path tracer with --bounces 0; 256 spp, whose noise the
# achieved error removes (its sd is about 8e-4 here, docs/metrics.md).
expect "path reference" 0 "$B" render $S --method path --bounces 0 --spp 256 --out "$T/path.exr"
expect "the newcomer's command" 0 "$B" render $S --method prt --json --verbose --reference "$T/path.exr" --out "$T/new.exr"
cp "$T/out" "$T/new.json"
cp "$T/err" "$T/new.err"
grep -q 'prt: the default target 0.02: SH order [1-9], window' "$T/err"; check "--verbose names the default target and the order" "[ $? = 0 ]"
grep -q 'render: achieved error .* against --reference' "$T/err"; check "--verbose reports the achieved error" "[ $? = 0 ]"
grep -q 'warning' "$T/err"; check "the default's choices are not warnings" "[ $? != 0 ]"
expect "the old default model, given explicitly (--order 3)" 0 "$B" render $S --method prt --order 3 --json \
    --reference "$T/path.exr" --out "$T/old.exr"
cp "$T/out" "$T/old.json"

# Ringing is negative radiance. With the sun taken out the remainder's lighting at the chosen order is non-negative
# where the vertices look (the selector checks the vertex radiance, prt/prt_select.h), so no pixel may be below the
# rounding floor (-1e-4 of the mean, render_negative_stats); the old model had 106 such pixels here, the lowest
# -0.177 against a mean of 0.666 (-27 %), which is what the test must tell apart.
n_new=$(num negative_pixels "$T/new.json") n_old=$(num negative_pixels "$T/old.json")
check "the newcomer's frame does not ring ($n_new negative pixels)" "[ '$n_new' = 0 ]"
check "the old default rang ($n_old negative pixels: the measure sees the navy underside)" "[ '$n_old' -gt 20 ]"
# Against the path tracer, measured 0.085 (new) and 0.238 (old), sd 8e-4 each: half is a margin of 80 sd that
# still fails a default that does not take the sun out (order 10 with the sun in SH measures 0.154).
a_new=$(num achieved_error "$T/new.json") a_old=$(num achieved_error "$T/old.json")
check "the default is closer to the path tracer ($a_new < $a_old / 2)" "awk 'BEGIN { exit !($a_new < $a_old / 2) }'"
grep -q '"chosen":true,"target":0.02,"target_default":true,"basis":"sh","order":[1-9],' "$T/new.json"
check "--json: the default target chose an order below 10" "[ $? = 0 ]"
grep -q '"sun":true,"sources":1,' "$T/new.json"; check "--json: the sun was taken out" "[ $? = 0 ]"
p=$(num predicted_error "$T/new.json")
check "--json: the prediction meets the default target ($p <= 0.02)" "awk 'BEGIN { exit !($p <= 0.02) }'"
grep -q '"predicted_meets_target":true' "$T/new.json"; check "--json: said to meet it" "[ $? = 0 ]"
# The default target's ray ladder (docs/model-selection.md "The rays") starts at the default bake's 1024 rays and goes
# up only when the measured noise alone keeps the target: here the selection meets 0.02 at 1024 (measured noise
# 0.0078 by the partner's bound, within the share 0.01), so it keeps 1024, the old default's bake and cost, reported
# as chosen; run from the 64-ray pilot the ladder would have baked 2048.
grep -q '"rays":1024,"rays_chosen":true' "$T/new.json"; check "--json: the ladder kept 1024 rays, chosen" "[ $? = 0 ]"
grep -q 'prt: the ray ladder keeps 1024 rays (measured noise' "$T/new.err"; check "--verbose says the ladder kept 1024" "[ $? = 0 ]"
n=$(num predicted_noise "$T/new.json")
check "the default's noise at 1024 rays ($n) is within the share 0.01" "awk 'BEGIN { exit !($n > 0 && $n <= 0.01) }'"
for k in total_ms bake_vertices transport_bytes gpu_scopes achieved_error_sd; do
    grep -q "\"$k\":" "$T/new.json"; check "--json reports $k" "[ $? = 0 ]"
done
grep -q '"chosen":false,"basis":"sh","order":3,"window":"none","sun":false' "$T/old.json"
check "--order wins: no selection, order 3, no sun" "[ $? = 0 ]"

# Every explicit model flag still wins (the bake at order 10 is in the cache by now: no further bake).
expect "--sun off" 0 "$B" render $S --method prt --sun off --json --out "$T/s.exr"
grep -q '"chosen":true,"target":0.02,"target_default":true,.*"sun":false' "$T/out"; check "--sun off wins, the order is still chosen" "[ $? = 0 ]"
expect "--window hann" 0 "$B" render $S --method prt --window hann --json --out "$T/w.exr"
grep -q '"window":"hann"' "$T/out"; check "--window wins" "[ $? = 0 ]"
expect "--target-error 0.05" 0 "$B" render $S --method prt --target-error 0.05 --json --out "$T/t.exr"
grep -q '"target":0.05,"target_default":false' "$T/out"; check "--target-error wins over the default" "[ $? = 0 ]"
expect "--transport glossy keeps its fixed order" 0 "$B" render $S --method prt --rays 16 --max-edge 0 --transport glossy --json --out "$T/g.exr"
grep -q '"chosen":false' "$T/out"; check "glossy: no selection (the selector is for diffuse transport)" "[ $? = 0 ]"
expect "no map: nothing to predict" 0 "$B" render cornell --size 32x18 --method prt --rays 16 --json --out "$T/c.exr"
grep -q '"chosen":false' "$T/out"; check "no map: the fixed order" "[ $? = 0 ]"

expect_one_error "--reference of another size" "$B" render prt-object --size 32x18 --method prt --reference "$T/path.exr" --out "$T/x.exr"
expect_one_error "--reference without a variance layer" "$B" render $S --method prt --reference "$T/old.exr" --out "$T/x.exr"
check "nothing written by the refusals" "[ ! -e '$T/x.exr' ]"
finish
