#!/usr/bin/env bash
# Scenes that nothing lights (issue 13): no punctual light, no uniform emission, no environment given. bounce
# renders them under the default environment (studio) and says so in one stderr line; --env none keeps the
# black image a user may want, without the line; a scene that lights itself or names an environment is left
# alone. Also: unsupported optional glTF extensions are named once on stderr, a required one is refused.
source "$(dirname "$0")/cli.sh" "$@"

# One triangle facing +Z, no material (glTF's default: white, rough), no light, no camera, no environment.
tri() { # $1 = file, $2 = extra top-level JSON members (may be empty)
    printf '{"asset":{"version":"2.0"},%s"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0}%s}]}],' "$2" "$3" >"$1"
    printf '"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[-1,-1,0],"max":[1,1,0]}],' >>"$1"
    printf '"bufferViews":[{"buffer":0,"byteLength":36}],"buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,AACAvwAAgL8AAAAAAACAPwAAgL8AAAAAAAAAAAAAgD8AAAAA"}]%s}' "$4" >>"$1"
}
tri "$T/dark.gltf" "" "" ""
# Black reference of the render size.
expect "black map" 0 "$B" env constant:0,0,0 --width 64 --out "$T/black.exr"

# rmse of A against the black image (0 = black): bounce diff --json.
rmse() { "$B" diff "$1" "$T/black.exr" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["rmse"])'; }
nonzero() { python3 -c "import sys; sys.exit(0 if float('$1') > 0 else 1)"; }

for m in raster path; do
    expect "$m: unlit scene renders" 0 "$B" render "$T/dark.gltf" --method "$m" --size 64x32 --out "$T/dark_$m.exr"
    check "$m: one line says the default environment is used" \
        "[ \"\$(grep -c \"no light and no environment: lit by the default environment 'studio'\" '$T/err')\" = 1 ] && [ \"\$(wc -l <'$T/err')\" = 1 ]"
    r=$(rmse "$T/dark_$m.exr")
    check "$m: the image is not black (rmse against black $r)" "nonzero '$r'"
    expect "$m: --env none" 0 "$B" render "$T/dark.gltf" --method "$m" --env none --size 64x32 --out "$T/none_$m.exr"
    check "$m: --env none says nothing" "[ ! -s '$T/err' ]"
    r=$(rmse "$T/none_$m.exr")
    check "$m: --env none is black (rmse $r)" "[ '$r' = 0.0 ] || [ '$r' = 0 ]"
done

# A scene with its own light, or with an environment of its own, gets no default.
tri "$T/lit.gltf" '"extensionsUsed":["KHR_lights_punctual"],"extensions":{"KHR_lights_punctual":{"lights":[{"type":"directional","intensity":3}]}},' "" ""
sed -i 's/"nodes":\[{"mesh":0}\]/"nodes":[{"mesh":0},{"extensions":{"KHR_lights_punctual":{"light":0}}}]/; s/"scenes":\[{"nodes":\[0\]}\]/"scenes":[{"nodes":[0,1]}]/' "$T/lit.gltf"
expect "lit scene renders" 0 "$B" render "$T/lit.gltf" --size 64x32 --out "$T/lit.exr"
check "lit scene: no default-environment line" "! grep -q 'default environment' '$T/err'"
expect "explicit --env" 0 "$B" render "$T/dark.gltf" --env white --size 64x32 --out "$T/white.exr"
check "explicit --env: no default-environment line" "! grep -q 'default environment' '$T/err'"
expect "info of the unlit scene" 0 "$B" info "$T/dark.gltf"
check "info says what render will use" "grep -q \"nothing lights the scene (render uses 'studio')\" '$T/out'"

# Extensions: an unsupported optional one is named once (load and render each print one warning line), a
# required one is refused by name with one error line.
tri "$T/ext.gltf" '"extensionsUsed":["KHR_materials_sheen","KHR_materials_sheen","EXT_made_up"],' ',"material":0' \
    ',"materials":[{"extensions":{"KHR_materials_sheen":{"sheenColorFactor":[1,1,1]}}}]'
expect "optional extensions load" 0 "$B" info "$T/ext.gltf"
check "each unsupported extension named once, on one line" \
    "[ \"\$(grep -c 'ignoring the glTF extensions KHR_materials_sheen, EXT_made_up' '$T/err')\" = 1 ] && [ \"\$(wc -l <'$T/err')\" = 1 ]"
check "info lists the material's ignored extension" "grep -q 'ignored: KHR_materials_sheen' '$T/out'"
expect "info --json" 0 "$B" info --json "$T/ext.gltf"
check "info --json: ignored per material and per scene" "python3 -c 'import json,sys; d=json.load(open(\"$T/out\")); \
sys.exit(0 if d[\"material_list\"][0][\"ignored\"] == [\"KHR_materials_sheen\"] and d[\"ignored_extensions\"] == [\"KHR_materials_sheen\", \"EXT_made_up\"] else 1)'"
tri "$T/req.gltf" '"extensionsUsed":["EXT_made_up"],"extensionsRequired":["EXT_made_up"],' "" ""
expect_one_error "a required unsupported extension is refused" "$B" info "$T/req.gltf"
check "the error names it" "grep -q 'requires the unsupported glTF extension EXT_made_up' '$T/err'"
finish
