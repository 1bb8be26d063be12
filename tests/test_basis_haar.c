// The basis layer's CPU double reference (src/basis, docs/wavelets.md): Haar wavelets on the cube against their
// closed forms (orthonormality, square supports, face means), Parseval with the solid angle on the transport side,
// one bright texel, selection rules on constructed cases, monotone truncation error, thresholding and quantization
// bounds on random rows, bad sizes and term counts; the SH adapter against exact identities.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "basis/haar.h"
#include "check.h"
#include "image/envmap.h"
#include "sh/sh.h"

#define TEST_RNG_SEED 0x243f6a8885a308d3ull
#include "test_rng.h"
static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static basis make_haar(uint32_t r)
{
    basis b;
    bn_result res = basis_init(&b, &(basis_desc){.kind = BASIS_HAAR, .cube_size = r, .what = "test"});
    BN_CHECK(res == BN_OK);
    return b;
}

// Lighting with all frequencies: a positive random field with a bright "sun" disc.
static double *random_light(const basis *b, int channels)
{
    double *f = bn_xcalloc((size_t)b->texel_count * channels, sizeof *f), sun[3], d[3];
    random_dir(sun);
    for (uint32_t t = 0; t < b->texel_count; t++) {
        basis_texel_dir(b, t, d);
        double s = dot3(d, sun) > cos(0.05) ? 500.0 : 0.0;
        for (int ch = 0; ch < channels; ch++) f[(size_t)t * channels + ch] = urand() * (1 + ch) + s;
    }
    return f;
}

// V(w) max(0, n.w) at each texel centre; V = 0 inside a cone of half-angle 0.6 rad about `occ`.
static double *transport_field(const basis *b, const double n[3], const double occ[3])
{
    double *f = bn_xcalloc(b->texel_count, sizeof *f), d[3];
    for (uint32_t t = 0; t < b->texel_count; t++) {
        basis_texel_dir(b, t, d);
        double v = dot3(d, occ) > cos(0.6) ? 0.0 : 1.0;
        f[t] = v * fmax(0.0, dot3(n, d));
    }
    return f;
}

static void test_solid_angles(void)
{
    for (uint32_t r = HAAR_MIN_SIZE; r <= HAAR_MAX_SIZE; r *= 2) {
        basis b = make_haar(r);
        double sum = 0;
        for (uint32_t t = 0; t < b.texel_count; t++) sum += basis_texel_sr(&b, t);
        CHECK_REL(sum, 4 * M_PI, 1e-13, 0);
        // The supports of one level tile every face three times (x, y and diagonal wavelets); the scaling
        // functions tile it once.
        int levels = 0;
        while ((1u << levels) < r) levels++;
        double *per = bn_xcalloc((size_t)levels + 1, sizeof *per);
        for (uint32_t i = 0; i < b.coeff_count; i++)
            per[haar_level(i % (r * r) % r, i % (r * r) / r) + 1] += b.support_sr[i];
        CHECK_REL(per[0], 4 * M_PI, 1e-13, 0);
        for (int j = 0; j < levels; j++) CHECK_REL(per[j + 1], 3 * 4 * M_PI, 1e-12, 0);
        free(per);
        basis_finish(&b);
    }
}

// Every basis function, reconstructed from a unit coefficient: orthonormal (H H^T = I), +-1/side on exactly the
// documented square support and zero elsewhere.
static void test_basis_functions(void)
{
    const uint32_t r = 8, n = r * r;
    double *m = bn_xcalloc((size_t)n * n, sizeof *m), scratch[HAAR_MAX_SIZE];
    int support_ok = 1;
    for (uint32_t i = 0; i < n; i++) {
        double *row = m + (size_t)i * n;
        row[i] = 1;
        haar_face_inverse(row, r, 1, scratch);
        uint32_t x0, y0, side;
        haar_support(r, i % r, i / r, &x0, &y0, &side);
        for (uint32_t t = 0; t < n; t++) {
            uint32_t x = t % r, y = t / r;
            int inside = x >= x0 && x < x0 + side && y >= y0 && y < y0 + side;
            double want = inside ? 1.0 / side : 0.0;
            if (fabs(fabs(row[t]) - want) > 1e-15) support_ok = 0;
        }
    }
    CHECK(support_ok, "every basis function is +-1/side on its square support, 0 elsewhere");
    double worst = 0;
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t j = 0; j < n; j++) {
            double g = 0;
            for (uint32_t t = 0; t < n; t++) g += m[(size_t)i * n + t] * m[(size_t)j * n + t];
            worst = fmax(worst, fabs(g - (i == j)));
        }
    printf("haar R=8: max |H H^T - I| = %.3g\n", worst);
    CHECK(worst <= 1e-15, "Gram matrix of the basis functions is the identity (%.3g)", worst);
    free(m);
}

static void test_orthonormal(void)
{
    for (uint32_t r = 8; r <= 128; r *= 4) {
        basis b = make_haar(r);
        size_t n = (size_t)b.texel_count * 3;
        double *f = random_light(&b, 3), *c = bn_xcalloc(n, sizeof *c), *g = bn_xcalloc(n, sizeof *g);
        basis_project(&b, BASIS_LIGHT, f, 3, c);
        double ef = 0, ec = 0, err = 0, fmaxv = 0;
        for (size_t i = 0; i < n; i++) ef += f[i] * f[i], ec += c[i] * c[i];
        basis_reconstruct(&b, BASIS_LIGHT, c, 3, g);
        for (size_t i = 0; i < n; i++) err = fmax(err, fabs(g[i] - f[i])), fmaxv = fmax(fmaxv, fabs(f[i]));
        printf("haar R=%u: energy rel diff %.3g, reconstruction max rel err %.3g\n", r, fabs(ec - ef) / ef,
               err / fmaxv);
        CHECK_REL(ec, ef, 1e-12, 0);
        CHECK(err <= 1e-12 * fmaxv, "perfect reconstruction at R=%u (%.3g)", r, err / fmaxv);
        // The scaling coefficient of each face is R x the face's mean.
        for (uint32_t face = 0; face < 6; face++) {
            double mean = 0;
            for (uint32_t t = face * r * r; t < (face + 1) * r * r; t++) mean += f[(size_t)t * 3 + 1];
            mean /= (double)r * r;
            CHECK_REL(c[(size_t)face * r * r * 3 + 1], r * mean, 1e-12, 0);
        }
        // Transport role: the inverse divides the solid angle back out.
        basis_project(&b, BASIS_TRANSPORT, f, 3, c);
        basis_reconstruct(&b, BASIS_TRANSPORT, c, 3, g);
        err = 0;
        for (size_t i = 0; i < n; i++) err = fmax(err, fabs(g[i] - f[i]));
        CHECK(err <= 1e-12 * fmaxv, "perfect reconstruction of a transport row at R=%u (%.3g)", r, err / fmaxv);
        free(f), free(c), free(g);
        basis_finish(&b);
    }
}

// <H L, H (T Omega)> = sum_t L_t T_t Omega_t, and a single bright texel sees exactly V cos Omega.
static void test_parseval(void)
{
    for (uint32_t r = 8; r <= 64; r *= 2) {
        basis b = make_haar(r);
        double *lc = bn_xcalloc((size_t)b.coeff_count * 3, sizeof *lc), *tc = bn_xcalloc(b.coeff_count, sizeof *tc);
        double worst = 0;
        for (int trial = 0; trial < 4; trial++) {
            double nrm[3], occ[3];
            random_dir(nrm), random_dir(occ);
            double *l = random_light(&b, 3), *t = transport_field(&b, nrm, occ);
            basis_project(&b, BASIS_LIGHT, l, 3, lc);
            basis_project(&b, BASIS_TRANSPORT, t, 1, tc);
            double got[3], want[3] = {0};
            basis_dot(&b, lc, 3, tc, 1, got);
            for (uint32_t k = 0; k < b.texel_count; k++)
                for (int ch = 0; ch < 3; ch++) want[ch] += l[(size_t)k * 3 + ch] * t[k] * basis_texel_sr(&b, k);
            for (int ch = 0; ch < 3; ch++) {
                CHECK_REL(got[ch], want[ch], 1e-10, 0);
                worst = fmax(worst, fabs(got[ch] - want[ch]) / fabs(want[ch]));
            }
            free(l);
            // One bright texel: the lighting picks out V cos Omega of that texel, to rounding.
            double *one = bn_xcalloc((size_t)b.texel_count * 3, sizeof *one), ohc[3], dir[3];
            for (int s = 0; s < 8; s++) {
                uint32_t k = (uint32_t)(urand() * b.texel_count);
                if (s == 0) { // a texel in the occluder's cone, or at least not lit: V cos = 0
                    for (k = 0; k < b.texel_count && t[k] != 0; k++) {}
                    BN_CHECK(k < b.texel_count);
                }
                memset(one, 0, sizeof *one * b.texel_count * 3);
                one[(size_t)k * 3 + 0] = 1, one[(size_t)k * 3 + 1] = 2, one[(size_t)k * 3 + 2] = 0.5;
                basis_project(&b, BASIS_LIGHT, one, 3, lc);
                basis_dot(&b, lc, 3, tc, 1, ohc);
                basis_texel_dir(&b, k, dir);
                double v = dot3(dir, occ) > cos(0.6) ? 0.0 : 1.0, e = v * fmax(0.0, dot3(nrm, dir)) * basis_texel_sr(&b, k);
                CHECK_NEAR(ohc[0], e, 1e-13 * fmax(e, 1e-3));
                CHECK_NEAR(ohc[1], 2 * e, 2e-13 * fmax(e, 1e-3));
                CHECK_NEAR(ohc[2], 0.5 * e, 1e-13 * fmax(e, 1e-3));
            }
            free(one), free(t);
        }
        printf("haar R=%u: Parseval dot vs texel integral, worst rel err %.3g\n", r, worst);
        free(lc), free(tc);
        basis_finish(&b);
    }
}

static int kept_has(const uint32_t *kept, uint32_t k, uint32_t i)
{
    for (uint32_t j = 0; j < k; j++)
        if (kept[j] == i) return 1;
    return 0;
}

static void test_select_rules(void)
{
    const uint32_t r = 16, rr = r * r;
    basis b = make_haar(r);
    uint32_t n = b.coeff_count, kept[64];
    double *c = bn_xcalloc(n, sizeof *c), *w = bn_xcalloc(n, sizeof *w);
    // Scaling coefficients 0 (kept anyway); a coarse level-0 wavelet of face 2 (support 4pi/6) with |c| = 1; a
    // finest-level wavelet of face 4 with |c| = 10 (support ~ (2/R)^2 sr); a mid one with |c| = 3.
    uint32_t coarse = 2 * rr + 0 * r + 1, fine = 4 * rr + 15 * r + 9, mid = 1 * rr + 5 * r + 2;
    double *base = bn_xcalloc(n, sizeof *base);
    base[coarse] = 1, base[fine] = -10, base[mid] = 3;
    CHECK(b.support_sr[coarse] > 10 * b.support_sr[fine], "coarse support is the larger");
    memcpy(c, base, n * sizeof *c);
    CHECK(basis_select(&b, BASIS_SELECT_MAGNITUDE, 7, NULL, c, 1, kept, "k") == BN_OK);
    CHECK(kept_has(kept, 7, fine) && !kept_has(kept, 7, coarse), "magnitude keeps the largest");
    for (uint32_t f = 0; f < 6; f++) CHECK(kept_has(kept, 7, f * rr), "face scaling coefficient %u kept", f);
    CHECK(c[fine] == -10 && c[mid] == 0 && c[coarse] == 0, "unselected terms zeroed, kept ones untouched");
    memcpy(c, base, n * sizeof *c);
    CHECK(basis_select(&b, BASIS_SELECT_AREA, 7, NULL, c, 1, kept, "k") == BN_OK);
    CHECK(kept_has(kept, 7, coarse) && !kept_has(kept, 7, fine), "area weighting prefers the wide support");
    memcpy(c, base, n * sizeof *c);
    CHECK(basis_select(&b, BASIS_SELECT_AREA, 8, NULL, c, 1, kept, "k") == BN_OK);
    CHECK(kept_has(kept, 8, coarse) && kept_has(kept, 8, mid), "area: the mid-level term (3 x its support) next");
    // Transport weights: only the mid term's transport is non-zero.
    w[mid] = 1;
    memcpy(c, base, n * sizeof *c);
    CHECK(basis_select(&b, BASIS_SELECT_TRANSPORT, 7, w, c, 1, kept, "k") == BN_OK);
    CHECK(kept_has(kept, 7, mid) && c[fine] == 0, "transport weighting keeps what the transport sees");
    // Linear: 6 scaling + 18 level-0 wavelets = exactly the coefficients of level <= 0, whatever their values.
    memcpy(c, base, n * sizeof *c);
    uint32_t kl[24];
    CHECK(basis_select(&b, BASIS_SELECT_LINEAR, 24, NULL, c, 1, kl, "k") == BN_OK);
    int lin_ok = 1;
    for (uint32_t j = 0; j < 24; j++) lin_ok &= haar_level(kl[j] % rr % r, kl[j] % rr / r) <= 0;
    for (uint32_t j = 1; j < 24; j++) lin_ok &= kl[j] > kl[j - 1];
    CHECK(lin_ok, "linear keeps the two coarsest levels, indices ascending");
    CHECK(c[coarse] == 1 && c[fine] == 0, "linear ignores magnitude");
    // Ties: equal magnitudes everywhere select in coarse-to-fine order, i.e. as linear does.
    for (uint32_t i = 0; i < n; i++) c[i] = 1;
    uint32_t kt[24];
    CHECK(basis_select(&b, BASIS_SELECT_MAGNITUDE, 24, NULL, c, 1, kt, "k") == BN_OK);
    CHECK(!memcmp(kt, kl, sizeof kt), "ties broken by coarse-to-fine order");
    // Channels: the score is the norm over RGB (a green-only term beats a smaller grey one).
    double *c3 = bn_xcalloc((size_t)n * 3, sizeof *c3);
    c3[(size_t)coarse * 3 + 1] = 5;
    for (int ch = 0; ch < 3; ch++) c3[(size_t)fine * 3 + ch] = 2.8; // norm 4.85
    CHECK(basis_select(&b, BASIS_SELECT_MAGNITUDE, 7, NULL, c3, 3, kept, "k") == BN_OK);
    CHECK(kept_has(kept, 7, coarse) && c3[(size_t)fine * 3] == 0, "RGB norm ranks");
    free(c3), free(c), free(w), free(base);
    basis_finish(&b);
}

// Error against the unapproximated vector falls monotonically with K for every rule (the kept sets are nested,
// so the dropped energy only shrinks) and is exactly zero with all terms; the relit error obeys Cauchy-Schwarz.
static void test_monotone(void)
{
    const uint32_t r = 16;
    basis b = make_haar(r);
    uint32_t n = b.coeff_count;
    double nrm[3] = {0, 1, 0}, occ[3] = {0.6, 0.8, 0};
    double *l = random_light(&b, 1), *t = transport_field(&b, nrm, occ);
    double *lc = bn_xcalloc(n, sizeof *lc), *tc = bn_xcalloc(n, sizeof *tc), *k_c = bn_xcalloc(n, sizeof *k_c);
    double *rec = bn_xcalloc(n, sizeof *rec), *w = bn_xcalloc(n, sizeof *w);
    basis_project(&b, BASIS_LIGHT, l, 1, lc);
    basis_project(&b, BASIS_TRANSPORT, t, 1, tc);
    for (uint32_t i = 0; i < n; i++) w[i] = fabs(tc[i]);
    double full, approx, lnorm = 0, tnorm = 0;
    for (uint32_t i = 0; i < n; i++) lnorm += lc[i] * lc[i], tnorm += tc[i] * tc[i];
    lnorm = sqrt(lnorm), tnorm = sqrt(tnorm);
    basis_dot(&b, lc, 1, tc, 1, &full);
    uint32_t ks[] = {6, 10, 30, 100, 300, 1000, 1536};
    for (int rule = 0; rule < 4; rule++) {
        double prev = INFINITY;
        int mono = 1, bound = 1;
        for (size_t q = 0; q < sizeof ks / sizeof *ks; q++) {
            memcpy(k_c, lc, n * sizeof *k_c);
            BN_CHECK(basis_select(&b, (basis_select_rule)rule, ks[q], w, k_c, 1, NULL, "k") == BN_OK);
            basis_reconstruct(&b, BASIS_LIGHT, k_c, 1, rec); // error measured in texel space
            double e = 0;
            for (uint32_t i = 0; i < n; i++) e += (rec[i] - l[i]) * (rec[i] - l[i]);
            e = sqrt(e);
            mono &= e <= prev * (1 + 1e-12);
            prev = e;
            basis_dot(&b, k_c, 1, tc, 1, &approx);
            bound &= fabs(approx - full) <= e * tnorm * (1 + 1e-9);
            if (ks[q] == n) {
                CHECK(approx == full, "%s: all terms give the unapproximated result exactly", basis_select_name(rule));
                CHECK(e <= 1e-12 * lnorm, "%s: zero error with all terms (%.3g)", basis_select_name(rule), e);
            }
        }
        CHECK(mono, "%s: lighting error non-increasing in K", basis_select_name(rule));
        CHECK(bound, "%s: relit error within ||L - L_K|| ||T||", basis_select_name(rule));
    }
    // The transport row truncated to its K largest terms, against the unthresholded row.
    double prev = INFINITY;
    int mono = 1;
    for (size_t q = 0; q < sizeof ks / sizeof *ks; q++) {
        memcpy(k_c, tc, n * sizeof *k_c);
        BN_CHECK(basis_select(&b, BASIS_SELECT_MAGNITUDE, ks[q], NULL, k_c, 1, NULL, "k") == BN_OK);
        double e = 0;
        for (uint32_t i = 0; i < n; i++) e += (k_c[i] - tc[i]) * (k_c[i] - tc[i]);
        basis_dot(&b, lc, 1, k_c, 1, &approx);
        printf("haar R=16: transport K=%u: row rel L2 err %.3g, relit rel err %.3g\n", ks[q], sqrt(e) / tnorm,
               fabs(approx - full) / full);
        mono &= sqrt(e) <= prev;
        prev = sqrt(e);
        CHECK(fabs(approx - full) <= sqrt(e) * lnorm * (1 + 1e-9) + 1e-15 * full, "Cauchy-Schwarz at K=%u", ks[q]);
        if (ks[q] == n) CHECK(e == 0 && approx == full, "all terms: the unthresholded row, exactly");
    }
    CHECK(mono, "transport row error non-increasing in K");
    free(l), free(t), free(lc), free(tc), free(k_c), free(rec), free(w);
    basis_finish(&b);
}

static void test_sparse_rows(void)
{
    const uint32_t r = 32;
    basis b = make_haar(r);
    uint32_t n = b.coeff_count;
    double *tc = bn_xcalloc(n, sizeof *tc), *lc = bn_xcalloc((size_t)n * 3, sizeof *lc);
    double worst_ratio[2] = {0}, worst_rel[2] = {0}, worst_thr[3] = {0}, bytes[3][2] = {{0}};
    for (int trial = 0; trial < 12; trial++) {
        double nrm[3], occ[3];
        random_dir(nrm), random_dir(occ);
        double *t = transport_field(&b, nrm, occ), *l = random_light(&b, 3);
        if (trial % 3 == 2)
            for (uint32_t i = 0; i < b.texel_count; i++) t[i] = urand() - 0.5; // also rows of random signs
        basis_project(&b, BASIS_TRANSPORT, t, 1, tc);
        basis_project(&b, BASIS_LIGHT, l, 3, lc);
        double dense[3], energy = 0;
        basis_dot(&b, lc, 3, tc, 1, dense);
        for (uint32_t i = 0; i < n; i++) energy += tc[i] * tc[i];
        double lnorm[3] = {0};
        for (uint32_t i = 0; i < n; i++)
            for (int ch = 0; ch < 3; ch++) lnorm[ch] += lc[(size_t)i * 3 + ch] * lc[(size_t)i * 3 + ch];
        // No threshold: every non-zero entry, and the very same sum as the dense product.
        basis_sparse_row row;
        BN_CHECK(basis_row_sparsify(tc, n, 0, "row", &row) == BN_OK);
        double got[3];
        basis_row_dot(&row, lc, 3, got);
        CHECK(got[0] == dense[0] && got[1] == dense[1] && got[2] == dense[2], "unthresholded sparse = dense, exactly");
        basis_row_finish(&row);
        double drops[] = {1e-5, 1e-3, 1e-2};
        for (int q = 0; q < 3; q++) {
            BN_CHECK(basis_row_sparsify(tc, n, drops[q], "row", &row) == BN_OK);
            double kept_e = 0, min_kept = INFINITY;
            int sorted = 1;
            for (uint32_t e = 0; e < row.count; e++) {
                kept_e += row.value[e] * row.value[e], min_kept = fmin(min_kept, fabs(row.value[e]));
                if (e) sorted &= row.index[e] > row.index[e - 1];
                sorted &= row.value[e] == tc[row.index[e]];
            }
            double dropped = energy - kept_e;
            CHECK(sorted, "entries sorted by index, values those of the dense row");
            CHECK(dropped <= drops[q] * energy * (1 + 1e-9), "dropped energy %.3g within %.3g", dropped / energy, drops[q]);
            CHECK(dropped + min_kept * min_kept > drops[q] * energy * (1 - 1e-9), "no further term could be dropped");
            basis_row_dot(&row, lc, 3, got);
            for (int ch = 0; ch < 3; ch++)
                CHECK(fabs(got[ch] - dense[ch]) <= sqrt(lnorm[ch] * drops[q] * energy) * (1 + 1e-9), "threshold bound");
            for (int bi = 0; bi < 2; bi++) {
                int bits = bi ? 16 : 8, qmax = basis_row_qmax(bits);
                BN_CHECK(basis_row_quantize(&row, bits, "row") == BN_OK);
                double half = (double)row.scale / (2.0 * qmax), exact[3], qdot[3], bound[3];
                int codes_ok = row.scale >= 0, step_ok = 1;
                for (uint32_t e = 0; e < row.count; e++) {
                    codes_ok &= abs(row.code[e]) <= qmax && fabs(row.value[e]) <= row.scale;
                    step_ok &= fabs(row.value[e] - row.code[e] * (double)row.scale / qmax) <= half * (1 + 1e-12);
                }
                CHECK(codes_ok, "codes within +-%d, scale >= max |value|", qmax);
                CHECK(step_ok, "every code within half a step (%d bits)", bits);
                row.bits = 0; // the unquantized sparse product ...
                basis_row_dot(&row, lc, 3, exact);
                row.bits = bits; // ... against the quantized one
                basis_row_dot(&row, lc, 3, qdot);
                basis_row_quant_bound(&row, lc, 3, bound);
                for (int ch = 0; ch < 3; ch++) {
                    double err = fabs(qdot[ch] - exact[ch]);
                    CHECK(err <= bound[ch] * (1 + 1e-9) + 1e-14 * fabs(exact[ch]), "quantizer bound (%d bits)", bits);
                    worst_ratio[bi] = fmax(worst_ratio[bi], err / bound[ch]);
                    if (trial % 3 != 2) { // physical rows (random-sign rows cancel: their dot is near 0)
                        worst_rel[bi] = fmax(worst_rel[bi], err / exact[ch]);
                        worst_thr[q] = fmax(worst_thr[q], fabs(exact[ch] - dense[ch]) / dense[ch]);
                        bytes[q][bi] = fmax(bytes[q][bi], (double)basis_row_bytes(&row));
                    }
                }
                CHECK(basis_row_bytes(&row) == 8 + (uint64_t)row.count * (4 + bits / 8));
            }
            basis_row_finish(&row);
        }
        free(t), free(l);
    }
    printf("haar R=32 rows: quantization error / bound worst %.3g (8 bit), %.3g (16 bit); relit rel err of "
           "quantization alone on V cos rows: %.3g (8 bit), %.3g (16 bit)\n",
           worst_ratio[0], worst_ratio[1], worst_rel[0], worst_rel[1]);
    for (int q = 0; q < 3; q++)
        printf("haar R=32 V cos rows, dropped energy <= %g: relit rel err %.3g, at most %.0f / %.0f bytes (8 / 16 "
               "bit; dense f32 row %u bytes)\n",
               q == 0 ? 1e-5 : q == 1 ? 1e-3 : 1e-2, worst_thr[q], bytes[q][0], bytes[q][1], 4 * n);
    free(tc), free(lc);
    basis_finish(&b);
}

// The transport summary from sparse rows is the sum of |T_i| over the rows (exactly, unthresholded).
static void test_transport_summary(void)
{
    basis b = make_haar(8);
    uint32_t n = b.coeff_count;
    double *rows = bn_xcalloc((size_t)3 * n, sizeof *rows), *sum = bn_xcalloc(n, sizeof *sum);
    double occ[3] = {0, -1, 0};
    for (int v = 0; v < 3; v++) {
        double nrm[3];
        random_dir(nrm);
        double *t = transport_field(&b, nrm, occ);
        basis_project(&b, BASIS_TRANSPORT, t, 1, rows + (size_t)v * n);
        basis_sparse_row row;
        BN_CHECK(basis_row_sparsify(rows + (size_t)v * n, n, 0, "row", &row) == BN_OK);
        basis_row_add_abs(&row, sum);
        basis_row_finish(&row);
        free(t);
    }
    int ok = 1;
    for (uint32_t i = 0; i < n; i++) {
        double want = fabs(rows[i]) + fabs(rows[n + i]) + fabs(rows[2 * n + i]);
        ok &= fabs(sum[i] - want) <= 1e-15 * want;
    }
    CHECK(ok, "summary = sum of |T_i| over the rows");
    free(rows), free(sum);
    basis_finish(&b);
}

static void test_bad_input(void)
{
    uint32_t bad[] = {0, 4, 7, 12, 100, 256};
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        basis b;
        int before = log_error_count();
        bn_result res = basis_init(&b, &(basis_desc){.kind = BASIS_HAAR, .cube_size = bad[i], .what = "--cube-size"});
        CHECK(res == BN_EINPUT && log_error_count() - before == 1, "R = %u refused with one line", bad[i]);
        CHECK(b.texel_sr == NULL && b.support_sr == NULL, "nothing left allocated");
    }
    basis b = make_haar(8);
    uint32_t n = b.coeff_count;
    double *c = bn_xcalloc(n, sizeof *c), *w = bn_xcalloc(n, sizeof *w);
    c[100] = 1;
    uint32_t ks[] = {0, 5, n + 1};
    for (size_t i = 0; i < 3; i++) {
        int before = log_error_count();
        CHECK(basis_select(&b, BASIS_SELECT_MAGNITUDE, ks[i], NULL, c, 1, NULL, "--terms") == BN_EINPUT &&
                  log_error_count() - before == 1, "K = %u refused", ks[i]);
    }
    CHECK(c[100] == 1, "a refused selection leaves the coefficients alone");
    int before = log_error_count();
    CHECK(basis_select(&b, BASIS_SELECT_TRANSPORT, 10, NULL, c, 1, NULL, "--select") == BN_EINPUT);
    w[3] = -1;
    CHECK(basis_select(&b, BASIS_SELECT_TRANSPORT, 10, w, c, 1, NULL, "--select") == BN_EINPUT);
    w[3] = NAN;
    CHECK(basis_select(&b, BASIS_SELECT_TRANSPORT, 10, w, c, 1, NULL, "--select") == BN_EINPUT);
    double R[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    CHECK(basis_rotate(&b, R, c, 1, w, "rotate") == BN_EINPUT, "Haar does not rotate");
    cubemap cm;
    BN_CHECK(cubemap_alloc(&cm, 16, "cube") == BN_OK);
    double *field = bn_xcalloc((size_t)b.texel_count * 3, sizeof *field);
    CHECK(basis_field_from_cubemap(&b, &cm, "map.exr", field) == BN_EINPUT, "cube of the wrong size");
    basis_sparse_row row;
    CHECK(basis_row_sparsify(c, n, 1.0, "row", &row) == BN_EINPUT);
    CHECK(basis_row_sparsify(c, n, NAN, "row", &row) == BN_EINPUT);
    BN_CHECK(basis_row_sparsify(c, n, 0, "row", &row) == BN_OK);
    CHECK(basis_row_quantize(&row, 7, "row") == BN_EINPUT);
    CHECK(log_error_count() - before == 8, "one line per refusal");
    basis_row_finish(&row);
    basis_kind kind;
    basis_select_rule rule;
    CHECK(basis_kind_parse("haar", &kind) && kind == BASIS_HAAR && !basis_kind_parse("wavelet", &kind));
    CHECK(basis_select_parse("area", &rule) && rule == BASIS_SELECT_AREA && !basis_select_parse("size", &rule));
    cubemap_free(&cm);
    free(field), free(c), free(w);
    basis_finish(&b);
}

// Lat-long input goes through cubemap_from_latlong: a constant map stays constant.
static void test_latlong(void)
{
    basis b = make_haar(16);
    image ll;
    BN_CHECK(image_alloc(&ll, 64, 32, "ll") == BN_OK);
    for (uint32_t i = 0; i < 64 * 32; i++) ll.px[4 * i] = 2, ll.px[4 * i + 1] = 3, ll.px[4 * i + 2] = 4;
    double *f = bn_xcalloc((size_t)b.texel_count * 3, sizeof *f);
    CHECK(basis_field_from_latlong(&b, &ll, "ll", f) == BN_OK);
    double worst = 0;
    for (uint32_t t = 0; t < b.texel_count; t++) worst = fmax(worst, fabs(f[3 * t + 1] - 3));
    CHECK(worst <= 3 * 6e-8, "constant map stays constant through the resampling (%.3g)", worst);
    ll.px[4 * 70 + 2] = NAN;
    int before = log_error_count();
    CHECK(basis_field_from_latlong(&b, &ll, "ll", f) == BN_EINPUT && log_error_count() - before == 1);
    image_free(&ll);
    free(f);
    basis_finish(&b);
}

// The SH adapter against exact identities of the cube quadrature.
static void test_sh_adapter(void)
{
    basis b;
    BN_CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_SH, .cube_size = 32, .sh_order = 4, .what = "sh"}) == BN_OK);
    CHECK(b.coeff_count == 16 && b.always_kept == 0);
    double *one = bn_xcalloc(b.texel_count, sizeof *one), *t = bn_xcalloc(b.texel_count, sizeof *t);
    double lc[16], tc[16], rc[16], d[3], nrm[3] = {0.3, 0.9, -0.3};
    for (uint32_t k = 0; k < b.texel_count; k++) {
        one[k] = 1;
        basis_texel_dir(&b, k, d);
        t[k] = fmax(0.0, dot3(nrm, d) / sqrt(dot3(nrm, nrm)));
    }
    basis_project(&b, BASIS_LIGHT, one, 1, lc);
    CHECK_REL(lc[0], 2 * sqrt(M_PI), 1e-13, 0); // sum Omega Y00 = 4pi / (2 sqrt pi)
    // Constant lighting, band 0 only: reconstructs to 1, and the dot is L00 T00 = sum Omega T exactly (Y00 is
    // constant).
    for (int i = 1; i < 16; i++) lc[i] = 0;
    basis_reconstruct(&b, BASIS_LIGHT, lc, 1, one);
    double rworst = 0;
    for (uint32_t k = 0; k < b.texel_count; k++) rworst = fmax(rworst, fabs(one[k] - 1));
    CHECK(rworst <= 1e-14, "band 0 reconstructs the constant (%.3g)", rworst);
    basis_project(&b, BASIS_TRANSPORT, t, 1, tc);
    double got, want = 0;
    basis_dot(&b, lc, 1, tc, 1, &got);
    for (uint32_t k = 0; k < b.texel_count; k++) want += t[k] * basis_texel_sr(&b, k);
    CHECK_REL(got, want, 1e-12, 0);
    // Rotation: the adapter's result equals sh_rotation_apply, and the identity rotation changes nothing.
    double R[3][3];
    sh_rotation_matrix_euler_deg(30, -20, 10, R);
    CHECK(basis_rotate(&b, R, tc, 1, rc, "rotate") == BN_OK);
    sh_rotation rot;
    sh_rotation_init(&rot, 4, R);
    sh_coeffs s;
    sh_coeffs_zero(&s, 4);
    for (int i = 0; i < 16; i++) s.c[i][0] = tc[i];
    sh_rotation_apply(&rot, &s, &s);
    double worst = 0;
    for (int i = 0; i < 16; i++) worst = fmax(worst, fabs(rc[i] - s.c[i][0]));
    CHECK(worst == 0, "adapter rotation = sh_rotation_apply");
    // Linear selection keeps the first K (band by band); K = 0 is refused.
    memcpy(rc, tc, sizeof rc);
    uint32_t kept[16];
    CHECK(basis_select(&b, BASIS_SELECT_LINEAR, 4, NULL, rc, 1, kept, "k") == BN_OK);
    CHECK(kept[3] == 3 && rc[4] == 0 && rc[3] == tc[3], "SH linear = order-2 truncation");
    int before = log_error_count();
    CHECK(basis_select(&b, BASIS_SELECT_LINEAR, 0, NULL, rc, 1, kept, "k") == BN_EINPUT && log_error_count() - before == 1);
    basis bad;
    before = log_error_count();
    CHECK(basis_init(&bad, &(basis_desc){.kind = BASIS_SH, .cube_size = 32, .sh_order = 11, .what = "--order"}) ==
              BN_EINPUT && log_error_count() - before == 1);
    free(one), free(t);
    basis_finish(&b);
}

int main(void)
{
    test_solid_angles();
    test_basis_functions();
    test_orthonormal();
    test_parseval();
    test_select_rules();
    test_monotone();
    test_sparse_rows();
    test_transport_summary();
    test_bad_input();
    test_latlong();
    test_sh_adapter();
    return check_report();
}
