#!/usr/bin/env bash
# bounce diff from the command line, on EXRs this script makes itself (bounce env / bounce render, and small
# uncompressed EXRs written by python3 for masks and NaN pixels): closed-form metrics in the JSON, masks, the
# heatmap PNG (written, never overwritten unasked), and one error line with exit code 2 for every bad input.
source "$(dirname "$0")/cli.sh" "$@"

# (Under ASan, cli.sh gives the preloaded Vulkan driver to bounce only: python3 and grep run without it.)
run_bounce() { "$B" "$@"; }

have_py=0
command -v python3 >/dev/null && have_py=1

# Inputs: 32x16 constant maps. A = (0.75, 0.5, 0.5) against B = (0.5, 0.5, 0.5): one channel in three is off by
# d = 0.25 everywhere.
expect "make A" 0 run_bounce env constant:0.75,0.5,0.5 --width 32 --out "$T/a.exr"
expect "make B" 0 run_bounce env constant:0.5,0.5,0.5 --width 32 --out "$T/b.exr"
expect "render R" 0 run_bounce render --size 32x18 --shadow-size 64 --out "$T/r.exr"
expect "render R2" 0 run_bounce render --size 32x18 --shadow-size 64 --env constant:0.2,0.3,0.4 --out "$T/r2.exr"

# JSON check: python3 FILE 'EXPR' evaluates EXPR with j = the parsed object (skipped without python3).
jcheck() {
    local name=$1 expr=$2
    if [ $have_py = 1 ]; then
        python3 -c "import json,math,sys; j=json.load(open(sys.argv[1])); sys.exit(0 if ($expr) else 1)" "$T/out"
        check "$name" "[ $? = 0 ]"
    fi
}

expect "diff A B --json" 0 run_bounce diff "$T/a.exr" "$T/b.exr" --json
cp "$T/out" "$T/ab.json"
for k in rmse rel_mse mae smape max_abs max_pixel psnr_tonemapped_db pixels nonfinite_test nonfinite_ref channel \
         exposure_ev rel_mse_eps smape_eps width height test reference mask; do
    grep -q "\"$k\":" "$T/out"; check "JSON has $k" "[ $? = 0 ]"
done
check "stderr quiet" "[ ! -s '$T/err' ]"
jcheck "pixels = 512" "j['pixels'] == 512 and j['width'] == 32 and j['height'] == 16"
jcheck "rmse = d/sqrt(3)" "abs(j['rmse'] - 0.25/math.sqrt(3)) < 1e-7"
jcheck "mae = d/3" "abs(j['mae'] - 0.25/3) < 1e-7"
jcheck "rel_mse = d^2/(b^2+eps)/3" "abs(j['rel_mse'] - 0.0625/(0.25+0.01)/3) < 1e-7"
jcheck "smape = 2d/(a+b+eps)/3" "abs(j['smape'] - 0.5/(1.25+0.01)/3) < 1e-7"
jcheck "max_abs = d at (0,0,R)" "j['max_abs'] == 0.25 and j['max_pixel'] == {'x': 0, 'y': 0, 'channel': 'R'}"
jcheck "psnr finite" "j['psnr_tonemapped_db'] > 20 and j['psnr_tonemapped_db'] < 60"
jcheck "settings" "j['channel'] == 'rgb' and j['exposure_ev'] == 0 and j['rel_mse_eps'] == 0.01 and j['mask'] is None"
jcheck "no non-finite" "j['nonfinite_test'] == 0 and j['nonfinite_ref'] == 0"

expect "diff B A --json" 0 run_bounce diff "$T/b.exr" "$T/a.exr" --json
jcheck "swapped: rel_mse divides by the other image" "abs(j['rel_mse'] - 0.0625/(0.5625+0.01)/3) < 1e-7"
jcheck "swapped: symmetric metrics agree" "j['rmse'] == json.load(open('$T/ab.json'))['rmse']"

expect "luminance" 0 run_bounce diff "$T/a.exr" "$T/b.exr" --json --channel luminance --exposure 1.5
jcheck "luminance: d * 0.2126" "abs(j['rmse'] - 0.25*0.2126) < 1e-6 and j['max_pixel']['channel'] == 'Y'"
jcheck "exposure recorded" "j['exposure_ev'] == 1.5 and j['channel'] == 'luminance'"

expect "identical" 0 run_bounce diff "$T/r.exr" "$T/r.exr" --json
jcheck "identical: zero, PSNR null (infinite)" "j['rmse'] == 0 and j['max_abs'] == 0 and j['psnr_tonemapped_db'] is None and j['pixels'] == 576"
expect "two renders" 0 run_bounce diff "$T/r2.exr" "$T/r.exr" --json
jcheck "two renders differ" "j['rmse'] > 0 and 0 <= j['max_pixel']['x'] < 32 and 0 <= j['max_pixel']['y'] < 18"
expect "text output" 0 run_bounce diff "$T/r2.exr" "$T/r.exr"
for k in rmse rel_mse mae smape max_abs psnr_tonemapped_db pixels; do
    grep -q "^$k " "$T/out"; check "text has $k" "[ $? = 0 ]"
done

# Heatmap: written (a PNG), refused the second time without --force (file untouched), replaced with --force.
expect "heatmap" 0 run_bounce diff "$T/r2.exr" "$T/r.exr" --heatmap "$T/heat.png"
check "heatmap written" "[ -s '$T/heat.png' ]"
check "heatmap is a PNG" "[ \"\$(head -c 4 '$T/heat.png' | od -An -tx1 | tr -d ' ')\" = 89504e47 ]"
sum=$(md5sum <"$T/heat.png")
expect_one_error "heatmap exists" run_bounce diff "$T/a.exr" "$T/b.exr" --heatmap "$T/heat.png"
grep -q 'use --force' "$T/err"; check "error names --force" "[ $? = 0 ]"
check "heatmap untouched" "[ \"\$(md5sum <'$T/heat.png')\" = '$sum' ]"
expect "heatmap --force" 0 run_bounce diff "$T/a.exr" "$T/b.exr" --heatmap "$T/heat.png" --heatmap-scale 0.5 --force --json
check "heatmap replaced" "[ \"\$(md5sum <'$T/heat.png')\" != '$sum' ]"
jcheck "heatmap scale recorded" "j['heatmap_scale'] == 0.5 and j['heatmap'].endswith('heat.png')"

# Masks (EXRs written by python3: uncompressed scanline, float channels).
if [ $have_py = 1 ]; then
    cat >"$T/mkexr.py" <<'EOF'
# mkexr.py OUT W H CHANNELS EXPR: a NO_COMPRESSION scanline EXR whose channel c at (x, y) is EXPR (python, with
# x, y, c, nan, inf); channels are written in sorted order as the format requires.
import struct, sys
out, w, h, chans, expr = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sorted(sys.argv[4].split(',')), sys.argv[5]
nan, inf = float('nan'), float('inf')
def attr(name, typ, data): return name.encode() + b'\0' + typ.encode() + b'\0' + struct.pack('<i', len(data)) + data
chl = b''.join(c.encode() + b'\0' + struct.pack('<iB3xii', 2, 0, 1, 1) for c in chans) + b'\0'
box = struct.pack('<iiii', 0, 0, w - 1, h - 1)
hdr = (struct.pack('<ii', 20000630, 2) + attr('channels', 'chlist', chl) + attr('compression', 'compression', b'\0')
       + attr('dataWindow', 'box2i', box) + attr('displayWindow', 'box2i', box) + attr('lineOrder', 'lineOrder', b'\0')
       + attr('pixelAspectRatio', 'float', struct.pack('<f', 1)) + attr('screenWindowCenter', 'v2f', struct.pack('<ff', 0, 0))
       + attr('screenWindowWidth', 'float', struct.pack('<f', 1)) + b'\0')
lines = []
for y in range(h):
    data = b''.join(struct.pack('<f', float(eval(expr))) for c in chans for x in range(w))
    lines.append(struct.pack('<ii', y, len(data)) + data)
pos, table = len(hdr) + 8 * h, b''
for l in lines:
    table += struct.pack('<Q', pos)
    pos += len(l)
open(out, 'wb').write(hdr + table + b''.join(lines))
EOF
    mk() { python3 "$T/mkexr.py" "$@"; }
    mk "$T/left.exr" 32 16 Y '1.0 if x < 16 else 0.0'
    mk "$T/alpha.exr" 32 16 R,G,B,A '(1.0 if y < 4 else 0.0) if c == "A" else 1.0'
    mk "$T/none.exr" 32 16 Y '0.5'
    mk "$T/small.exr" 32 8 Y '1'
    mk "$T/nan.exr" 32 16 R,G,B 'nan if (x, y, c) == (3, 2, "R") else inf if (x, y, c) == (4, 2, "G") else 0.75 if c == "R" else 0.5'
    expect "mask: Y" 0 run_bounce diff "$T/a.exr" "$T/b.exr" --mask "$T/left.exr" --json --heatmap "$T/masked.png"
    jcheck "mask: Y > 0.5 on the left half" "j['pixels'] == 256 and j['mask'].endswith('left.exr') and abs(j['rmse'] - 0.25/math.sqrt(3)) < 1e-7"
    check "masked heatmap written" "[ -s '$T/masked.png' ]"
    expect "mask: alpha" 0 run_bounce diff "$T/a.exr" "$T/b.exr" --mask "$T/alpha.exr" --json
    jcheck "mask: alpha wins over R" "j['pixels'] == 4 * 32"
    expect_one_error "mask selects nothing (0.5 is not > 0.5)" run_bounce diff "$T/a.exr" "$T/b.exr" --mask "$T/none.exr" --heatmap "$T/h1.png"
    grep -q 'none.exr' "$T/err"; check "empty-mask error names the mask" "[ $? = 0 ]"
    expect_one_error "mask of another size" run_bounce diff "$T/a.exr" "$T/b.exr" --mask "$T/small.exr"
    grep -q 'small.exr' "$T/err"; check "mask-size error names the mask" "[ $? = 0 ]"
    head -c 150 "$T/left.exr" >"$T/trunc_mask.exr"
    expect_one_error "truncated mask" run_bounce diff "$T/a.exr" "$T/b.exr" --mask "$T/trunc_mask.exr" --heatmap "$T/h1.png"
    # NaN/Inf in the test image: replaced by 0 with a warning, counted, compared as 0.
    expect "NaN input" 0 run_bounce diff "$T/nan.exr" "$T/b.exr" --json
    jcheck "NaN/Inf counted" "j['nonfinite_test'] == 2 and j['nonfinite_ref'] == 0"
    jcheck "NaN compared as 0: max 0.5 at (3, 2, R)" "j['max_abs'] == 0.5 and j['max_pixel'] == {'x': 3, 'y': 2, 'channel': 'R'}"
    grep -q 'NaN/Inf' "$T/err"; check "NaN warning on stderr" "[ $? = 0 ]"
    ! grep -q '^bounce: error' "$T/err"; check "NaN is a warning, not an error" "[ $? = 0 ]"
fi

# Bad input: one error line, exit code 2, no heatmap written.
expect_one_error "size mismatch" run_bounce diff "$T/r.exr" "$T/a.exr" --heatmap "$T/h1.png"
grep -q '32x18' "$T/err" && grep -q '32x16' "$T/err"; check "size error gives both sizes" "[ $? = 0 ]"
expect_one_error "missing test file" run_bounce diff "$T/missing.exr" "$T/a.exr" --heatmap "$T/h1.png"
grep -q 'missing.exr' "$T/err"; check "error names the file" "[ $? = 0 ]"
expect_one_error "missing reference" run_bounce diff "$T/a.exr" "$T/missing.exr"
expect_one_error "missing mask" run_bounce diff "$T/a.exr" "$T/b.exr" --mask "$T/missing_mask.exr"
grep -q 'missing_mask.exr' "$T/err"; check "mask error names the mask" "[ $? = 0 ]"
head -c 200 "$T/a.exr" >"$T/trunc.exr"
expect_one_error "truncated EXR" run_bounce diff "$T/trunc.exr" "$T/b.exr"
echo "not an image" >"$T/text.exr"
expect_one_error "not an image" run_bounce diff "$T/a.exr" "$T/text.exr"
expect_one_error "heatmap not png" run_bounce diff "$T/a.exr" "$T/b.exr" --heatmap "$T/h1.exr"
expect_one_error "heatmap folder missing" run_bounce diff "$T/a.exr" "$T/b.exr" --heatmap "$T/no/such/h.png"
expect_one_error "bad channel" run_bounce diff "$T/a.exr" "$T/b.exr" --channel alpha
expect_one_error "bad exposure" run_bounce diff "$T/a.exr" "$T/b.exr" --exposure lots
expect_one_error "bad heatmap scale" run_bounce diff "$T/a.exr" "$T/b.exr" --heatmap-scale 0
expect_one_error "one image" run_bounce diff "$T/a.exr"
expect_one_error "three images" run_bounce diff "$T/a.exr" "$T/b.exr" "$T/r.exr"
check "no heatmap from failed runs" "[ ! -e '$T/h1.png' ] && [ ! -e '$T/h1.exr' ]"
check "nothing partial left behind" "[ -z \"\$(ls -A '$T' | grep -E '\\.tmp\\.')\" ]"

expect "help" 0 run_bounce diff --help
for o in mask json heatmap heatmap-scale exposure channel force; do
    grep -q -- "--$o" "$T/out"; check "diff --help lists --$o" "[ $? = 0 ]"
done
expect "listed in bounce --help" 0 run_bounce --help
grep -q '^  diff ' "$T/out"; check "bounce --help lists diff" "[ $? = 0 ]"
finish
