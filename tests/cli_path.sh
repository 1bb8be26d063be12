#!/usr/bin/env bash
# bounce render --method path from the command line: its options, the variance layer, fixed seeds (the same
# command gives the same file), the RSM diagnostic and the glossy BRDF, and one error line with exit code 2 for
# every bad value. Small images and few samples: the accuracy tests are test_path.c's.
source "$(dirname "$0")/cli.sh" "$@"

R="$B render --method path --size 32x18"

expect "path, defaults" 0 $R --spp 4 --out "$T/a.exr"
check "a.exr written" "[ -s '$T/a.exr' ]"
check "a.png written" "[ -s '$T/a.png' ]"
# Channel names are plain text in the EXR header.
check "variance layer" "grep -qa 'variance.R' '$T/a.exr' && grep -qa 'variance.G' '$T/a.exr' && grep -qa 'variance.B' '$T/a.exr'"

expect "same seed again" 0 $R --spp 4 --out "$T/b.exr"
check "same seed, same file" "cmp -s '$T/a.exr' '$T/b.exr'"
expect "another seed" 0 $R --spp 4 --seed 99 --out "$T/c.exr"
check "another seed, another image" "! cmp -s '$T/a.exr' '$T/c.exr'"
expect "jitter" 0 $R --spp 4 --jitter --out "$T/j.exr"
check "jitter changes the image" "! cmp -s '$T/a.exr' '$T/j.exr'"

for b in 0 3 inf -1; do
    expect "--bounces $b" 0 $R --spp 2 --bounces "$b" --out "$T/b$b.exr"
done
check "bounces -1 = inf" "cmp -s '$T/b-1.exr' '$T/binf.exr'"
check "bounces 0 differs from inf" "! cmp -s '$T/b0.exr' '$T/binf.exr'"
for s in mis light bsdf; do
    expect "--strategy $s" 0 $R --spp 2 --strategy $s cornell-open --out "$T/s$s.exr"
done
expect "environment, rotated and scaled" 0 $R --spp 2 cornell-open --env sky --rotate 40,10,0 --env-scale 0.5 --out "$T/rot.exr"
check "rotation changes the image" "! cmp -s '$T/rot.exr' '$T/smis.exr'"
expect "--diagnostic rsm" 0 $R --spp 4 --diagnostic rsm cornell --out "$T/rsm.exr"
check "rsm diagnostic has a variance layer" "grep -qa 'variance.R' '$T/rsm.exr'"
expect "--brdf glossy" 0 $R --spp 2 --brdf glossy prt-object --out "$T/g.exr"
expect "--brdf gltf" 0 $R --spp 2 --brdf gltf prt-object --out "$T/gltf.exr"
check "gltf differs from glossy" "! cmp -s '$T/gltf.exr' '$T/g.exr'"
expect "--spp 1" 0 $R --spp 1 --out "$T/one.exr"
check "one sample: no variance layer" "! grep -qa 'variance.R' '$T/one.exr'"
grep -q 'variance layer is left out' "$T/err"; check "one sample: says why" "[ $? = 0 ]"
expect "verbose" 0 $R --spp 2 --verbose --out "$T/v.exr"
grep -q 'path.trace' "$T/err"; check "--verbose prints the pass time" "[ $? = 0 ]"
grep -q 'samples/s' "$T/err"; check "--verbose prints samples per second" "[ $? = 0 ]"
# --target-error: rounds until the predicted error is met (accuracy: test_path_target.c); a cap that stops it says so.
expect "--target-error 0.3" 0 $R --target-error 0.3 --verbose --out "$T/te.exr"
grep -q 'target-error 0.3: [0-9]* spp in [0-9]* rounds, predicted relative RMS error' "$T/err"
check "--verbose reports the spp used and the predicted error" "[ $? = 0 ]"
check "target met: no cap warning" "! grep -q 'not reached' '$T/err'"
check "--target-error keeps the variance layer" "grep -qa 'variance.R' '$T/te.exr'"
expect "--target-error with a low cap" 0 $R --target-error 0.001 --spp 4 --out "$T/tc.exr"
grep -q 'target-error 0.001 not reached: stopped at the cap of 4 spp' "$T/err"; check "the cap is said on stderr" "[ $? = 0 ]"

# Bad values: one line, exit 2, nothing written.
expect_one_error "spp 0" $R --spp 0 --out "$T/x.exr"
expect_one_error "spp not a number" $R --spp many --out "$T/x.exr"
expect_one_error "spp too large" $R --spp 99999999 --out "$T/x.exr"
expect_one_error "bounces -2" $R --bounces -2 --out "$T/x.exr"
expect_one_error "bounces too large" $R --bounces 1001 --out "$T/x.exr"
expect_one_error "bounces not a number" $R --bounces lots --out "$T/x.exr"
expect_one_error "seed negative" $R --seed -1 --out "$T/x.exr"
expect_one_error "seed not a number" $R --seed 0x12 --out "$T/x.exr"
expect_one_error "unknown strategy" $R --strategy best --out "$T/x.exr"
expect_one_error "unknown diagnostic" $R --diagnostic prt --out "$T/x.exr"
expect_one_error "unknown brdf" $R --brdf phong --out "$T/x.exr"
expect_one_error "jitter with a value" $R --jitter=1 --out "$T/x.exr"
for e in 0 -0.1 2 nan inf 1e-5 lots ""; do
    expect_one_error "--target-error '$e'" $R --target-error "$e" --out "$T/x.exr"
done
expect_one_error "--target-error with --spp 1" $R --target-error 0.1 --spp 1 --out "$T/x.exr"
check "nothing partial left behind" "[ -z \"\$(ls -A '$T' | grep -E '\\.tmp\\.|^x\\.')\" ]"

expect "render help" 0 "$B" render --help
for o in spp bounces seed jitter strategy brdf diagnostic target-error; do
    grep -q -- "--$o" "$T/out"; check "render --help lists --$o" "[ $? = 0 ]"
done
grep -q -- "--method path" "$T/out"; check "help has a --method path section" "[ $? = 0 ]"
# The default BRDF (issue 13): raster's rule, so a built-in Lambertian scene stays lambert, said under --verbose.
expect "default brdf on cornell" 0 $R --spp 2 --verbose cornell --out "$T/dl.exr"
check "cornell's path default is lambert" "grep -q 'path: brdf lambert (default for this scene)' '$T/err'"
finish
