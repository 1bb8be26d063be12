#!/usr/bin/env bash
# The bake's noise and the rays per vertex (issue 12; docs/model-selection.md "PRT: the bake's noise and the rays per
# vertex"), and bake's default model: `bake --target-error E` picks the rays from the ladder (a 64-ray pilot, its
# equal-rays and 16-ray partners: the noise and its fall, extrapolated), reports the model render would choose, and `render --target-error E` afterwards
# bakes nothing and chooses the same; a looser target takes fewer rays; bake without --order is render's default bake
# (order 10 with its partner), which the default render then reuses; the noise is in --json and --verbose.
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache"
num() { sed -n "s/.*\"$1\":\([^,}]*\).*/\1/p" "$2" | head -1; }
M="prt-object --env sky:sun=0"

expect "bake --target-error 0.05" 0 "$B" bake $M --target-error 0.05 --json
cp "$T/out" "$T/b5.json"
r5=$(num rays "$T/b5.json") o5=$(num order "$T/b5.json") n5=$(num predicted_noise "$T/b5.json")
grep -q '"rays_chosen":true' "$T/b5.json"; check "bake --json: the rays were chosen" "[ $? = 0 ]"
grep -q '"predicted_meets_target":true' "$T/b5.json"; check "bake --json: predicted to meet 5 %" "[ $? = 0 ]"
check "5 %: a rung of the ladder below the fixed 1024 rays ($r5)" "case '$r5' in 64|128|256|512) true ;; *) false ;; esac"
check "5 %: the predicted noise ($n5) within its share, 0.025" "awk 'BEGIN { exit !($n5 > 0 && $n5 <= 0.025) }'"
expect "render --target-error 0.05 after it" 0 "$B" render $M --method prt --target-error 0.05 --size 32x18 --json --verbose --out "$T/r5.exr"
grep -q 'baking' "$T/err"; check "render finds the bake, its partner and the pilot in the cache" "[ $? != 0 ]"
check "render chose the bake's rays and order ($(num rays "$T/out") / $(num order "$T/out"))" \
    "[ '$(num rays "$T/out")' = '$r5' ] && [ '$(num order "$T/out")' = '$o5' ]"
grep -q 'predicted error .*: truncation .*, bake noise .* rays\|rays, predicted error .*truncation .*bake noise' "$T/err"
check "render --verbose names the rays, the truncation and the bake noise" "[ $? = 0 ]"
grep -q '"predicted_noise":' "$T/out" && grep -q '"predicted_truncation":' "$T/out"; check "render --json has both parts" "[ $? = 0 ]"
# The first rung from the pilot's fitted fall (prt_noise_fall: its 64- and 16-ray partners, both from the cache).
grep -q 'against its 16-ray partner: the variance falls as S^-' "$T/err"; check "render --verbose names the pilot's fitted fall" "[ $? = 0 ]"
expect "bake --target-error 0.1" 0 "$B" bake $M --target-error 0.1 --json
r10=$(num rays "$T/out")
check "a looser target takes fewer rays ($r10 < $r5)" "[ '$r10' -lt '$r5' ]"
expect "render --target-error 0.05 --rays 128: --rays wins" 0 "$B" render $M --method prt --target-error 0.05 --rays 128 --size 32x18 --json --out "$T/r128.exr"
check "an explicit --rays is used as given" "[ '$(num rays "$T/out")' = 128 ] && grep -q '\"rays_chosen\":false' '$T/out'"

# bake without --order is render's default bake: order 10 and its partner at --rays, the model reported.
expect "bake (default model), 32 rays" 0 "$B" bake prt-object --rays 32 --json
cp "$T/out" "$T/bd.json"
check "bake's default is order 10" "[ '$(num order "$T/bd.json")' = 10 ]"
grep -q '"target_default":true' "$T/bd.json"; check "bake --json: the default target" "[ $? = 0 ]"
expect "render (default model) after it" 0 "$B" render prt-object --method prt --rays 32 --size 32x18 --json --out "$T/rd.exr"
grep -q 'baking' "$T/err"; check "the default render bakes nothing" "[ $? != 0 ]"
od=$(sed -n 's/.*"model":{[^}]*"order":\([0-9]*\).*/\1/p' "$T/bd.json")
check "bake reported the order the render chose ($od)" "[ '$od' = '$(num order "$T/out")' ]"
expect "bake --order 3 --target-error 0.05: --order wins" 0 "$B" bake prt-object --rays 32 --order 3 --target-error 0.05 --out "$T/o3.prt"
grep -q 'it wins over --target-error' "$T/err"; check "says that --order wins" "[ $? = 0 ]"
expect "bake of a scene without a map keeps order 3" 0 "$B" bake cornell --rays 8 --json --out "$T/c.prt"
check "no map: order 3" "[ '$(num order "$T/out")' = 3 ] && ! grep -q '\"model\"' '$T/out'"

# The default target's ladder going up a rung (docs/model-selection.md "The rays"): under the shared
# polyhaven_apartment the default bake's 1024 rays miss 0.02 only because of their noise (measured 2026-12-25: 0.0191
# against the share 0.01, order 10 not met; order 9's truncation, 0.0117, within 0.87 x 0.02 / 1.3), so bake goes up
# one rung, to 2048, which meets 0.02 (order 9, predicted 0.0160, noise 0.0113); the 1/sqrt(S) bound from 1024 would
# have named 4096. render afterwards bakes nothing and chooses the same rays and order. Runs where ../shared has the map.
AP="${BOUNCE_SHARED_DATA:-$(dirname "$0")/../../shared/data}/env/polyhaven_apartment_512.exr"
if [ -f "$AP" ]; then
    expect "bake under polyhaven_apartment (default target)" 0 "$B" bake prt-object --env "$AP" --json --verbose
    cp "$T/out" "$T/ap.json"
    check "the ladder went up one rung to 2048 rays ($(num rays "$T/ap.json"))" "[ '$(num rays "$T/ap.json")' = 2048 ]"
    grep -q 'bake: 1024 rays leave a measured noise of' "$T/err"; check "bake --verbose says why it went up" "[ $? = 0 ]"
    grep -q '"rays_chosen":true' "$T/ap.json" && grep -q '"predicted_meets_target":true' "$T/ap.json"
    check "chosen, and 2048 rays meet the default target" "[ $? = 0 ]"
    ao=$(sed -n 's/.*"model":{[^}]*"order":\([0-9]*\).*/\1/p' "$T/ap.json")
    expect "render under polyhaven_apartment after it" 0 "$B" render prt-object --env "$AP" --method prt --size 32x18 --json --verbose --out "$T/ap.exr"
    grep -q 'baking' "$T/err"; check "render finds every rung and partner in the cache" "[ $? != 0 ]"
    grep -q 'prt: the bake at 1024 rays has a measured noise of' "$T/err"; check "render --verbose says the rung it went up" "[ $? = 0 ]"
    check "render chose bake's rays and order (2048 / $ao)" "[ '$(num rays "$T/out")' = 2048 ] && [ '$(num order "$T/out")' = '$ao' ]"
else
    echo "(polyhaven_apartment_512.exr not in the shared data: the ladder's step is not checked here)"
fi
finish
