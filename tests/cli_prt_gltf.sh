#!/usr/bin/env bash
# render --method prt --transport glossy --brdf gltf (issue 13, docs/prt.md "Glossy transport for the glTF BRDF"):
# both shadings render, the verbose line names the glTF transport and its bytes, the bake is cached (one file, read
# back by the next render, which gives the same image; --rebake bakes again), and the image is not the Phong glossy
# transport's. (Bad combinations: cli_traps.sh.)
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache"
g=(render prt-object --method prt --env sky:sun=0 --transport glossy --order 3 --rays 16 --size 32x18)
expect "prt glTF glossy, per vertex" 0 "$B" "${g[@]}" --brdf gltf --verbose --out "$T/gv.exr"
grep -q "prt: glTF glossy transport, order 3, 16 rays, .* vertices baked in .* s on CPU: .*, 972 bytes per vertex" "$T/err"
check "verbose: the glTF transport, its order, rays and bytes per vertex (9 x 9 x 3 floats)" "[ $? = 0 ]"
check "one cache file" "[ \"\$(find '$T/cache' -name '*.prt' | wc -l)\" = 1 ]"
expect "prt glTF glossy, per pixel (from the cache)" 0 "$B" "${g[@]}" --brdf gltf --shading pixel --verbose --out "$T/gp.exr"
check "the second render reads the cache" "grep -q 'glTF glossy transport, order 3, 16 rays, .* vertices (baked in' '$T/err' && ! grep -q 'baking' '$T/err'"
expect "prt glTF glossy, per vertex again (from the cache)" 0 "$B" "${g[@]}" --brdf gltf --out "$T/gv2.exr"
expect "diff cached / baked" 0 "$B" diff "$T/gv2.exr" "$T/gv.exr"
check "the cached transport renders the baked one's image (rel_mse 0)" "awk '/^rel_mse/{exit !(\$2 == 0)}' '$T/out'"
expect "prt glTF glossy --rebake" 0 "$B" "${g[@]}" --brdf gltf --rebake --out "$T/gr.exr"
check "--rebake bakes again" "grep -q 'rebake asked, baking the glTF glossy transport' '$T/err'"
expect "prt glTF glossy --order 2 (another key)" 0 "$B" "${g[@]}" --brdf gltf --order 2 --out "$T/g2.exr"
check "another order is another cache file" "grep -q 'no cache yet' '$T/err' && [ \"\$(find '$T/cache' -name '*.prt' | wc -l)\" = 2 ]"
expect "prt Phong glossy" 0 "$B" "${g[@]}" --out "$T/ph.exr"
expect "diff glTF / Phong" 0 "$B" diff "$T/gv.exr" "$T/ph.exr"
check "the glTF image is not the Phong one (rel_mse > 1e-4)" "awk '/^rel_mse/{exit !(\$2 > 1e-4)}' '$T/out' && grep -q 'nonfinite_test *0' '$T/out'"
expect "diff per pixel / per vertex" 0 "$B" diff "$T/gp.exr" "$T/gv.exr"
check "per-pixel image finite" "grep -q 'nonfinite_test *0' '$T/out'"
finish
