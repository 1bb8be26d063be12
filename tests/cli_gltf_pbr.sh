#!/usr/bin/env bash
# The shared glTF PBR samples (../shared/data/gltf-pbr, issue 13) end to end: each loads, `bounce info` (text and
# --json) lists its materials' textures and extensions, and it renders with raster (normal maps, texture
# transforms) and path under the validation layer (exit 0, finite), the unlit ones under the default environment
# said once (a non-finite pixel would add a warning line: none may appear). Skipped (77) when the samples are absent.
source "$(dirname "$0")/cli.sh" "$@"
D="${BOUNCE_SHARED_DATA:-$(dirname "$0")/../../shared/data}/gltf-pbr"
if [ ! -d "$D" ]; then
    echo "SKIPPED: shared test data gltf-pbr not found ($D)"
    exit 77
fi
samples="DamagedHelmet/glTF-Binary/DamagedHelmet.glb EnvironmentTest/glTF/EnvironmentTest.gltf
NormalTangentMirrorTest/glTF/NormalTangentMirrorTest.gltf TextureTransformTest/glTF/TextureTransformTest.gltf
AlphaBlendModeTest/glTF/AlphaBlendModeTest.gltf AnisotropyRotationTest/glTF/AnisotropyRotationTest.gltf
LightsPunctualLamp/glTF/LightsPunctualLamp.gltf"
for f in $samples; do
    n=$(basename "$f" | sed 's/\.[a-z]*$//')
    expect "$n: info --json" 0 "$B" info --json "$D/$f"
    check "$n: info --json lists every material" "python3 -c 'import json,sys; d=json.load(open(\"$T/out\")); \
sys.exit(0 if len(d[\"material_list\"]) == d[\"materials\"] and all(\"textures\" in m for m in d[\"material_list\"]) else 1)'"
    for m in raster path; do
        extra=""
        [ "$m" = path ] && extra="--spp 4"
        expect "$n: $m" 0 "$B" render "$D/$f" --method "$m" $extra --size 64x48 --out "$T/${n}_$m.exr"
        check "$n: $m: at most the default-environment line and the ignored-extension line on stderr" \
            "[ \"\$(grep -vc -e 'default environment' -e 'ignoring the glTF extension' '$T/err')\" = 0 ]"
    done
done
expect "TextureTransformTest: info text" 0 "$B" info "$D/TextureTransformTest/glTF/TextureTransformTest.gltf"
check "info shows the transform" "grep -q \"material 5 'All'\" '$T/out' && grep -q 'transform offset (-0.2, -0.1) rotation 0.3 rad scale (1.5, 1.5)' '$T/out'"
expect "LightsPunctualLamp: info text" 0 "$B" info "$D/LightsPunctualLamp/glTF/LightsPunctualLamp.gltf"
check "the ignored extension is named once on stderr" "[ \"\$(grep -c 'ignoring the glTF extension KHR_materials_transmission' '$T/err')\" = 1 ]"
check "info lists it per material and for the scene" "grep -q 'ignored: KHR_materials_transmission' '$T/out' && grep -q 'ignored extensions: KHR_materials_transmission' '$T/out'"
expect "EnvironmentTest: raster's default is the glTF BRDF" 0 "$B" render "$D/EnvironmentTest/glTF/EnvironmentTest.gltf" --method raster \
    --verbose --size 64x48 --out "$T/env_default.exr"
check "raster picks gltf for a scene with metallic-roughness materials" "grep -q 'raster: brdf gltf (split-sum environment light) (default for this scene)' '$T/err'"
# The path tracer's default follows raster's rule (issue 13), so both agree on a glTF file; --brdf still wins.
expect "EnvironmentTest: path's default is the glTF BRDF" 0 "$B" render "$D/EnvironmentTest/glTF/EnvironmentTest.gltf" --method path \
    --spp 2 --verbose --size 32x24 --out "$T/path_default.exr"
check "path picks gltf for the same scene, said once" "[ \"\$(grep -c 'path: brdf gltf (default for this scene)' '$T/err')\" = 1 ]"
expect "EnvironmentTest: path --brdf lambert" 0 "$B" render "$D/EnvironmentTest/glTF/EnvironmentTest.gltf" --method path \
    --brdf lambert --spp 2 --verbose --size 32x24 --out "$T/path_lambert.exr"
check "an explicit --brdf wins" "grep -q 'path: brdf lambert$' '$T/err'"
check "and renders another image" "! cmp -s '$T/path_default.exr' '$T/path_lambert.exr'"
finish
