#!/usr/bin/env bash
# bounce render --method rsm from the command line (validation on: any message is exit 3): every option renders,
# --aov writes the direct and indirect layers (and environment: PRT's environment light with a map), bad values get one error line and exit 2 with nothing written, and
# the viewer's rsm mode runs under Xvfb when it is installed.
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache" # PRT transport (environment light) and pipeline caches stay in the test's folder
small=(--size 48x27 --shadow-size 128 --rsm-size 32 --samples 16)

expect "rsm cornell" 0 "$B" render cornell --method rsm "${small[@]}" --out "$T/c.exr"
check "c.exr written" "[ -s '$T/c.exr' ]"
check "c.png written" "[ -s '$T/c.png' ]"
expect "rsm cornell-open (sun + sky; PRT environment light)" 0 "$B" render cornell-open --method rsm "${small[@]}" --rays 128 --out "$T/o.exr"
expect "rsm --aov" 0 "$B" render cornell --method rsm "${small[@]}" --aov --out "$T/aov.exr"
grep -aq 'direct.R' "$T/aov.exr"; check "aov.exr has the direct layer" "[ $? = 0 ]"
grep -aq 'indirect.R' "$T/aov.exr"; check "aov.exr has the indirect layer" "[ $? = 0 ]"
grep -aq 'indirect.R' "$T/c.exr"; check "no AOV layers without --aov" "[ $? != 0 ]"
# An environment map: PRT's shadowed environment light replaces the raster renderer's unshadowed SH irradiance
# (--env-light prt, the default) and comes out as its own layer. It must bring RSM closer to the path tracer than
# the unshadowed term does (measured at these settings: mean absolute error 0.029 against 0.052).
envs=(--size 64x36 --shadow-size 128 --rsm-size 32 --samples 64)
expect "rsm + PRT environment, --aov" 0 "$B" render cornell-open --method rsm "${envs[@]}" --max-edge 0.25 --rays 256 --aov --out "$T/e_prt.exr"
grep -aq 'environment.R' "$T/e_prt.exr"; check "the environment layer is written" "[ $? = 0 ]"
expect "rsm + SH environment" 0 "$B" render cornell-open --method rsm "${envs[@]}" --env-light sh --aov --out "$T/e_sh.exr"
grep -aq 'environment.R' "$T/e_sh.exr"; check "--env-light sh: no environment layer" "[ $? != 0 ]"
grep -aq 'environment.R' "$T/aov.exr"; check "no environment map: no environment layer" "[ $? != 0 ]"
expect "path reference for the environment" 0 "$B" render cornell-open --method path --size 64x36 --spp 64 --out "$T/e_path.exr"
mae() { "$B" diff "$1" "$T/e_path.exr" --json | sed -n 's/^ *"mae": \([0-9.e+-]*\),*$/\1/p'; }
m_prt=$(mae "$T/e_prt.exr"); m_sh=$(mae "$T/e_sh.exr")
echo "mean absolute error against the path tracer: PRT environment $m_prt, SH environment $m_sh"
check "PRT's environment light is closer to the path tracer than the SH irradiance (bound 0.8x)" \
    "awk -v a='$m_prt' -v b='$m_sh' 'BEGIN { exit !(a != \"\" && b != \"\" && a < 0.8 * b) }'"
expect "diff --layer reads the environment layer" 0 "$B" diff "$T/e_prt.exr" "$T/e_prt.exr" --layer environment --ref-layer environment
expect_one_error "diff --layer that does not exist" "$B" diff "$T/e_prt.exr" "$T/e_prt.exr" --layer nope
expect_one_error "unknown --env-light" "$B" render cornell-open --method rsm --env-light nope --out "$T/bad.exr"
expect_one_error "a bad PRT option for the environment light" "$B" render cornell-open --method rsm --transport nope --out "$T/bad.exr"
expect "every texel" 0 "$B" render cornell --method rsm --size 32x18 --shadow-size 128 --rsm-size 16 --samples all --out "$T/all.exr"
expect "paper weights, rotated, r_max 1.5" 0 "$B" render cornell --method rsm "${small[@]}" --weights paper --rotate-pattern --rmax 1.5 --out "$T/p.exr"
expect "full resolution" 0 "$B" render cornell --method rsm "${small[@]}" --lowres 1 --out "$T/f1.exr"
expect "lowres 8, indirect scale 2" 0 "$B" render cornell --method rsm "${small[@]}" --lowres 8 --indirect-scale 2 --out "$T/f8.exr"
expect "verbose" 0 "$B" render cornell --method rsm "${small[@]}" --verbose --out "$T/v.exr"
grep -q 'rsm: 1 light' "$T/err"; check "--verbose reports the RSM lights and the recomputed fraction" "[ $? = 0 ]"
grep -q 'rsm.gather' "$T/err"; check "--verbose prints the gather's timing" "[ $? = 0 ]"

# Bad values: one line, exit 2, nothing written.
expect_one_error "samples 0" "$B" render --method rsm --samples 0 --out "$T/bad.exr"
expect_one_error "samples banana" "$B" render --method rsm --samples banana --out "$T/bad.exr"
expect_one_error "samples too many" "$B" render --method rsm --samples 5000 --out "$T/bad.exr"
expect_one_error "rsm-size too small" "$B" render --method rsm --rsm-size 8 --out "$T/bad.exr"
expect_one_error "rsm-size absurd" "$B" render --method rsm --rsm-size 100000 --out "$T/bad.exr"
expect_one_error "rmax 0" "$B" render --method rsm --rmax 0 --out "$T/bad.exr"
expect_one_error "rmax too big" "$B" render --method rsm --rmax 3 --out "$T/bad.exr"
expect_one_error "lowres 0" "$B" render --method rsm --lowres 0 --out "$T/bad.exr"
expect_one_error "lowres 65" "$B" render --method rsm --lowres 65 --out "$T/bad.exr"
expect_one_error "indirect scale negative" "$B" render --method rsm --indirect-scale -1 --out "$T/bad.exr"
expect_one_error "unknown weights" "$B" render --method rsm --weights nope --out "$T/bad.exr"
expect "--filter none --pattern fixed (the estimator of 2026-12-14)" 0 "$B" render cornell --method rsm "${small[@]}" --filter none --pattern fixed --out "$T/nf.exr"
expect "--filter atrous:3 at full resolution" 0 "$B" render cornell --method rsm "${small[@]}" --filter atrous:3 --lowres 1 --out "$T/a3.exr"
expect "--pattern rotated" 0 "$B" render cornell --method rsm "${small[@]}" --pattern rotated --out "$T/pr.exr"
check "the filter changes the image" "! cmp -s '$T/nf.exr' '$T/c.exr'"
# --visibility (issue 14): each mode renders, the march removes light (the built-in box hides 13 % of its one bounce),
# --verbose names the mode and K; none is the default, bit for bit.
expect "--visibility none" 0 "$B" render cornell --method rsm "${small[@]}" --visibility none --out "$T/vnone.exr"
check "--visibility none is the default" "cmp -s '$T/vnone.exr' '$T/c.exr'"
for v in rsm screen both both:2; do
    expect "--visibility $v" 0 "$B" render cornell --method rsm "${small[@]}" --visibility "$v" --verbose --out "$T/v-$v.exr"
    check "--visibility $v changes the image" "! cmp -s '$T/v-$v.exr' '$T/c.exr'"
done
check "--verbose names the visibility and its steps" "grep -q 'visibility both, 2 steps' '$T/err'"
expect_one_error "unknown filter" "$B" render --method rsm --filter blur --out "$T/bad.exr"
expect_one_error "filter passes 0" "$B" render --method rsm --filter atrous:0 --out "$T/bad.exr"
expect_one_error "filter passes too many" "$B" render --method rsm --filter atrous:9 --out "$T/bad.exr"
expect_one_error "unknown pattern" "$B" render --method rsm --pattern nope --out "$T/bad.exr"
check "nothing partial left behind" "[ -z \"\$(ls -A '$T' | grep -E '\\.tmp\\.|^bad\\.')\" ]"

expect "render help" 0 "$B" render --help
for o in rsm-size samples rmax indirect-scale lowres weights rotate-pattern pattern filter env-light aov; do
    grep -q -- "--$o" "$T/out"; check "render --help lists --$o" "[ $? = 0 ]"
done

# --temporal F (issue 14, temporal accumulation): one frame is the plain image bit for bit, more frames accumulate
# (the pattern turns per frame); one error line and exit 2 where it does not apply.
expect "--temporal 1" 0 "$B" render cornell --method rsm "${small[@]}" --temporal 1 --out "$T/t1.exr"
check "--temporal 1 is the single frame, bit for bit" "cmp -s '$T/t1.exr' '$T/c.exr'"
expect "--temporal 8 --aov" 0 "$B" render cornell --method rsm "${small[@]}" --temporal 8 --aov --verbose --out "$T/t8.exr"
check "--temporal 8 changes the image" "! cmp -s '$T/t8.exr' '$T/t1.exr'"
check "--verbose prints the temporal pass's timing" "grep -q 'rsm.temporal' '$T/err'"
expect_one_error "--temporal with --samples all" "$B" render --method rsm --samples all --temporal 4 --out "$T/bad.exr"
expect_one_error "--temporal 0" "$B" render --method rsm --temporal 0 --out "$T/bad.exr"
expect_one_error "--temporal with --method raster" "$B" render --method raster --temporal 4 --out "$T/bad.exr"
expect "render help (temporal)" 0 "$B" render --help
check "render --help lists --temporal" "grep -q -- '--temporal' '$T/out'"
# --temporal-relax M0 (the filter relaxing with the history, default 8): 0 is the full filter every frame, a
# different image from the default's after 8 frames; without --temporal it is refused.
expect "--temporal 8 --temporal-relax 0" 0 "$B" render cornell --method rsm "${small[@]}" --temporal 8 --temporal-relax 0 --out "$T/t8f.exr"
check "--temporal-relax 0 changes the accumulated image" "! cmp -s '$T/t8f.exr' '$T/t8.exr'"
expect_one_error "--temporal-relax without --temporal" "$B" render --method rsm --temporal-relax 4 --out "$T/bad.exr"

# --brdf (issue 13, glossy receivers): gltf lights the receivers through the glTF BRDF, lambert is the default for the
# built-in box (raster's rule) and its image bit for bit; glossy applies to --method path only.
expect "--brdf lambert" 0 "$B" render cornell --method rsm "${small[@]}" --brdf lambert --out "$T/bl.exr"
check "--brdf lambert is the default image of the built-in box, bit for bit" "cmp -s '$T/bl.exr' '$T/c.exr'"
expect "--brdf gltf" 0 "$B" render cornell --method rsm "${small[@]}" --brdf gltf --verbose --out "$T/bg.exr"
check "--verbose names the receivers' BRDF" "grep -q 'rsm: receivers gltf' '$T/err'"
check "--brdf gltf changes the image" "! cmp -s '$T/bg.exr' '$T/c.exr'"
expect_one_error "--brdf glossy with --method rsm" "$B" render cornell --method rsm --brdf glossy --out "$T/bad.exr"
expect "--brdf gltf with the SH environment light (split-sum specular)" 0 "$B" render cornell-open --method rsm "${small[@]}" --brdf gltf --env-light sh --out "$T/bgsh.exr"
expect_one_error "--brdf gltf with PRT's diffuse environment light" "$B" render cornell-open --method rsm "${small[@]}" --brdf gltf --out "$T/bad.exr"
check "the error asks for PRT's glossy transport" "grep -q -- '--transport glossy' '$T/err'"

# The viewer's rsm mode runs in cli_view.sh (skipped there as a whole when Xvfb is absent).
finish
