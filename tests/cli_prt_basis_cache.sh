#!/usr/bin/env bash
# The cache of render --method prt --basis pc|sg|zh (prt/prt_basis_cache.h, docs/bases.md "The cache"): the first
# render bakes (or fits) and stores, the second reads the file and renders the same image to the bit; changing any
# setting that changes the rows misses the cache (and SG's --fit, which changes only the lighting, hits it); --rebake
# bakes again; a damaged file is rebaked with one line and replaced; a named --cache file of other rows is left as
# it is. prt-object at 48 x 27 without subdivision and R = 8 keeps every bake short.
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache"
P="prt-object --method prt --size 48x27 --max-edge 0 --env sky --force"

# miss: the line render prints when it bakes (dense rows) or fits (zh).
misses() { grep -q "baking $1 rows\|fitting [0-9]* zh lobes" "$T/err"; }

expect "pc first render" 0 "$B" render $P --basis pc --cube-size 8 --out "$T/pc1.exr"
misses pc; check "the first pc render bakes" "[ $? = 0 ]"
expect "pc second render" 0 "$B" render $P --basis pc --cube-size 8 --out "$T/pc2.exr" -v
misses pc; check "the second pc render reads the cache" "[ $? != 0 ]"
grep -q "\.prtb: pc rows, K = 24" "$T/err"; check "-v names the file it read" "[ $? = 0 ]"
check "cached pc render = fresh bake, bit for bit" "cmp -s '$T/pc1.exr' '$T/pc2.exr'"
expect "pc --rebake" 0 "$B" render $P --basis pc --cube-size 8 --rebake --out "$T/pc3.exr"
grep -q "rebake asked, baking pc rows" "$T/err"; check "--rebake bakes" "[ $? = 0 ]"
check "a rebake renders the same image" "cmp -s '$T/pc1.exr' '$T/pc3.exr'"

# Every setting that changes the rows misses (each then stores a file of its own).
for change in "--terms 6" "--cube-size 16" "--transport unshadowed" "--max-edge 0.5" "--max-vertices 5000"; do
    expect "pc $change" 0 "$B" render $P --basis pc --cube-size 8 $change --out "$T/pcx.exr"
    misses pc; check "pc $change misses the cache" "[ $? = 0 ]"
done
expect "sg first render" 0 "$B" render $P --basis sg --cube-size 8 --terms 12 --out "$T/sg1.exr"
misses sg; check "sg misses pc's rows" "[ $? = 0 ]"
expect "sg second render" 0 "$B" render $P --basis sg --cube-size 8 --terms 12 --out "$T/sg2.exr"
misses sg; check "the second sg render reads the cache" "[ $? != 0 ]"
check "cached sg render = fresh bake, bit for bit" "cmp -s '$T/sg1.exr' '$T/sg2.exr'"
expect "sg K 13" 0 "$B" render $P --basis sg --cube-size 8 --terms 13 --out "$T/sgx.exr"
misses sg; check "sg --terms misses (K and the sharpness)" "[ $? = 0 ]"
expect "sg --fit ls" 0 "$B" render $P --basis sg --cube-size 8 --terms 12 --fit ls --out "$T/sgls.exr"
misses sg; check "sg --fit ls reads the same rows (the fit is the lighting's)" "[ $? != 0 ]"
check "... and still changes the image" "! cmp -s '$T/sg1.exr' '$T/sgls.exr'"

# ZH: the fit is cached; rays, seed, lobes and order (and the transport) make another SH bake or another fit.
Z="$P --basis zh --rays 64"
expect "zh first render" 0 "$B" render $Z --out "$T/zh1.exr"
misses; check "the first zh render fits" "[ $? = 0 ]"
expect "zh second render" 0 "$B" render $Z --out "$T/zh2.exr" -v
misses; check "the second zh render reads the fit" "[ $? != 0 ]"
grep -q "(from the cache)" "$T/err"; check "-v says the fit came from the cache" "[ $? = 0 ]"
check "cached zh render = fresh fit, bit for bit" "cmp -s '$T/zh1.exr' '$T/zh2.exr'"
for change in "--terms 3" "--order 4" "--rays 128" "--bake-seed 9" "--transport unshadowed"; do
    expect "zh $change" 0 "$B" render $Z $change --out "$T/zhx.exr"
    misses; check "zh $change misses the fit cache" "[ $? = 0 ]"
done

# Damage: one line saying the file is corrupt, a rebake, the file replaced (the next render reads it).
f=$(ls "$T"/cache/prt/*-pc-shadowed-*.prtb | head -1)
for damage in truncate flip; do
    cp "$f" "$T/good.prtb"
    case $damage in
    truncate) head -c 300 "$T/good.prtb" >"$f" ;;
    flip) python3 -c "import sys; b=bytearray(open(sys.argv[1],'rb').read()); b[-3]^=0x40; open(sys.argv[1],'wb').write(b)" "$f" ;;
    magic) printf 'XXXX' | dd of="$f" conv=notrunc 2>/dev/null ;;
    esac
    for g in "$T"/cache/prt/*-pc-shadowed-*.prtb; do [ "$g" = "$f" ] || rm -f "$g"; done
    expect "pc over a $damage file" 0 "$B" render $P --basis pc --cube-size 8 --out "$T/pcd.exr"
    check "$damage: one line, corrupt, rebaking" "[ \$(grep -c 'is corrupt (.*): rebaking pc rows' '$T/err') = 1 ]"
    check "$damage: the same image" "cmp -s '$T/pc1.exr' '$T/pcd.exr'"
    expect "pc after the $damage rebake" 0 "$B" render $P --basis pc --cube-size 8 --out "$T/pcd.exr"
    misses pc; check "$damage: the file was replaced" "[ $? != 0 ]"
done

# A named --cache file of other rows is stale: rebaked, said in one line, and left as it is.
expect "sg rows into a named file" 0 "$B" render $P --basis sg --cube-size 8 --terms 12 --cache "$T/named.prtb" --out "$T/n1.exr"
cp "$T/named.prtb" "$T/named0.prtb"
expect "pc over the named sg file" 0 "$B" render $P --basis pc --cube-size 8 --cache "$T/named.prtb" --out "$T/n2.exr"
grep -q "named.prtb is stale (made for another bake or basis (kind" "$T/err"; check "the named file is stale, by kind" "[ $? = 0 ]"
grep -q "was left as it is" "$T/err"; check "... and left as it is" "[ $? = 0 ]"
check "... unchanged" "cmp -s '$T/named.prtb' '$T/named0.prtb'"
check "the pc render from a stale named file = the cached one" "cmp -s '$T/pc1.exr' '$T/n2.exr'"
finish
