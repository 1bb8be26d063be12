#!/usr/bin/env bash
# render --method prt --basis zh|sg|pc from the command line (docs/bases.md "PRT in ZH, SG and PC"): each renders a
# finite image, --terms changes it, the verbose line names the basis, K and the bytes per vertex; bad or
# inapplicable values get one error line and exit code 2. A small cube (R = 8) and no subdivision keep the bakes
# fast.
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache"
P="prt-object --method prt --size 48x27 --max-edge 0 --env sky"

expect "pc render" 0 "$B" render $P --basis pc --cube-size 8 --out "$T/pc.exr" -v
grep -q "pc basis, K = 24, shadowed transport" "$T/err"; check "pc names its basis and default K" "[ $? = 0 ]"
grep -q "96 bytes of transport per vertex" "$T/err"; check "pc's bytes per vertex" "[ $? = 0 ]"
grep -q "gpu prt.shade" "$T/err"; check "pc is shaded by the prt pass" "[ $? = 0 ]"
expect "pc K 6 (ambient cube)" 0 "$B" render $P --basis pc --cube-size 8 --terms 6 --out "$T/pc6.exr"
check "K changes the image" "! cmp -s '$T/pc.exr' '$T/pc6.exr'"
expect "sg render (nnls)" 0 "$B" render $P --basis sg --cube-size 8 --terms 12 --out "$T/sg.exr" -v
grep -q "sg basis, K = 12" "$T/err"; check "sg names its basis and K" "[ $? = 0 ]"
expect "sg render (ls)" 0 "$B" render $P --basis sg --cube-size 8 --terms 12 --fit ls --out "$T/sgls.exr"
check "the fit changes the image" "! cmp -s '$T/sg.exr' '$T/sgls.exr'"
expect "zh render" 0 "$B" render $P --basis zh --terms 2 --order 3 --rays 64 --out "$T/zh.exr" -v
grep -q "zh basis, 2 lobes at order 3" "$T/err"; check "zh names its lobes and order" "[ $? = 0 ]"
for f in pc sg sgls zh; do
    expect "$f image finite" 0 "$B" diff "$T/$f.exr" "$T/$f.exr" --json
    grep -q '"nonfinite_test": 0,' "$T/out"; check "$f has no non-finite value" "[ $? = 0 ]"
done

expect_one_error "pc K not 6 n^2" "$B" render $P --basis pc --cube-size 8 --terms 25 --out "$T/bad1.exr"
expect_one_error "pc K past the lighting block" "$B" render $P --basis pc --cube-size 8 --terms 150 --out "$T/bad2.exr"
expect_one_error "pc n not dividing R" "$B" render $P --basis pc --cube-size 8 --terms 54 --out "$T/bad3.exr"
expect_one_error "sg K past the lighting block" "$B" render $P --basis sg --terms 101 --out "$T/bad4.exr"
expect_one_error "--fit with pc" "$B" render $P --basis pc --fit ls --out "$T/bad5.exr"
expect_one_error "--fit unknown" "$B" render $P --basis sg --fit l1 --out "$T/bad6.exr"
expect_one_error "--order with sg" "$B" render $P --basis sg --order 4 --out "$T/bad7.exr"
expect_one_error "--cube-size with zh" "$B" render $P --basis zh --cube-size 8 --out "$T/bad8.exr"
expect_one_error "zh lobes past the limit" "$B" render $P --basis zh --terms 65 --out "$T/bad9.exr"
expect_one_error "glossy zh" "$B" render $P --basis zh --transport glossy --out "$T/bad10.exr"
expect_one_error "--shading pixel with pc" "$B" render $P --basis pc --shading pixel --out "$T/bad11.exr"
expect_one_error "--rotate with sg" "$B" render $P --basis sg --rotate 90,0,0 --out "$T/bad12.exr"
expect_one_error "--basis unknown" "$B" render $P --basis pca --out "$T/bad13.exr"
expect_one_error "interreflected pc" "$B" render $P --basis pc --transport interreflected --out "$T/bad14.exr"
check "nothing written for bad input" "! ls '$T'/bad*.exr >/dev/null 2>&1"
finish
