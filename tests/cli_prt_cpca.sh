#!/usr/bin/env bash
# render --method prt --compress cpca[:C,N] (docs/prt.md "CPCA"): diffuse and glossy transport relit from the
# clustered-PCA form render finite images, C and N change them, the verbose line names clusters, vectors, error and
# bytes, n' = D reproduces the uncompressed image to float rounding; the compression's cache is read back to the
# bit, rebuilt on --rebake and on damage; bad or inapplicable values get one error line and exit code 2. No
# subdivision and 64 rays keep the bakes fast.
source "$(dirname "$0")/cli.sh" "$@"
export BOUNCE_CACHE_DIR="$T/cache"
# --order 3: a fixed model (D = 9), not the default selector's choice, which depends on the map.
P="prt-object --method prt --order 3 --size 48x27 --max-edge 0 --rays 64 --env sky"

expect "uncompressed" 0 "$B" render $P --out "$T/f32.exr"
expect "cpca default" 0 "$B" render $P --compress cpca --out "$T/cpca.exr" -v
grep -q "prt: cpca 64 clusters x 4 vectors of dimension 9" "$T/err"; check "the verbose line names C, N and D" "[ $? = 0 ]"
grep -q "bytes per vertex (f32 36)" "$T/err"; check "the verbose line gives the bytes next to f32's" "[ $? = 0 ]"
grep -q "gpu prt.shade" "$T/err"; check "cpca is shaded by the prt pass" "[ $? = 0 ]"
grep -q "no cache yet, compressing (cpca 64 x 4)" "$T/err"; check "the first render compresses (one line says so)" "[ $? = 0 ]"
# The cache (docs/prt-cpca.md "The CPCA cache"): the second render reads the compression and renders the same image
# to the bit; --rebake compresses again; a damaged file is recompressed with one line and replaced.
expect "cpca from the cache" 0 "$B" render $P --compress cpca --out "$T/cpca2.exr" -v
grep -q "compressing" "$T/err"; check "the second render does not compress" "[ $? != 0 ]"
grep -q "\.prtc: cpca, 64 clusters x 4 vectors of dimension 9" "$T/err"; check "-v names the file it read" "[ $? = 0 ]"
grep -q "prt: cpca 64 clusters x 4 vectors of dimension 9 in .* s (from the cache)" "$T/err"; check "-v says from the cache" "[ $? = 0 ]"
check "cached cpca render = fresh compression, bit for bit" "cmp -s '$T/cpca.exr' '$T/cpca2.exr'"
expect "cpca --rebake" 0 "$B" render $P --compress cpca --rebake --out "$T/cpca3.exr"
grep -q "rebake asked, compressing" "$T/err"; check "--rebake compresses again" "[ $? = 0 ]"
check "... the same image" "cmp -s '$T/cpca.exr' '$T/cpca3.exr'"
f=$(ls "$T"/cache/prt/*-cpca-*.prtc | head -1)
python3 -c "import sys; b=bytearray(open(sys.argv[1],'rb').read()); b[-3]^=0x40; open(sys.argv[1],'wb').write(b)" "$f"
expect "cpca over a damaged file" 0 "$B" render $P --compress cpca --out "$T/cpca4.exr"
check "damaged: one line, corrupt, recompressing" "[ \$(grep -c 'is corrupt (data checksum mismatch): recompressing' '$T/err') = 1 ]"
check "damaged: the same image" "cmp -s '$T/cpca.exr' '$T/cpca4.exr'"
expect "cpca after the recompression" 0 "$B" render $P --compress cpca --out "$T/cpca5.exr"
grep -q "compressing" "$T/err"; check "damaged: the file was replaced" "[ $? != 0 ]"
expect "cpca vq" 0 "$B" render $P --compress cpca:16,0 --out "$T/vq.exr"
check "N changes the image" "! cmp -s '$T/cpca.exr' '$T/vq.exr'"
expect "vq against f32" 0 "$B" diff "$T/vq.exr" "$T/f32.exr" --json
vq=$(sed -n 's/.*"rel_mse": \([0-9.eE+-]*\).*/\1/p' "$T/out" | head -1)
check "16 clusters of VQ are visibly off (rel_mse $vq)" "awk 'BEGIN { exit !($vq > 1e-6) }'"
# n' = D = 9: every cluster's basis spans R^9, so the image is the uncompressed one to float rounding: the
# reconstruction's (2 sqrt(D) + 1) u ~ 4e-7 of |x - m|, times the cancellation of D = sum_k l_k T_k under the sky
# (sum |l_k T_k| / |D|, up to ~10 at shadowed vertices); relative RMS 1e-5 (rel_mse 1e-10) bounds it (1.9e-6
# measured), where 16 clusters of VQ are ~1e-2 off.
expect "cpca n' = D" 0 "$B" render $P --compress cpca:8,9 --out "$T/full.exr"
expect "n' = D against f32" 0 "$B" diff "$T/full.exr" "$T/f32.exr" --json
rel=$(sed -n 's/.*"rel_mse": \([0-9.eE+-]*\).*/\1/p' "$T/out" | head -1)
check "n' = D reproduces the uncompressed image (rel_mse $rel)" "awk 'BEGIN { exit !($rel < 1e-10) }'"
# The 16-bit form (the paper's storage: 16-bit cluster index and weights, quantized after the cache, which holds the
# float form and serves it). Each weight moves by at most s_cj / 2 = max |w| / 65534 of its (cluster, vector), so the
# image moves by ~1e-5 of the transport relative: rel_mse (its square) far below the 1e-6 of 16 clusters of VQ; 1e-8
# allows 100x the rounding's scale (5.6e-11 measured). It still differs from the f32-weight image.
expect "cpca q16" 0 "$B" render $P --compress cpca:q16 --out "$T/q16.exr" -v
grep -q "prt: cpca 64 clusters x 4 vectors of dimension 9 in .* s (from the cache)" "$T/err"; check "q16 reads the float form from the cache" "[ $? = 0 ]"
grep -q "prt: cpca 16-bit form: relative L2 error .* (f32 weights .*), .* bytes per vertex" "$T/err"; check "q16's verbose line" "[ $? = 0 ]"
expect "q16 against f32 weights" 0 "$B" diff "$T/q16.exr" "$T/cpca.exr" --json
rel=$(sed -n 's/.*"rel_mse": \([0-9.eE+-]*\).*/\1/p' "$T/out" | head -1)
check "q16 = the f32-weight image within the quantization (rel_mse $rel)" "awk 'BEGIN { exit !($rel < 1e-8) }'"
check "q16 is not the f32-weight image" "! cmp -s '$T/q16.exr' '$T/cpca.exr'"
expect "glossy cpca" 0 "$B" render $P --transport glossy --compress cpca:32,8 --out "$T/glossy.exr" -v
grep -q "prt: cpca 32 clusters x 8 vectors of dimension 90" "$T/err"; check "glossy: D = (1 + L^2) L^2" "[ $? = 0 ]"
# Glossy order 2: D = (1 + 4) 4 = 20, so n' = 20 spans it and the glossy image (D, the c_j and S per vertex, the
# glossy draws) equals the uncompressed glossy renderer's to float rounding, as above.
expect "glossy order 2 uncompressed" 0 "$B" render $P --transport glossy --order 2 --out "$T/g2.exr"
expect "glossy order 2, n' = D" 0 "$B" render $P --transport glossy --order 2 --compress cpca:4,20 --out "$T/g2full.exr"
expect "glossy n' = D against f32" 0 "$B" diff "$T/g2full.exr" "$T/g2.exr" --json
rel=$(sed -n 's/.*"rel_mse": \([0-9.eE+-]*\).*/\1/p' "$T/out" | head -1)
check "glossy n' = D reproduces the uncompressed image (rel_mse $rel)" "awk 'BEGIN { exit !($rel < 1e-10) }'"
expect "interreflected cpca" 0 "$B" render $P --transport interreflected:1 --compress cpca:8,16 --out "$T/inter.exr"
for f in cpca vq full q16 glossy inter; do
    expect "$f image finite" 0 "$B" diff "$T/$f.exr" "$T/$f.exr" --json
    grep -q '"nonfinite_test": 0,' "$T/out"; check "$f has no non-finite value" "[ $? = 0 ]"
done

expect_one_error "no clusters" "$B" render $P --compress cpca:0,3 --out "$T/bad1.exr"
expect_one_error "n' past the dimension" "$B" render $P --compress cpca:8,10 --out "$T/bad2.exr"
expect_one_error "more clusters than vertices" "$B" render $P --compress cpca:1000000,2 --out "$T/bad3.exr"
expect_one_error "q16 past 65536 clusters" "$B" render $P --compress cpca:70000,2:q16 --out "$T/bad10.exr"
expect_one_error "q16 malformed" "$B" render $P --compress cpca:q16:q16 --out "$T/bad11.exr"
expect_one_error "malformed" "$B" render $P --compress cpca:4, --out "$T/bad4.exr"
expect_one_error "unknown scheme" "$B" render $P --compress pca --out "$T/bad5.exr"
expect_one_error "with --basis haar" "$B" render $P --basis haar --compress cpca --out "$T/bad6.exr"
expect_one_error "with --shading pixel" "$B" render $P --shading pixel --compress cpca --out "$T/bad7.exr"
expect_one_error "with --method path" "$B" render prt-object --method path --compress cpca --out "$T/bad8.exr"
expect_one_error "with --method rsm" "$B" render prt-object --method rsm --compress cpca --out "$T/bad9.exr"
check "nothing written for bad input" "! ls '$T'/bad*.exr >/dev/null 2>&1"
finish
