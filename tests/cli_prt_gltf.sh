#!/usr/bin/env bash
# render --method prt --transport glossy --brdf gltf (issue 13, docs/prt.md "Glossy transport for the glTF BRDF"):
# both shadings render, the verbose line names the glTF transport and its bytes, nothing is cached, and the image is
# not the Phong glossy transport's. (Bad combinations: cli_traps.sh.)
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache"
g=(render prt-object --method prt --env sky:sun=0 --transport glossy --order 3 --rays 16 --size 32x18)
expect "prt glTF glossy, per vertex" 0 "$B" "${g[@]}" --brdf gltf --verbose --out "$T/gv.exr"
grep -q "prt: glTF glossy transport, order 3, 16 rays, .* vertices baked in .* s on the CPU (not cached), 972 bytes per vertex" "$T/err"
check "verbose: the glTF transport, its order, rays and bytes per vertex (9 x 9 x 3 floats)" "[ $? = 0 ]"
check "nothing cached" "[ -z \"\$(find '$T/cache' -name '*.prt' 2>/dev/null)\" ]"
expect "prt glTF glossy, per pixel" 0 "$B" "${g[@]}" --brdf gltf --shading pixel --out "$T/gp.exr"
expect "prt Phong glossy" 0 "$B" "${g[@]}" --out "$T/ph.exr"
expect "diff glTF / Phong" 0 "$B" diff "$T/gv.exr" "$T/ph.exr"
check "the glTF image is not the Phong one (rel_mse > 1e-4)" "awk '/^rel_mse/{exit !(\$2 > 1e-4)}' '$T/out' && grep -q 'nonfinite_test *0' '$T/out'"
expect "diff per pixel / per vertex" 0 "$B" diff "$T/gp.exr" "$T/gv.exr"
check "per-pixel image finite" "grep -q 'nonfinite_test *0' '$T/out'"
finish
