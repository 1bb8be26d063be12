#!/usr/bin/env bash
# bounce render from the command line: every built-in scene renders (validation on: any message is exit 3),
# outputs are never partial and never overwritten unasked, bad input gets one error line and exit code 2.
source "$(dirname "$0")/cli.sh" "$@"

for s in $("$B" scenes | awk '{print $1}'); do
    expect "render $s" 0 "$B" render "$s" --size 96x54 --shadow-size 256 --out "$T/$s.exr"
    check "$s.exr written" "[ -s '$T/$s.exr' ]"
    check "$s.png written" "[ -s '$T/$s.png' ]"
done
expect "default scene" 0 "$B" render --size 64x36 --shadow-size 128 --out "$T/default.exr"
check "default = cornell" "[ -s '$T/default.exr' ]"

# Never overwrite what exists unless --force.
sum=$(md5sum <"$T/default.exr")
expect_one_error "existing output refused" "$B" render --size 64x36 --out "$T/default.exr"
check "existing output untouched" "[ \"\$(md5sum <'$T/default.exr')\" = '$sum' ]"
grep -q 'use --force' "$T/err"; check "error names --force" "[ $? = 0 ]"
expect "--force overwrites" 0 "$B" render --size 48x27 --shadow-size 128 --force --out "$T/default.exr"
check "overwritten" "[ \"\$(md5sum <'$T/default.exr')\" != '$sum' ]"

# Bad flags and values: one line, exit 2, nothing written.
expect_one_error "bad size" "$B" render --size 0x5 --out "$T/a.exr"
expect_one_error "size not WxH" "$B" render --size big --out "$T/a.exr"
expect_one_error "absurd size" "$B" render --size 100000x100000 --out "$T/a.exr"
expect_one_error "unknown method" "$B" render --method nope --out "$T/a.exr"
expect_one_error "unknown option" "$B" render --frobnicate --out "$T/a.exr"
expect_one_error "missing value" "$B" render --out
expect_one_error "flag with a value" "$B" render --half=yes --out "$T/a.exr"
expect_one_error "extra argument" "$B" render cornell extra --out "$T/a.exr"
expect_one_error "out not exr" "$B" render --out "$T/a.png"
expect_one_error "out folder missing" "$B" render --out "$T/no/such/dir/a.exr"
expect_one_error "unknown scene" "$B" render no-such-scene --out "$T/a.exr"
expect_one_error "missing scene file" "$B" render "$T/missing.gltf" --out "$T/a.exr"
expect_one_error "bad camera index" "$B" render cornell --camera 7 --out "$T/a.exr"
expect_one_error "bad env spec" "$B" render --env "sky:elev=banana" --out "$T/a.exr"
expect_one_error "missing env file" "$B" render --env "$T/missing.exr" --out "$T/a.exr"
printf '{"asset":{"version":"2.0"},"buffers":[{"byteLength":' >"$T/truncated.gltf"
expect_one_error "truncated glTF" "$B" render "$T/truncated.gltf" --out "$T/a.exr"
head -c 100 "$T/default.exr" >"$T/truncated.exr"
expect_one_error "truncated EXR env" "$B" render --env "$T/truncated.exr" --out "$T/a.exr"
expect_one_error "unknown command" "$B" frobnicate
check "nothing partial left behind" "[ -z \"\$(ls -A '$T' | grep -E '\\.tmp\\.|^a\\.')\" ]"

# The documented maximum size where the device cannot hold it (lavapipe: one 2 GiB heap; a 16384x16384 RGBA32F
# target is 4 GiB): one error line, exit 1, no abort, nothing written. It once aborted in vkBindImageMemory.
"$B" render cornell --size 16384x16384 --out "$T/big.exr" >"$T/out" 2>"$T/err"
rc=$?
if grep -q 'out of device memory' "$T/err"; then
    check "16384x16384 out of memory: exit 1" "[ $rc = 1 ]"
    check "16384x16384 out of memory: one error line" "[ \"\$(wc -l <'$T/err')\" = 1 ] && [ \"\$(grep -c '^bounce: error: ' '$T/err')\" = 1 ]"
    check "16384x16384 out of memory: nothing written" "[ ! -e '$T/big.exr' ]"
else
    check "16384x16384 renders where the device holds it" "[ $rc = 0 ]"
fi

# Help lists every option.
expect "help" 0 "$B" --help
expect "render help" 0 "$B" render --help
for o in method out size env env-scale camera exposure half shadow-size pcf no-shadows verbose validate device force; do
    grep -q -- "--$o" "$T/out"; check "render --help lists --$o" "[ $? = 0 ]"
done
expect "devices" 0 "$B" devices
grep -q '^selected: ' "$T/out"; check "devices names the selected device" "[ $? = 0 ]"
expect "verbose render names the device" 0 "$B" render --verbose --size 32x18 --shadow-size 64 --out "$T/v.exr"
grep -q 'device: ' "$T/err"; check "--verbose prints the device" "[ $? = 0 ]"
grep -q 'raster.lighting' "$T/err"; check "--verbose prints pass timings" "[ $? = 0 ]"
# --brdf under raster (docs/raster.md): the built-in scenes are Lambertian (metallic 0, roughness 1), so their default
# stays lambert; gltf when asked for (the split-sum environment light); glossy is the path tracer's only.
expect "raster --brdf gltf" 0 "$B" render cornell --method raster --brdf gltf --env sky --verbose --size 32x18 --shadow-size 64 --out "$T/g.exr"
grep -q 'raster: brdf gltf (split-sum environment light)$' "$T/err"; check "--brdf gltf is used" "[ $? = 0 ]"
grep -q 'raster: prefiltered environment 6 layers' "$T/err"; check "--brdf gltf prefilters the environment" "[ $? = 0 ]"
expect "raster default on cornell" 0 "$B" render cornell --method raster --verbose --size 32x18 --shadow-size 64 --out "$T/l.exr"
grep -q 'raster: brdf lambert (default for this scene)' "$T/err"; check "cornell's default is lambert" "[ $? = 0 ]"
expect_one_error "raster --brdf glossy" "$B" render cornell --method raster --brdf glossy --size 32x18 --out "$T/x.exr"
grep -q -- '--brdf glossy applies to --method path only' "$T/err"; check "the error says where glossy applies" "[ $? = 0 ]"
finish
