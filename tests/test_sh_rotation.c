// SH rotation (against the exact projection of the rotated function, orthogonality, energy, composition) and
// windows, the global minimum, the automatic window, ringing figures and reconstruction. Split out of test_sh.c; references and tolerances are derived in the comments.
#include <math.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>

#include "check.h"
#include "core/log.h"
#include "support/sh_bed.h"

// ---- rotation --------------------------------------------------------------------------------------------------
static void rotate_reference(const sh_coeffs *f, const double R[3][3], const sh_quadrature *q, sh_coeffs *g)
{
    // g_k = int f(R^-1 w) Y_k(w) dw on the exact rule (f band-limited to the same order).
    sh_coeffs_zero(g, f->order);
    double y[SH_MAX_COEFFS];
    for (uint32_t i = 0; i < q->count; i++) {
        double src[3], v[3];
        mat_t_vec(R, q->dir[i], src);
        sh_eval_sum_d(f, src, v);
        sh_eval_d(f->order, q->dir[i], y);
        for (int k = 0; k < sh_count(f->order); k++)
            for (int ch = 0; ch < 3; ch++) g->c[k][ch] += q->weight_sr[i] * v[ch] * y[k];
    }
}

static void test_rotation(void)
{
    sh_quadrature q;
    BN_CHECK(sh_quadrature_create(12, 24, &q) == BN_OK);
    double worst_proj = 0, worst_orth = 0, worst_energy = 0, worst_comp = 0;
    for (int t = 0; t < 8; t++) {
        double R[3][3], R2[3][3], R12[3][3];
        rnd_rotation(R), rnd_rotation(R2);
        mat_mul(R, R2, R12);
        sh_coeffs f, g, gref, h1, h2;
        rnd_coeffs(&f, 10);
        sh_rotation rot, rot2, rot12;
        sh_rotation_init(&rot, 10, R);
        sh_rotation_init(&rot2, 10, R2);
        sh_rotation_init(&rot12, 10, R12);
        sh_rotation_apply(&rot, &f, &g);
        rotate_reference(&f, R, &q, &gref);
        worst_proj = fmax(worst_proj, max_abs_diff(&g, &gref));
        // composition: D(R1 R2) f = D(R1) (D(R2) f)
        sh_rotation_apply(&rot2, &f, &h1);
        sh_rotation_apply(&rot, &h1, &h1);
        sh_rotation_apply(&rot12, &f, &h2);
        worst_comp = fmax(worst_comp, max_abs_diff(&h1, &h2));
        // orthogonality of each band matrix
        for (int l = 0; l < 10; l++) {
            const double *d = sh_rotation_band(&rot, l);
            int n = 2 * l + 1;
            for (int i = 0; i < n; i++)
                for (int j = 0; j < n; j++) {
                    double s = 0;
                    for (int k = 0; k < n; k++) s += d[i * n + k] * d[j * n + k];
                    worst_orth = fmax(worst_orth, fabs(s - (i == j)));
                }
        }
        double e0[30], e1[30];
        sh_band_energy(&f, e0), sh_band_energy(&g, e1);
        for (int k = 0; k < 30; k++) worst_energy = fmax(worst_energy, fabs(e0[k] - e1[k]) / fmax(e0[k], 1e-300));
    }
    printf("rotation, order 10, 8 random rotations: |D f - reprojection| %.2e, |D(R1R2) - D(R1)D(R2)| %.2e, "
           "|D D^T - I| %.2e, band energy rel. change %.2e\n", worst_proj, worst_comp, worst_orth, worst_energy);
    CHECK(worst_proj < 1e-9, "%.3g", worst_proj);
    CHECK(worst_comp < 1e-12, "%.3g", worst_comp);
    CHECK(worst_orth < 1e-12, "%.3g", worst_orth);
    CHECK(worst_energy < 1e-12, "%.3g", worst_energy);
    // Lower orders are the leading blocks of the same matrices.
    double R[3][3];
    rnd_rotation(R);
    sh_rotation r3, r10;
    sh_rotation_init(&r3, 3, R);
    sh_rotation_init(&r10, 10, R);
    CHECK(memcmp(r3.m, r10.m, sizeof(double) * 35) == 0);
    sh_quadrature_destroy(&q);

    // Euler convention: R = Ry(yaw) Rx(pitch) Rz(roll), right-handed.
    double E[3][3], v[3];
    const double X[3] = {1, 0, 0}, Y[3] = {0, 1, 0};
    sh_rotation_matrix_euler_deg(90, 0, 0, E);
    mat_vec(E, X, v);
    CHECK(fabs(v[0]) < 1e-15 && fabs(v[1]) < 1e-15 && fabs(v[2] + 1) < 1e-15, "yaw +90: +X -> -Z");
    sh_rotation_matrix_euler_deg(0, 90, 0, E);
    mat_vec(E, Y, v);
    CHECK(fabs(v[2] - 1) < 1e-15, "pitch +90: +Y -> +Z");
    sh_rotation_matrix_euler_deg(0, 0, 90, E);
    mat_vec(E, X, v);
    CHECK(fabs(v[1] - 1) < 1e-15, "roll +90: +X -> +Y");
    double A[3][3], B[3][3], C[3][3], AB[3][3], ABC[3][3];
    sh_rotation_matrix_euler_deg(30, 0, 0, A);
    sh_rotation_matrix_euler_deg(0, -50, 0, B);
    sh_rotation_matrix_euler_deg(0, 0, 70, C);
    mat_mul(A, B, AB);
    mat_mul(AB, C, ABC);
    sh_rotation_matrix_euler_deg(30, -50, 70, E);
    double we = 0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) we = fmax(we, fabs(E[i][j] - ABC[i][j]));
    CHECK(we < 1e-15, "R = Ry Rx Rz");

    // A map rotated by a rotation that permutes the lat-long texels projects EXACTLY (to rounding) to the rotated
    // coefficients: the rule is invariant, so sum Omega f(R^-1 w_i) Y(w_i) = D sum Omega f(w_j) Y(w_j).
    // yaw +90 (Euler) shifts the image left by W/4; a half-turn about X maps column i to (3W/2 - 1 - i) mod W and
    // row j to H - 1 - j.
    disk dk = {{0.3, 0.8, -0.52}, cos(0.3), {4, 2, 1}, 0.1};
    double nd = sqrt(0.09 + 0.64 + 0.2704);
    for (int i = 0; i < 3; i++) dk.dir[i] /= nd;
    const uint32_t W = 128, H = 64;
    image f = make_map(W, H, fn_disk, &dk), g1, g2;
    BN_CHECK(image_alloc(&g1, W, H, "yaw") == BN_OK && image_alloc(&g2, W, H, "x180") == BN_OK);
    for (uint32_t j = 0; j < H; j++)
        for (uint32_t i = 0; i < W; i++) {
            memcpy(image_at(&g1, (i + 3 * W / 4) % W, j), image_at(&f, i, j), 16);
            memcpy(image_at(&g2, (3 * W / 2 - 1 - i) % W, H - 1 - j), image_at(&f, i, j), 16);
        }
    sh_coeffs cf, cg1, cg2, rf1, rf2;
    CHECK(sh_project_latlong_d(10, &f, "f", &cf) == BN_OK);
    CHECK(sh_project_latlong_d(10, &g1, "g1", &cg1) == BN_OK);
    CHECK(sh_project_latlong_d(10, &g2, "g2", &cg2) == BN_OK);
    const double Rx180[3][3] = {{1, 0, 0}, {0, -1, 0}, {0, 0, -1}};
    sh_rotation_matrix_euler_deg(90, 0, 0, E);
    sh_rotation ry, rx;
    sh_rotation_init(&ry, 10, E);
    sh_rotation_init(&rx, 10, Rx180);
    sh_rotation_apply(&ry, &cf, &rf1);
    sh_rotation_apply(&rx, &cf, &rf2);
    double d1 = max_abs_diff(&rf1, &cg1), d2 = max_abs_diff(&rf2, &cg2);
    printf("permuting rotations of a 128x64 disk map: |D proj(f) - proj(f o R^-1)| = %.2e (yaw 90), %.2e (x 180)\n", d1, d2);
    CHECK(d1 < 1e-12 && d2 < 1e-12, "%.3g %.3g", d1, d2);
    double ef[30], eg[30];
    sh_band_energy(&cf, ef), sh_band_energy(&cg2, eg);
    for (int k = 0; k < 30; k++) CHECK_REL(ef[k], eg[k], 1e-11, 1e-15);
    image_free(&g1);
    image_free(&g2);

    // An arbitrary rotation of a band-limited map: the two sides differ only by the rule's error on each.
    sh_coeffs b, cb, cbr, rb;
    rnd_coeffs(&b, 5);
    double Rr[3][3];
    sh_rotation_matrix_euler_deg(37, -21, 12, Rr);
    image bm = make_map(256, 128, fn_sh, &b);
    sh_rotation r5;
    sh_rotation_init(&r5, 5, Rr);
    sh_coeffs bro;
    sh_rotation_apply(&r5, &b, &bro); // the rotated function is the band-limited expansion D b
    image bmr = make_map(256, 128, fn_sh, &bro);
    CHECK(sh_project_latlong_d(5, &bm, "b", &cb) == BN_OK);
    CHECK(sh_project_latlong_d(5, &bmr, "b rotated", &cbr) == BN_OK);
    sh_rotation_apply(&r5, &cb, &rb);
    // Each projected coefficient errs by at most sum_k |b_k| tol (per channel); D is orthogonal per band, so the
    // max-norm of D e is at most sqrt(2l+1) max|e| <= 3 max|e| at order 5; plus the other side's error.
    double dr = max_abs_diff(&rb, &cbr), scale = 0;
    for (int ch = 0; ch < 3; ch++) {
        double sc = 0;
        for (int k = 0; k < 25; k++) sc += fabs(b.c[k][ch]);
        scale = fmax(scale, sc);
    }
    double tol_rot = (3 + 1) * scale * centre_rule_tol(5, 128);
    printf("rotated 256x128 band-limited map (37,-21,12): |D proj(f) - proj(rotated)| = %.2e (tol %.2e)\n", dr, tol_rot);
    CHECK(dr < tol_rot, "%.3g", dr);
    image_free(&bm);
    image_free(&bmr);
    image_free(&f);
}

// ---- windows, global minimum, automatic window, ringing, reconstruction -------------------------------------------
static double min3(const double v[3]) { return fmin(v[0], fmin(v[1], v[2])); }
static double windowed_min_of(const sh_coeffs *c, sh_window_kind kind, double param, bool irr)
{
    sh_coeffs w = *c;
    if (irr) sh_irradiance(&w, &w);
    sh_window win = {kind, param};
    sh_window_apply(&win, &w);
    double mv[3], md[3][3];
    sh_find_min(&w, mv, md);
    return min3(mv);
}

static void test_windows(void)
{
    double sg[SH_MAX_ORDER];
    sh_window w;
    CHECK(sh_window_parse("sloan", &w) && w.kind == SH_WINDOW_SLOAN && w.param == SH_SLOAN_DEFAULT_LAMBDA);
    CHECK(sh_window_parse("sloan:0.02", &w) && w.param == 0.02);
    CHECK(sh_window_parse("hann:4.5", &w) && w.kind == SH_WINDOW_HANN && w.param == 4.5);
    CHECK(sh_window_parse("lanczos", &w) && w.kind == SH_WINDOW_LANCZOS && w.param == 0);
    CHECK(sh_window_parse("none", &w) && w.kind == SH_WINDOW_NONE);
    CHECK(!sh_window_parse("none:2", &w) && !sh_window_parse("sloan:-1", &w) && !sh_window_parse("hann:", &w) &&
          !sh_window_parse("hanning", &w) && !sh_window_parse("auto", &w) && !sh_window_parse("sloan:1x", &w));
    sh_window_weights(&(sh_window){SH_WINDOW_SLOAN, 0.005}, 10, sg);
    CHECK_NEAR(sg[0], 1, 0);
    CHECK_NEAR(sg[1], 1 / 1.02, 1e-15);
    CHECK_NEAR(sg[9], 1 / (1 + 0.005 * 81 * 100), 1e-15);
    sh_window_weights(&(sh_window){SH_WINDOW_HANN, 0}, 4, sg); // w = L = 4
    CHECK_NEAR(sg[1], 0.5 * (1 + cos(M_PI / 4)), 1e-15);
    CHECK_NEAR(sg[2], 0.5, 1e-15);
    CHECK(sg[4] == 0 && sg[9] == 0, "bands beyond the order are zero");
    sh_window_weights(&(sh_window){SH_WINDOW_LANCZOS, 3}, 10, sg);
    CHECK_NEAR(sg[1], sin(M_PI / 3) / (M_PI / 3), 1e-15);
    CHECK(sg[3] == 0 && sg[5] == 0, "lanczos cutoff");
    sh_window_weights(&(sh_window){SH_WINDOW_HANN, INFINITY}, 10, sg);
    CHECK(sg[9] == 1, "infinite cutoff = no window");

    // Global minimum, closed form: order-3 irradiance of a unit directional light along d is
    // E(t) = (1/4)(3/8 + 2t + 15t^2/8), t = n.d, minimal on the ring t = -8/15 with E = -19/480.
    sh_coeffs e;
    double d[3] = {0.2, -0.5, 0.7}, y[SH_MAX_COEFFS];
    double nd = sqrt(0.04 + 0.25 + 0.49);
    for (int i = 0; i < 3; i++) d[i] /= nd;
    sh_coeffs_zero(&e, 3);
    sh_eval_d(3, d, y);
    for (int k = 0; k < 9; k++)
        for (int ch = 0; ch < 3; ch++) e.c[k][ch] = y[k] * (ch + 1);
    sh_irradiance(&e, &e);
    double mv[3], md[3][3];
    sh_find_min(&e, mv, md);
    for (int ch = 0; ch < 3; ch++) {
        CHECK_NEAR(mv[ch], -19.0 / 480.0 * (ch + 1), 1e-12);
        CHECK_NEAR(md[ch][0] * d[0] + md[ch][1] * d[1] + md[ch][2] * d[2], -8.0 / 15.0, 1e-5);
    }
    // Random expansions against brute force on 40k random directions: the search must find at least as low.
    double worst_gap = -INFINITY;
    for (int t = 0; t < 6; t++) {
        int order = t < 2 ? 3 : t < 4 ? 6 : 10;
        sh_coeffs c;
        rnd_coeffs(&c, order);
        sh_find_min(&c, mv, md);
        double brute[3] = {INFINITY, INFINITY, INFINITY};
        for (int i = 0; i < 40000; i++) {
            double dd[3], v[3];
            rnd_dir(dd);
            sh_eval_sum_d(&c, dd, v);
            for (int ch = 0; ch < 3; ch++) brute[ch] = fmin(brute[ch], v[ch]);
        }
        for (int ch = 0; ch < 3; ch++) {
            double v[3];
            sh_eval_sum_d(&c, md[ch], v);
            CHECK_NEAR(v[ch], mv[ch], 1e-12); // the reported direction gives the reported value
            worst_gap = fmax(worst_gap, mv[ch] - brute[ch]);
        }
    }
    printf("global minimum: search - brute force (40k points), worst = %.2e (must be <= 0)\n", worst_gap);
    CHECK(worst_gap <= 1e-12, "%.3g", worst_gap);

    // Automatic windows on a ringing case: a bright disk (0.3 rad) on a dim background, order 10.
    disk dk = {{0, 0.6, 0.8}, cos(0.3), {20, 10, 5}, 0.05};
    image dm = make_map(256, 128, fn_disk, &dk);
    sh_coeffs c;
    CHECK(sh_project_latlong_d(10, &dm, "disk", &c) == BN_OK);
    double m_none = windowed_min_of(&c, SH_WINDOW_NONE, 0, false);
    CHECK(m_none < 0, "the unwindowed disk rings below zero: %.3g", m_none);
    const sh_window_kind fams[3] = {SH_WINDOW_SLOAN, SH_WINDOW_HANN, SH_WINDOW_LANCZOS};
    for (int f = 0; f < 3; f++) {
        sh_window chosen;
        sh_auto_window_info info;
        CHECK(sh_window_auto(&c, fams[f], false, &chosen, &info));
        CHECK(chosen.kind == fams[f]);
        CHECK(info.min_value >= 0, "%s: %.3g", sh_window_name(fams[f]), info.min_value);
        // weakest: a slightly weaker window of the same family rings again
        double weaker = fams[f] == SH_WINDOW_SLOAN ? chosen.param * 0.999 : chosen.param * 1.001;
        double m_weaker = windowed_min_of(&c, fams[f], weaker, false);
        CHECK(m_weaker < 0, "%s weaker than auto: %.3g", sh_window_name(fams[f]), m_weaker);
        printf("auto %s on a disk map, order 10: param %.6g, min %.2e (unwindowed %.3g, 0.1%% weaker %.2e), %d searches\n",
               sh_window_name(fams[f]), chosen.param, info.min_value, m_none, m_weaker, info.iterations);
        // ringing figures after the window: no texel is negative, so the negative fraction is exactly 0
        sh_coeffs cw = c;
        sh_window_apply(&chosen, &cw);
        sh_ringing rg;
        CHECK(sh_ringing_latlong(&cw, &dm, "disk", &rg) == BN_OK);
        CHECK(rg.negative_fraction[0] == 0 && rg.negative_fraction[1] == 0 && rg.negative_fraction[2] == 0);
        CHECK(min3(rg.min_value) >= 0);
    }
    // Irradiance target: order 3 of a directional light rings (-19/480 above), the window fixes it.
    sh_coeffs_zero(&e, 3);
    for (int k = 0; k < 9; k++)
        for (int ch = 0; ch < 3; ch++) e.c[k][ch] = y[k];
    sh_window chosen;
    sh_auto_window_info info;
    CHECK(sh_window_auto(&e, SH_WINDOW_SLOAN, true, &chosen, &info) && info.min_value >= 0 && chosen.param > 0);
    CHECK(windowed_min_of(&e, SH_WINDOW_SLOAN, chosen.param * 0.999, true) < 0);
    // Nothing to do for a non-negative expansion; impossible when L00 < 0.
    sh_coeffs pos;
    sh_coeffs_zero(&pos, 4);
    for (int ch = 0; ch < 3; ch++) pos.c[0][ch] = 1, pos.c[2][ch] = 0.3, pos.c[6][ch] = 0.1;
    CHECK(sh_window_auto(&pos, SH_WINDOW_SLOAN, false, &chosen, &info) && chosen.param == 0);
    CHECK(sh_window_auto(&pos, SH_WINDOW_HANN, false, &chosen, &info) && isinf(chosen.param));
    sh_coeffs neg = pos;
    neg.c[0][1] = -1;
    CHECK(!sh_window_auto(&neg, SH_WINDOW_SLOAN, false, &chosen, &info));
    CHECK(!sh_window_auto(&neg, SH_WINDOW_LANCZOS, false, &chosen, &info));

    // Ringing figures, unwindowed disk: recompute the negative fraction and the L2 error independently from a
    // reconstructed image (float pixels, so 1e-5).
    sh_ringing rg;
    CHECK(sh_ringing_latlong(&c, &dm, "disk", &rg) == BN_OK);
    image rec;
    BN_CHECK(image_alloc(&rec, dm.width, dm.height, "rec") == BN_OK);
    sh_reconstruct_latlong(&c, false, &rec);
    for (int ch = 0; ch < 3; ch++) {
        double neg_s = 0, abs_s = 0, e2 = 0, r2 = 0;
        for (uint32_t j = 0; j < rec.height; j++) {
            double om = sh_latlong_solid_angle_sr(rec.width, rec.height, j);
            for (uint32_t i = 0; i < rec.width; i++) {
                double fh = image_at(&rec, i, j)[ch], f0 = image_at(&dm, i, j)[ch];
                neg_s += om * fmax(-fh, 0), abs_s += om * fabs(fh), e2 += om * (fh - f0) * (fh - f0), r2 += om * f0 * f0;
            }
        }
        CHECK_REL(rg.negative_fraction[ch], neg_s / abs_s, 1e-5, 0);
        CHECK_REL(rg.l2_error[ch], sqrt(e2 / r2), 1e-5, 0);
        CHECK(rg.min_value[ch] < 0);
    }
    printf("ringing, disk order 10 unwindowed: min %.3g, negative fraction %.3g, L2 error %.3g (R)\n", rg.min_value[0],
           rg.negative_fraction[0], rg.l2_error[0]);
    image_free(&rec);
    // Exact expansion of a constant against its map: min = v, nothing negative, L2 error ~ 0; zero coefficients: 1.
    const double v[3] = {0.5, 1, 2};
    image cm = make_map(64, 32, fn_const, (void *)v);
    sh_coeffs cc;
    sh_coeffs_zero(&cc, 5);
    for (int ch = 0; ch < 3; ch++) cc.c[0][ch] = sqrt(4 * M_PI) * v[ch];
    CHECK(sh_ringing_latlong(&cc, &cm, "const", &rg) == BN_OK);
    for (int ch = 0; ch < 3; ch++) {
        CHECK_NEAR(rg.min_value[ch], v[ch], 1e-12);
        CHECK(rg.negative_fraction[ch] == 0);
        CHECK(rg.l2_error[ch] < 1e-12);
    }
    sh_coeffs_zero(&cc, 5);
    CHECK(sh_ringing_latlong(&cc, &cm, "const", &rg) == BN_OK);
    CHECK_NEAR(rg.l2_error[1], 1.0, 1e-15);
    image_free(&cm);
    image_free(&dm);

    // Reconstruction: texel centres carry the expansion; re-projection returns it within the rule's error.
    sh_coeffs b, rb;
    rnd_coeffs(&b, 5);
    image r1;
    BN_CHECK(image_alloc(&r1, 256, 128, "rec") == BN_OK);
    sh_reconstruct_latlong(&b, false, &r1);
    double dd[3], vv[3];
    envmap_dir_d((17 + 0.5) / 256, (99 + 0.5) / 128, dd);
    sh_eval_sum_d(&b, dd, vv);
    CHECK_REL(image_at(&r1, 17, 99)[2], vv[2], 1e-6, 1e-7);
    CHECK(image_at(&r1, 17, 99)[3] == 1.0f);
    CHECK(sh_project_latlong_d(5, &r1, "rec", &rb) == BN_OK);
    double sc = 0;
    for (int k = 0; k < 25; k++) sc = fmax(sc, fabs(b.c[k][0]) + fabs(b.c[k][1]) + fabs(b.c[k][2]));
    CHECK(max_abs_diff(&b, &rb) < 25 * sc * centre_rule_tol(5, 128), "%.3g", max_abs_diff(&b, &rb));
    image_free(&r1);
}

int main(void)
{
    test_rotation();
    test_windows();
    return check_report();
}
