#!/usr/bin/env bash
# bounce sh: the JSON object and its fields, the furnace irradiance, windows, rotation, reconstruction (and its
# refusal to overwrite), and bad input: one error line, exit code 2.
source "$(dirname "$0")/cli.sh" "$@"

expect "sh --help" 0 "$B" sh --help
expect "sh text" 0 "$B" sh sky --order 3
check "text lists 9 coefficients" "[ \$(grep -cE '^ +[0-9]+ +-?[0-9]+ +[0-9]+ ' '$T/out') = 9 ]"

expect "sh --json" 0 "$B" sh studio --order 5 --window sloan:0.01 --json
cp "$T/out" "$T/studio.json"
check "one line of JSON" "[ \$(wc -l <'$T/studio.json') = 1 ]"
for key in '"order":5' '"convention":' '"coefficients":' '"window":' '"ringing":' '"timing_ms":' '"min_value":' '"negative_fraction":' '"l2_error":'; do
    grep -q "$key" "$T/studio.json"; check "JSON has $key" "[ $? = 0 ]"
done

expect "sh furnace irradiance" 0 "$B" sh white:1 --order 3 --irradiance --json
cp "$T/out" "$T/white.json"
expect "sh auto window" 0 "$B" sh sky --order 6 --window auto --json
cp "$T/out" "$T/auto.json"
expect "sh rotated" 0 "$B" sh sky --order 4 --rotate 90,0,0 --json
cp "$T/out" "$T/rot.json"
expect "sh unrotated" 0 "$B" sh sky --order 4 --json
cp "$T/out" "$T/plain.json"

if command -v python3 >/dev/null; then
    python3 - "$T" <<'EOF'
import json, math, sys
t = sys.argv[1]
fails = 0
def check(name, cond):
    global fails
    if not cond:
        print("FAILED: " + name, file=sys.stderr)
        fails += 1
s = json.load(open(t + "/studio.json"))
check("order 5", s["order"] == 5)
check("25 RGB coefficients", len(s["coefficients"]) == 25 and all(len(c) == 3 for c in s["coefficients"]))
check("window sloan 0.01", s["window"]["kind"] == "sloan" and abs(s["window"]["param"] - 0.01) < 1e-12)
check("ringing fields", all(len(s["ringing"][k]) == 3 for k in ("min_value", "negative_fraction", "l2_error")))
check("timing fields", all(k in s["timing_ms"] for k in ("projection_wall", "total")))
w = json.load(open(t + "/white.json"))
e00 = [w["coefficients"][0][ch] for ch in range(3)]
check("furnace: E00 = pi sqrt(4pi)", all(abs(v - math.pi * math.sqrt(4 * math.pi)) < 1e-6 for v in e00))
check("furnace: irradiance minimum = pi", all(abs(v - math.pi) < 1e-3 for v in w["ringing"]["irradiance_min_value"]))
check("furnace: quantity", w["quantity"] == "irradiance")
a = json.load(open(t + "/auto.json"))
check("auto window is non-negative", a["window"]["auto"] and a["window"]["nonnegative"] and min(a["ringing"]["min_value"]) >= -1e-9)
check("auto window: no negative energy", max(a["ringing"]["negative_fraction"]) == 0)
r, p = json.load(open(t + "/rot.json")), json.load(open(t + "/plain.json"))
# Band energies are invariant under rotation; a yaw of 90 degrees leaves the +Y-zonal part (band 1: y) alone.
for l in range(4):
    er = sum(r["coefficients"][l * l + i][0] ** 2 for i in range(2 * l + 1))
    ep = sum(p["coefficients"][l * l + i][0] ** 2 for i in range(2 * l + 1))
    check("band %d energy kept by the rotation" % l, abs(er - ep) <= 1e-6 * max(ep, 1e-12))
check("yaw keeps Y_1,-1 (y)", abs(r["coefficients"][1][0] - p["coefficients"][1][0]) < 1e-6)
check("yaw moves the rest", abs(r["coefficients"][3][0] - p["coefficients"][3][0]) > 1e-3)
sys.exit(1 if fails else 0)
EOF
    check "JSON parses and holds the expected values" "[ $? = 0 ]"
fi

expect "sh --reconstruct" 0 "$B" sh studio --order 4 --irradiance --reconstruct "$T/rec.exr"
check "reconstruction written" "[ -s '$T/rec.exr' ]"
cp "$T/rec.exr" "$T/rec.before"
expect_one_error "sh --reconstruct refuses to overwrite" "$B" sh studio --reconstruct "$T/rec.exr"
check "reconstruction untouched" "cmp -s '$T/rec.exr' '$T/rec.before'"
expect "sh --reconstruct --force" 0 "$B" sh studio --order 2 --reconstruct "$T/rec.exr" --force
expect "reconstruction is a readable map" 0 "$B" sh "$T/rec.exr" --order 2

expect_one_error "sh no map" "$B" sh
expect_one_error "sh bad order" "$B" sh sky --order 0
expect_one_error "sh order too high" "$B" sh sky --order 11
expect_one_error "sh bad window" "$B" sh sky --window triangle
expect_one_error "sh bad window family" "$B" sh sky --window auto:box
expect_one_error "sh bad sloan lambda" "$B" sh sky --window sloan:-1
expect_one_error "sh bad rotation" "$B" sh sky --rotate 1,2
expect_one_error "sh unknown flag" "$B" sh sky --bogus
expect_one_error "sh missing map file" "$B" sh "$T/nope.exr"
expect_one_error "sh bad spec" "$B" sh sky:elev=400
expect_one_error "sh reconstruct not exr" "$B" sh sky --reconstruct "$T/x.png"
check "nothing written for a refused run" "[ ! -e '$T/x.png' ]"
finish
