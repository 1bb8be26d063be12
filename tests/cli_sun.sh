#!/usr/bin/env bash
# render --sun auto|off (docs/prt.md "Environment decomposition"): the sky's sun is taken out of the map as a
# shadow-mapped directional light for --method raster, rsm (with its RSM bounce) and prt, the decomposition is
# reported with --verbose (direction, solid angle, illuminance), --rotate turns the light with the map, and against the
# path tracer the
# sun-lit PRT order 3 and raster frames are closer with the sun taken out than without; bad or inapplicable values
# get one error line and exit code 2; `bounce env --decompose [--json]` reports the same. Small images and a small bake
# keep it fast.
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache"
S="prt-object --size 48x27 --env sky"
Q="--order 3 --rays 64 --max-edge 0"
P="--method prt $Q"

expect "raster --sun auto" 0 "$B" render $S --method raster --sun auto --out "$T/r_sun.exr" -v
check "image written" "[ -s '$T/r_sun.exr' ] && [ -s '$T/r_sun.png' ]"
grep -q "sun: map 1024x512, median luminance" "$T/err"; check "verbose reports the threshold" "[ $? = 0 ]"
grep -q "1 source taken out" "$T/err"; check "one source" "[ $? = 0 ]"
# The sky's default sun: 0.53 degrees across (6.72e-05 sr), 35 degrees up, 10 lux at normal incidence.
grep -q "sun 0: towards (0.4094, 0.5737, -0.7094) (elevation 35.01 deg), solid angle 6.72e-05 sr" "$T/err"
check "direction, elevation and solid angle reported" "[ $? = 0 ]"
grep -q "illuminance 10 lux (RGB 10 10 10)" "$T/err"; check "illuminance reported" "[ $? = 0 ]"
expect "raster --sun off" 0 "$B" render $S --method raster --sun off --out "$T/r_off.exr"
expect "raster" 0 "$B" render $S --method raster --out "$T/r.exr"
check "--sun off is the default" "cmp -s '$T/r.exr' '$T/r_off.exr'"
check "--sun auto changes the image" "! cmp -s '$T/r.exr' '$T/r_sun.exr'"
expect "raster --sun auto --env-scale 2 --rotate 90,0,0" 0 "$B" render $S --method raster --sun auto --env-scale 2 --rotate 90,0,0 --out "$T/r_rot.exr" -v
grep -q "sun 0: towards (-0.7094, 0.5737, -0.4094) (elevation 35.01 deg)" "$T/err"; check "the light turns with the map (yaw 90)" "[ $? = 0 ]"
grep -q "illuminance 20 lux" "$T/err"; check "--env-scale scales the light" "[ $? = 0 ]"

expect "prt --sun auto" 0 "$B" render $S $P --sun auto --out "$T/p_sun.exr" -v
check "prt image written" "[ -s '$T/p_sun.exr' ]"
grep -q "1 source taken out" "$T/err"; check "prt: one source" "[ $? = 0 ]"
for scope in prt.shade raster.shadow raster.lighting; do
    grep -q "gpu $scope" "$T/err"; check "prt --sun auto runs $scope" "[ $? = 0 ]"
done
grep -q "non-finite" "$T/err"; check "no non-finite values" "[ $? != 0 ]"
expect "prt" 0 "$B" render $S $P --out "$T/p.exr"
expect "prt --sun auto under the sun-less sky" 0 "$B" render prt-object --size 48x27 --env sky:sun=0 $P --sun auto --out "$T/p_none.exr" -v
grep -q "sun: no compact source" "$T/err"; check "no source under the sun-less sky" "[ $? = 0 ]"

# --method rsm: the sun joins the scene's lights, so it gets a reflective shadow map and its bounce (the scene has no
# light of its own: without --sun there is no indirect light, and a warning says so).
expect "rsm --sun auto" 0 "$B" render $S --method rsm --sun auto $Q --out "$T/m_sun.exr" -v
grep -q "rsm: 1 light, RSM" "$T/err"; check "rsm: the extracted sun has an RSM" "[ $? = 0 ]"
grep -q "1 source taken out" "$T/err"; check "rsm: one source" "[ $? = 0 ]"
expect "rsm --sun auto --env-light sh" 0 "$B" render $S --method rsm --env-light sh --sun auto --out "$T/m_sh.exr" -v
grep -q "rsm: 1 light, RSM" "$T/err"; check "rsm --env-light sh: the extracted sun has an RSM" "[ $? = 0 ]"

# Against the path tracer (direct light, what shadowed transport and the raster renderer compute; 256 spp, whose noise
# is far below the gaps measured in docs/prt.md: rel_mse 0.21 -> 0.022 for PRT order 3, 0.71 -> 0.085 for raster).
expect "path reference" 0 "$B" render $S --method path --bounces 0 --spp 256 --out "$T/path.exr"
rel() { "$B" diff "$1" "$T/path.exr" --json | sed -n 's/.*"rel_mse": \([^,]*\),.*/\1/p'; }
for pair in "p p_sun" "r r_sun"; do
    set -- $pair
    a=$(rel "$T/$1.exr") b=$(rel "$T/$2.exr")
    check "$2 closer to the path tracer than $1 (rel_mse $b < $a / 3)" "awk 'BEGIN { exit !($b < $a / 3) }'"
done
# --target-error without --sun (docs/model-selection.md): no SH order below 10 is predicted to hold the sun, so the
# selector takes it out, and the frame is as much closer to the path tracer as order 3 with --sun auto (the same bound).
expect "prt --target-error under the sun" 0 "$B" render $S --method prt --rays 64 --max-edge 0 --target-error 0.05 --out "$T/p_te.exr" -v
grep -q -- "no SH order below 10 meets it on the whole map (order 9: .*): --sun auto" "$T/err"
check "--target-error takes the sun out when no order holds it" "[ $? = 0 ]"
grep -q -- "--target-error 0.05: SH order [0-9]*, window none, 64 rays, predicted error" "$T/err"
check "--target-error then picks the order of the remainder" "[ $? = 0 ]"
a=$(rel "$T/p.exr") b=$(rel "$T/p_te.exr")
check "p_te closer to the path tracer than p (rel_mse $b < $a / 3)" "awk 'BEGIN { exit !($b < $a / 3) }'"
expect "prt --target-error --sun off" 0 "$B" render $S --method prt --rays 64 --max-edge 0 --target-error 0.05 --sun off --out "$T/p_teoff.exr" -v
check "an explicit --sun off wins: no decomposition" "! grep -q 'sun: map' '$T/err'"

# The light turns with the map: against the path tracer under the same --rotate, the turned raster frame is as close
# as the unturned one (0.09 either way), and the frame turned the other way is far off (3.8).
expect "path reference, yaw 90" 0 "$B" render $S --method path --bounces 0 --spp 256 --rotate 90,0,0 --out "$T/path_rot.exr"
expect "raster --sun auto, yaw 90" 0 "$B" render $S --method raster --sun auto --rotate 90,0,0 --out "$T/r_rot1.exr"
expect "raster --sun auto, yaw -90" 0 "$B" render $S --method raster --sun auto --rotate -90,0,0 --out "$T/r_rot2.exr"
a=$("$B" diff "$T/r_rot1.exr" "$T/path_rot.exr" --json | sed -n 's/.*"rel_mse": \([^,]*\),.*/\1/p')
b=$("$B" diff "$T/r_rot2.exr" "$T/path_rot.exr" --json | sed -n 's/.*"rel_mse": \([^,]*\),.*/\1/p')
check "turned sun matches the turned path frame (rel_mse $a < 0.2, against $b)" "awk 'BEGIN { exit !($a < 0.2 && $b > 1) }'"

# bounce env --decompose: the same report without a render, as text and JSON; --out writes the remainder, in which
# nothing compact is left.
expect "env --decompose" 0 "$B" env sky --decompose
grep -q "elevation 35.006 deg, azimuth 29.992 deg; solid angle 6.722e-05 sr" "$T/out"; check "env reports the sky's sun" "[ $? = 0 ]"
expect "env --decompose --json --out" 0 "$B" env sky --decompose --json --out "$T/rest.exr"
if command -v python3 >/dev/null; then
    python3 -c "
import json, sys
j = json.load(open('$T/out'))
s = j['sources']
# The sky's sun: 35 degrees up, 30 from -Z towards +X, 10 lux, 2 pi (1 - cos 0.265 deg) = 6.722e-05 sr.
ok = len(s) == 1 and abs(s[0]['elevation_deg'] - 35) < 0.05 and abs(s[0]['azimuth_deg'] - 30) < 0.05 \
    and abs(s[0]['illuminance_lux'] - 10) < 1e-3 and abs(s[0]['solid_angle_sr'] - 6.722e-05) < 1e-7
sys.exit(0 if ok else 1)"
    check "env --json: direction, illuminance and solid angle" "[ $? = 0 ]"
fi
check "env --out writes the remainder" "[ -s '$T/rest.exr' ]"
expect "env --decompose on the remainder" 0 "$B" env "$T/rest.exr" --decompose
grep -q ", 0 sources" "$T/out"; check "nothing left in the remainder" "[ $? = 0 ]"
expect_one_error "env --json without --decompose" "$B" env sky --json --out "$T/y.exr"

expect_one_error "--sun maybe" "$B" render $S --method raster --sun maybe --out "$T/x.exr"
expect_one_error "--sun auto without a map" "$B" render prt-object --size 48x27 --env none --method raster --sun auto --out "$T/x.exr"
expect_one_error "--sun with --method path" "$B" render $S --method path --sun auto --out "$T/x.exr"
check "nothing written by the refusals" "[ ! -e '$T/x.exr' ]"
finish
