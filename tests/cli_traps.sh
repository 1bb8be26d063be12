#!/usr/bin/env bash
# Command-line traps and attacks (issue 9, items 7 and 11): options given to a method they do not apply to, inputs
# reported before outputs, typos in generated-map names, info --json, named pipes as inputs (no hang), an unbounded
# subdivision, outputs that cannot be written, dangling symbolic links, over-long names, empty arguments, outputs
# that are inputs. Each bad case: one error line, exit code 2, nothing written. (Mounted read-only and full file
# systems: cli_fs.sh.)
source "$(dirname "$0")/cli.sh" "$@"
small=(--size 32x18)

# ---- options scoped to their methods: every option of a method group, given to a method it does not apply to -----
# option:value (no value for flags) and the methods it applies to; the list must cover `render --help` (checked).
scoped=(
    "spp:4 path" "bounces:2 path" "seed:1 path" "jitter path" "strategy:mis path" "brdf:lambert path,raster,prt,rsm" "diagnostic:none path"
    "no-ambient raster"
    "rsm-size:64 rsm" "samples:16 rsm" "rmax:0.5 rsm" "indirect-scale:1 rsm" "lowres:2 rsm" "weights:paper rsm"
    "rotate-pattern rsm" "env-light:sh rsm" "aov rsm" "pattern:fixed rsm" "filter:none rsm" "sampling:flux rsm"
    "order:2 prt,rsm" "transport:shadowed prt,rsm" "rays:16 prt,rsm" "max-edge:0 prt,rsm" "max-vertices:100 prt,rsm"
    "bake-seed:1 prt,rsm" "window:none prt,rsm" "shading:pixel prt,rsm" "cache:$T/c.prt prt,rsm" "rebake prt,rsm"
    "compact prt,rsm" "basis:haar prt" "terms:10 prt" "select:area prt" "cube-size:16 prt" "fit:ls prt"
    "shadow-size:64 raster,rsm" "pcf:1 raster,rsm" "no-shadows raster,rsm"
    "sun:auto raster,rsm,prt"
    "target-error:0.1 path,prt,rsm"
    "compress:cpca prt"
    "bake-on:cpu prt" "bake-threads:2 prt"
    "subdiv:adaptive prt" "subdiv-error:0.1 prt"
    "visibility:both rsm" "temporal:4 rsm"
    "temporal-relax:4 rsm"
)
"$B" render --help >"$T/help"
# The options under the "--method M:" headings, and those of the main list that name a method.
listed=$(awk '/^--method [a-z]+:$/{on=1;next} /^$/{on=0} on&&/^  --/{print $1}' "$T/help"; grep -E '^  --.*\[--method ' "$T/help" | awk '{print $1}')
for o in $listed; do
    found=0
    for e in "${scoped[@]}"; do [ "--${e%%[: ]*}" = "$o" ] && found=1; done
    check "the test covers render $o" "[ $found = 1 ]"
done
for e in "${scoped[@]}"; do
    opt=${e%% *} applies=${e#* } name=${opt%%:*}
    args=(--"$name"); [ "$opt" != "$name" ] && args+=("${opt#*:}")
    for m in raster rsm path prt; do
        case ",$applies," in *",$m,"*) continue ;; esac
        expect_one_error "--$name refused under --method $m" "$B" render cornell --method "$m" "${args[@]}" "${small[@]}" --out "$T/s.exr"
        grep -q -- "--$name applies to --method .* only (this render uses --method $m)" "$T/err"
        check "the error names --$name, where it applies and --method $m" "[ $? = 0 ]"
    done
done
expect_one_error "prt options without an environment under rsm" "$B" render cornell --method rsm --order 4 "${small[@]}" --out "$T/s.exr"
grep -q -- '--order applies to --method rsm only with an environment map and --env-light prt' "$T/err"; check "rsm error says when --order applies" "[ $? = 0 ]"
expect_one_error "prt options with --env-light sh" "$B" render cornell --method rsm --env white --env-light sh --rays 8 "${small[@]}" --out "$T/s.exr"
expect_one_error "--env-light without an environment" "$B" render cornell --method rsm --env-light prt "${small[@]}" --out "$T/s.exr"
check "nothing written for a refused option" "[ ! -e '$T/s.exr' ] && [ ! -e '$T/s.png' ]"
expect_one_error "diff --heatmap-scale without --heatmap" "$B" diff "$T/x.exr" "$T/y.exr" --heatmap-scale 2

# ---- inputs before outputs ------------------------------------------------------------------------------------------
mkdir -p "$T/cwd" && touch "$T/cwd/render.exr" "$T/cwd/out.prt" "$T/cwd/out.exr" "$T/cwd/heat.png"
(cd "$T/cwd" && "$B" render missing.gltf) >"$T/out" 2>"$T/err"
check "render: a missing scene is reported, not the existing default output" "grep -q 'missing.gltf' '$T/err' && ! grep -q exists '$T/err'"
for c in "bake missing.gltf --out out.prt" "env missing.exr --out out.exr" "sh missing.exr --reconstruct out.exr" \
         "diff missing.exr missing2.exr --heatmap heat.png" "render --env missing.exr"; do
    (cd "$T/cwd" && "$B" $c) >"$T/out" 2>"$T/err"
    check "$c: names the missing input, not the existing output" "[ \$(wc -l <'$T/err') = 1 ] && grep -q 'missing.*exr\|missing.gltf' '$T/err' && ! grep -q exists '$T/err'"
done

# ---- a typo in a generated map's name lists the generated maps -----------------------------------------------------
for c in "render --env studo --out $T/s.exr" "env studo --out $T/s.exr" "sh studo"; do
    expect_one_error "$c" "$B" $c
    check "$c: lists the generated maps" "grep -q 'studo: no such file, and not a generated map' '$T/err' && grep -q 'studio\[' '$T/err' && grep -q 'sky\[' '$T/err'"
done

# ---- bounce scenes, bounce info --json ------------------------------------------------------------------------------
expect "scenes" 0 "$B" scenes
check "scenes: one default, said once" "[ \$(grep -c 'default' '$T/out') -ge 1 ] && [ \$(grep -c '(default)' '$T/out') = 1 ] && ! grep -q 'the default) (default' '$T/out'"
expect "info --json" 0 "$B" info cornell --json
cp "$T/out" "$T/info.json"
expect "info text" 0 "$B" info cornell
if command -v python3 >/dev/null; then
    python3 - "$T/info.json" "$T/out" <<'EOF'
import json, re, sys
j = json.load(open(sys.argv[1]))
text = open(sys.argv[2]).read()
n = [int(x) for x in re.search(r'(\d+) vertices, (\d+) triangles, (\d+) surfaces, (\d+) materials, (\d+) textures, (\d+) lights, (\d+) cameras', text).groups()]
ok = [j['vertices'], j['triangles'], j['surfaces'], j['materials'], j['textures'], len(j['lights']), len(j['cameras'])] == n
ok = ok and j['scene'] == 'cornell' and len(j['bounds_min_m']) == 3 and j['lights'][0]['type'] == 'spot'
ok = ok and ("light 0 '%s': spot, %g cd" % (j['lights'][0]['name'], j['lights'][0]['intensity'])) in text
sys.exit(0 if ok else 1)
EOF
    check "info --json: the counts, bounds and lights of the text" "[ $? = 0 ]"
fi

# ---- named pipes as inputs: refused at once, never opened for a blocking read ---------------------------------------
mkfifo "$T/p.gltf" "$T/p.exr" "$T/p.prt"
for c in "info $T/p.gltf" "render $T/p.gltf --out $T/s.exr" "render --env $T/p.exr --out $T/s.exr" "sh $T/p.exr" \
         "diff $T/p.exr $T/p.exr" "env $T/p.exr --out $T/s.exr" "bake $T/p.gltf --out $T/s.prt"; do
    expect_one_error "named pipe: $c" timeout 60 "$B" $c
    check "named pipe: $c: says so" "grep -q 'named pipe, not a regular file' '$T/err'"
done
expect "named pipe as --cache: read as unusable, not waited on" 0 timeout 120 "$B" render cornell --method prt --cache "$T/p.prt" \
    --rays 8 --max-edge 0 "${small[@]}" --out "$T/pc.exr"
grep -q 'named pipe' "$T/err"; check "--cache pipe: the warning names it" "[ $? = 0 ]"
check "--cache pipe left as it is" "[ -p '$T/p.prt' ]"

# ---- the subdivision's vertex budget is checked before any work -----------------------------------------------------
expect_one_error "bake --max-edge 1e-6 refused" timeout 60 "$B" bake cornell --max-edge 0.000001 --out "$T/b.prt"
grep -q 'vertex budget' "$T/err"; check "the error names the budget" "[ $? = 0 ]"
expect_one_error "render --method prt --max-edge 1e-6 refused" timeout 60 "$B" render cornell --method prt --max-edge 0.000001 --out "$T/s.exr"
expect "a given budget caps the subdivision instead" 0 "$B" bake cornell --max-edge 0.000001 --max-vertices 300 --rays 8 --out "$T/b.prt" --json
nv=$(grep -o '"bake_vertices":[0-9]*' "$T/out" | cut -d: -f2)
check "subdivided, and capped at 300 vertices" "[ '${nv:-0}' -gt 68 ] && [ '${nv:-0}' -le 300 ]"

# ---- outputs that cannot be written: refused before the work ---------------------------------------------------------
# (As root, permission bits do not stop writes; /proc/self takes no new files, for root too.)
expect_one_error "bake into a folder that takes no files" "$B" bake cornell --rays 8 --out /proc/self/x.prt
grep -q 'cannot write in folder /proc/self' "$T/err"; check "bake: says the folder takes no files (before baking)" "[ $? = 0 ]"
expect_one_error "render into a folder that takes no files" "$B" render "${small[@]}" --out /proc/self/x.exr
touch "$T/plainfile"
expect_one_error "output under a file" "$B" render "${small[@]}" --out "$T/plainfile/x.exr"
long=$(printf 'n%.0s' $(seq 260))
expect_one_error "output name over 255 bytes" "$B" render "${small[@]}" --shadow-size 64 --out "$T/$long.exr"
grep -q 'file name too long' "$T/err"; check "says the name is too long" "[ $? = 0 ]"
name250=$(printf 'm%.0s' $(seq 246))
expect "a 250-byte output name works (its temporary is shorter)" 0 "$B" render "${small[@]}" --shadow-size 64 --out "$T/$name250.exr"
check "250-byte outputs written" "[ -s '$T/$name250.exr' ] && [ -s '$T/$name250.png' ]"
ln -s "$T/nowhere.exr" "$T/dangling.exr"
expect_one_error "a dangling symbolic link at the output is not replaced unasked" "$B" render "${small[@]}" --out "$T/dangling.exr"
check "the link is still there" "[ -L '$T/dangling.exr' ] && [ ! -e '$T/nowhere.exr' ]"
expect "--force replaces it" 0 "$B" render "${small[@]}" --shadow-size 64 --force --out "$T/dangling.exr"
check "replaced by a file" "[ -f '$T/dangling.exr' ] && [ ! -L '$T/dangling.exr' ]"

# ---- empty arguments, outputs that are inputs --------------------------------------------------------------------------
expect_one_error "render ''" "$B" render '' "${small[@]}" --out "$T/e.exr"
expect_one_error "info ''" "$B" info ''
expect "export a scene" 0 "$B" export-scene cornell --out "$T/scene.gltf"
sum=$(md5sum <"$T/scene.gltf")
expect_one_error "bake --out the scene itself" "$B" bake "$T/scene.gltf" --rays 8 --out "$T/scene.gltf" --force
ln "$T/scene.gltf" "$T/hard.prt"
expect_one_error "bake --out a hard link to the scene" "$B" bake "$T/scene.gltf" --rays 8 --out "$T/hard.prt" --force
expect_one_error "export-scene over its input" "$B" export-scene "$T/scene.gltf" --out "$T/scene.gltf" --force
check "the scene is untouched" "[ \"\$(md5sum <'$T/scene.gltf')\" = '$sum' ]"
expect "a map" 0 "$B" env sky --width 64 --out "$T/map.exr"
sum=$(md5sum <"$T/map.exr")
expect_one_error "render --out its --env" "$B" render --env "$T/map.exr" "${small[@]}" --force --out "$T/map.exr"
expect_one_error "env --out its input" "$B" env "$T/map.exr" --force --out "$T/map.exr"
expect_one_error "sh --reconstruct its input" "$B" sh "$T/map.exr" --force --reconstruct "$T/map.exr"
check "the map is untouched" "[ \"\$(md5sum <'$T/map.exr')\" = '$sum' ]"

# ---- sh: a loader warning is printed once ------------------------------------------------------------------------------
if command -v python3 >/dev/null; then
    python3 - "$T/nan.exr" <<'EOF'
import struct, sys  # a 16x8 lat-long (envmap attribute), one float channel Y, one NaN texel, uncompressed (OpenEXR layout)
out, w, h = sys.argv[1], 16, 8
def attr(n, t, d): return n.encode() + b'\0' + t.encode() + b'\0' + struct.pack('<i', len(d)) + d
box = struct.pack('<iiii', 0, 0, w - 1, h - 1)
hdr = (struct.pack('<ii', 20000630, 2) + attr('channels', 'chlist', b'Y\0' + struct.pack('<iB3xii', 2, 0, 1, 1) + b'\0')
       + attr('compression', 'compression', b'\0') + attr('dataWindow', 'box2i', box) + attr('displayWindow', 'box2i', box)
       + attr('lineOrder', 'lineOrder', b'\0') + attr('pixelAspectRatio', 'float', struct.pack('<f', 1))
       + attr('screenWindowCenter', 'v2f', struct.pack('<ff', 0, 0)) + attr('screenWindowWidth', 'float', struct.pack('<f', 1))
       + attr('envmap', 'envmap', b'\0') + b'\0')  # ENVMAP_LATLONG: sh converts it as an OpenEXR lat-long map
rows = [struct.pack('<ii', y, 4 * w) + b''.join(struct.pack('<f', float('nan') if (x, y) == (3, 2) else 1.0) for x in range(w)) for y in range(h)]
offsets = [len(hdr) + 8 * h + sum(len(r) for r in rows[:y]) for y in range(h)]
open(out, 'wb').write(hdr + b''.join(struct.pack('<Q', o) for o in offsets) + b''.join(rows))
EOF
    expect "sh of a map with a NaN" 0 "$B" sh "$T/nan.exr" --order 2
    check "sh: the NaN warning once" "[ \$(grep -c 'NaN/Inf samples replaced' '$T/err') = 1 ]"
fi
# ---- bake --target-error / --env and view --order (issue 12): one error line naming the flag, exit 2 ----------------
expect_one_error "bake --target-error 0" "$B" bake prt-object --target-error 0
expect_one_error "bake --target-error x" "$B" bake prt-object --target-error x
expect_one_error "bake --target-error with glossy" "$B" bake prt-object --transport glossy --target-error 0.05
grep -q -- '--target-error' "$T/err"; check "the glossy refusal names --target-error" "[ $? = 0 ]"
expect_one_error "bake --target-error without a map" "$B" bake cornell --target-error 0.05
expect_one_error "bake --env with --order" "$B" bake prt-object --order 3 --env sky
grep -q -- '--env' "$T/err"; check "the refusal names --env" "[ $? = 0 ]"
expect_one_error "view --order 0" "$B" view prt-object --order 0 --frames 1
expect_one_error "view --order 11" "$B" view prt-object --order 11 --frames 1
expect_one_error "view --hysteresis -1" "$B" view prt-object --hysteresis -1 --frames 1
expect_one_error "view --hysteresis 11" "$B" view prt-object --hysteresis 11 --frames 1
for b in zh sg pc; do
    expect_one_error "view --basis $b --hysteresis 1" "$B" view prt-object --mode prt --basis $b --hysteresis 1 --frames 1
done
# view --target-error (the prt mode's SH selector): refused under another --mode, out of range, without a map; all
# before any window opens, so no display is needed.
for m in raster rsm; do
    expect_one_error "view --target-error under --mode $m" "$B" view prt-object --mode "$m" --target-error 0.05 --frames 1
    grep -q -- "--target-error applies to --mode prt only (this view starts in --mode $m)" "$T/err"
    check "the refusal names --target-error, the prt mode and --mode $m" "[ $? = 0 ]"
done
expect_one_error "view --target-error 0" "$B" view prt-object --target-error 0 --frames 1
expect_one_error "view --target-error x" "$B" view prt-object --target-error x --frames 1
expect_one_error "view --target-error without a map" "$B" view cornell --target-error 0.05 --frames 1
grep -q -- '--target-error needs an environment map' "$T/err"; check "the refusal says it needs a map" "[ $? = 0 ]"
# Interreflected Haar (issue 10): 0 bounces is Haar's only (SH needs 1..8), --bake-on chooses for interreflected
# transport only, view --transport takes what render --basis haar does.
expect_one_error "sh interreflected:0" "$B" render cornell --method prt --transport interreflected:0 "${small[@]}" --out "$T/s.exr"
expect_one_error "haar shadowed --bake-on cpu" "$B" render cornell --method prt --basis haar --bake-on cpu "${small[@]}" --out "$T/s.exr"
for bad in glossy shadowed:1 interreflected:9 interreflected:x sun; do
    expect_one_error "view --transport $bad" "$B" view cornell --mode prt --transport "$bad" --frames 1
done
check "nothing written for the interreflected traps" "[ ! -e '$T/s.exr' ]"
# ---- issue 13 (anisotropy, the path default): bad KHR_materials_anisotropy values and a --brdf the RSM diagnostic
# cannot use, each one error line naming the file or the flag, exit 2 ------------------------------------------------
aniso() { # $1 = file, $2 = the extension's JSON object
    printf '{"asset":{"version":"2.0"},"extensionsUsed":["KHR_materials_anisotropy"],"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],' >"$1"
    printf '"materials":[{"extensions":{"KHR_materials_anisotropy":%s}}],' "$2" >>"$1"
    printf '"meshes":[{"primitives":[{"attributes":{"POSITION":0},"material":0}]}],' >>"$1"
    printf '"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[-1,-1,0],"max":[1,1,0]}],' >>"$1"
    printf '"bufferViews":[{"buffer":0,"byteLength":36}],"buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,AACAvwAAgL8AAAAAAACAPwAAgL8AAAAAAAAAAAAAgD8AAAAA"}]}' >>"$1"
}
aniso "$T/aniso_neg.gltf" '{"anisotropyStrength":-0.5}'
expect_one_error "negative anisotropyStrength" "$B" render "$T/aniso_neg.gltf" --method raster "${small[@]}" --out "$T/s.exr"
check "the error names the file and the extension" "grep -q 'aniso_neg.gltf' '$T/err' && grep -q 'KHR_materials_anisotropy' '$T/err'"
aniso "$T/aniso_str.gltf" '{"anisotropyStrength":"strong"}'
expect_one_error "anisotropyStrength not a number" "$B" render "$T/aniso_str.gltf" --method path --spp 2 "${small[@]}" --out "$T/s.exr"
check "the error names the file and the extension" "grep -q 'aniso_str.gltf' '$T/err' && grep -q 'malformed KHR_materials_anisotropy' '$T/err'"
aniso "$T/aniso_tex.gltf" '{"anisotropyStrength":0.5,"anisotropyTexture":{"index":7}}'
expect_one_error "anisotropyTexture out of range" "$B" render "$T/aniso_tex.gltf" --method raster "${small[@]}" --out "$T/s.exr"
check "the error names the file" "grep -q 'aniso_tex.gltf' '$T/err'"
expect_one_error "--brdf gltf with --diagnostic rsm" "$B" render cornell --method path --diagnostic rsm --brdf gltf --spp 2 "${small[@]}" --out "$T/s.exr"
check "the error names --brdf and --diagnostic rsm" "grep -q -- '--brdf gltf does not apply to --diagnostic rsm' '$T/err'"
check "nothing written for a refused value" "[ ! -e '$T/s.exr' ]"
# ---- adaptive subdivision (issue 12): bad values, one line naming the flag, exit 2 -----------------------------------
expect_one_error "bake --subdiv-error 0" "$B" bake prt-object --subdiv adaptive --subdiv-error 0 --out "$T/a.prt"
grep -q -- "--subdiv-error" "$T/err"
expect_one_error "bake --subdiv-error -1" "$B" bake prt-object --subdiv adaptive --subdiv-error -1 --out "$T/a.prt"
expect_one_error "bake --subdiv-error nan" "$B" bake prt-object --subdiv adaptive --subdiv-error nan --out "$T/a.prt"
expect_one_error "bake --subdiv fine" "$B" bake prt-object --subdiv fine --out "$T/a.prt"
grep -q -- "--subdiv" "$T/err"
expect_one_error "bake --subdiv-error without adaptive" "$B" bake prt-object --subdiv-error 0.1 --out "$T/a.prt"
grep -q -- "--subdiv-error applies to --subdiv adaptive only" "$T/err"
expect_one_error "bake --subdiv adaptive --shard" "$B" bake prt-object --subdiv adaptive --shard 0/2 --out "$T/a.part"
expect_one_error "bake --basis haar --subdiv adaptive" "$B" bake prt-object --basis haar --subdiv adaptive --out "$T/a.prt"
expect_one_error "render --subdiv-error 0" "$B" render prt-object --method prt --subdiv adaptive --subdiv-error 0 "${small[@]}" --out "$T/a.exr"
grep -q -- "--subdiv-error" "$T/err"
expect_one_error "render --subdiv-error without adaptive" "$B" render prt-object --method prt --subdiv-error 0.2 "${small[@]}" --out "$T/a.exr"
expect_one_error "render --basis haar --subdiv adaptive" "$B" render prt-object --method prt --basis haar --subdiv adaptive "${small[@]}" --out "$T/a.exr"
check "no adaptive output written" "[ ! -e '$T/a.prt' ] && [ ! -e '$T/a.exr' ] && [ ! -e '$T/a.part' ]"
# ---- --method prt --brdf: gltf only with shadowed glossy transport on the SH basis, glossy only with glossy transport ----
for bad in "--brdf gltf" "--brdf gltf --transport interreflected" "--brdf gltf --transport glossy:1" \
           "--brdf gltf --transport glossy --basis haar" "--brdf gltf --transport glossy --compress cpca" \
           "--brdf gltf --transport glossy --cache $T/g.prt" "--brdf glossy --transport shadowed" "--brdf lambert --transport glossy"; do
    expect_one_error "render --method prt $bad" "$B" render cornell --method prt --env white $bad "${small[@]}" --out "$T/s.exr"
    check "prt $bad: the error names --brdf" "grep -q -- '--brdf' '$T/err'"
done
check "nothing written for a refused --brdf" "[ ! -e '$T/s.exr' ] && [ ! -e '$T/g.prt' ]"
# --visibility (issue 14, indirect visibility): bad modes and step counts name the flag, exit 2, write nothing.
for v in rays both:0 both:33 both:x none:4 "" both: ; do
    expect_one_error "render --visibility '$v'" "$B" render cornell --method rsm --visibility "$v" "${small[@]}" --out "$T/vis.exr"
    check "the --visibility '$v' error names the flag" "grep -q -- '--visibility' '$T/err'"
done
expect_one_error "render --visibility both --sampling flux" "$B" render cornell --method rsm --visibility both --sampling flux "${small[@]}" --out "$T/vis.exr"
check "the flux refusal names both flags" "grep -q -- '--visibility both does not apply with --sampling flux' '$T/err'"
check "no --visibility output written" "[ ! -e '$T/vis.exr' ]"
# ---- view --basis zh|sg|pc (issue 11): options that do not apply and bad values, one error line, exit 2, before any
# window (so no display is needed) -------------------------------------------------------------------------------------
for bad in "--basis pca" "--basis sh --terms 4" "--basis sh --fit ls" "--basis haar --order 3" "--basis haar --terms 3" \
           "--basis zh --cube-size 8" "--basis zh --fit ls" "--basis zh --terms 65" "--basis zh --transport shadowed" \
           "--basis sg --order 4" "--basis sg --terms 101" "--basis sg --fit l1" "--basis pc --fit ls" "--basis pc --terms 25" \
           "--basis pc --cube-size 8 --terms 54" "--basis pc --transport interreflected" "--basis sg --transport glossy" \
           "--basis zh --target-error 0.05" "--basis pc --target-error 0.05"; do
    expect_one_error "view $bad" "$B" view prt-object --mode prt $bad --frames 1
    check "view $bad: the error is the viewer's" "grep -q '^bounce: error: view: ' '$T/err'"
done
check "nothing partial left behind" "[ -z \"\$(ls -A '$T' | grep -E '\\.tmp\\.')\" ]"
finish
