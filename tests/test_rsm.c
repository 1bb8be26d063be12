// Reflective shadow maps (passes/rsm.h), with validation on; every frame must be free of NaN and Inf.
//  CPU:  the texel solid angle against its closed form; the two estimators' normalisations on a synthetic map
//        (the normalised one is unbiased for the sum over texels, the paper's converges to the derived
//        3 r / (2 r_max) reweighting).
//  GPU:  flux conservation of the RSM (spot cone, directional light, grazing light) against closed forms; the
//        gather against its CPU mirror; the exhaustive sum against the CPU one-bounce reference region by region,
//        on the built-in Cornell box and the shared one; convergence and unbiasedness against N; the
//        low-resolution scheme; and the stability cases (flicker under small light steps, near-contact corners,
//        grazing light, thin geometry), each with the bound justified where it is asserted.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "gpu_test.h"
#include "support/rsm_eval.h"
#include "support/rsm_render.h"
#include "scene/build.h"

static gpu_context ctx;

// The box's test bed of test_exhaustive, test_convergence, test_flicker and test_corners (80x45, the reference at
// every pixel, 6 cm cells): rsm_testbed_init's last four arguments; main makes it once.
#define BOX_BED 80, 45, 1, 0.06

// The estimator itself: the fixed pattern and no filter (the filter and the interleaved pattern, the defaults since
// 2026-12-24, have their own tests in test_rsm_filter.c).
static rsm_settings base(uint32_t w, uint32_t h)
{
    return (rsm_settings){.width = w, .height = h, .rsm_size = 64, .samples = 64, .r_max = 1.0f, .indirect_scale = 1,
                          .lowres = 1, .store_indirect = true, .pattern = RSM_PATTERN_FIXED, .filter = RSM_FILTER_NONE,
                          .direct = {.shadow_size = 256, .pcf_radius = 1}};
}

// Pooled relative RMS and L1 difference of two frames' indirect radiance over the pixels both cover.
static void frame_diff(const rsm_frame *a, const rsm_frame *ref, double *rms, double *l1)
{
    double sq = 0, ab = 0, sum = 0;
    size_t n = 0;
    for (size_t i = 0; i < (size_t)a->width * a->height; i++) {
        if (ref->position[4 * i + 3] == 0 || ref->albedo[4 * i + 3] == 0) continue;
        for (int c = 0; c < 3; c++) {
            double d = a->indirect[4 * i + c] - ref->indirect[4 * i + c];
            sq += d * d, ab += fabs(d), sum += ref->indirect[4 * i + c], n++;
        }
    }
    *rms = n && sum > 0 ? sqrt(sq / n) / (sum / n) : 0;
    *l1 = sum > 0 ? ab / sum : 0;
}

static void print_error(const char *what, const rsm_error *e)
{
    printf("%-44s", what);
    for (int r = 0; r < RSM_REGION_COUNT; r++)
        if (e->pixels[r])
            printf(" %s %.3f (x%.2f)", rsm_region_names[r], e->rel_l1[r], e->ref_mean[r] > 0 ? e->gpu_mean[r] / e->ref_mean[r] : 0);
    printf("\n");
}

// ---- CPU -------------------------------------------------------------------------------------------------------

static void test_solid_angle(void)
{
    const double half_deg[3] = {10, 58.3, 80};
    const uint32_t sizes[2] = {64, 256};
    for (int a = 0; a < 3; a++)
        for (int k = 0; k < 2; k++) {
            double t = tan(half_deg[a] * M_PI / 180), sum = 0, worst = 0;
            uint32_t S = sizes[k];
            for (uint32_t j = 0; j < S; j++)
                for (uint32_t i = 0; i < S; i++) {
                    double exact = rsm_texel_solid_angle_exact(i, j, S, t);
                    sum += exact;
                    worst = fmax(worst, fabs(rsm_texel_solid_angle((float)i, (float)j, (float)S, (float)t) - exact) / exact);
                }
            // The closed form's texels tile the frustum exactly.
            CHECK_REL(sum, rsm_frustum_solid_angle(t), 1e-9, 0);
            // The 2x2 Gauss rule in float (docs/rsm.md has the table): float rounding, up to 4e-7, once the texels
            // are small enough; at S = 64 and 80 degrees its h^4 truncation shows: 1.8e-5 measured.
            double bound = S == 64 && half_deg[a] > 70 ? 3e-5 : 1e-6;
            CHECK(worst < bound, "half-angle %g, S %u: %g", half_deg[a], S, worst);
        }
}

// A synthetic 32 x 32 map of texels on the plane z = 0 over [0, 1]^2, normals +Z, varying flux, seen by a receiver
// above it; an orthographic light view that maps the plane onto the map.
static void synthetic_map(rsm_layer_cpu *m, float *pos, uint32_t *nf, uint32_t S)
{
    memset(m, 0, sizeof *m);
    m->size = S;
    m->position = pos, m->normal_flux = nf;
    float vp[16] = {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1, 0, -1, -1, 0, 1};
    memcpy(m->light.view_proj.m, vp, sizeof vp);
    m->light.position_type.w = LIGHT_DIRECTIONAL;
    m->light.color = (gvec4){1, 1, 1, 0};
    for (uint32_t j = 0; j < S; j++)
        for (uint32_t i = 0; i < S; i++) {
            size_t k = (size_t)j * S + i;
            float x = (i + 0.5f) / S, y = (j + 0.5f) / S;
            pos[4 * k] = x, pos[4 * k + 1] = y, pos[4 * k + 2] = 0, pos[4 * k + 3] = 1e-4f;
            float q = 1e-3f * (1.0f + 0.8f * sinf(7 * x) * cosf(5 * y));
            nf[4 * k] = image_float_to_half(0) | (uint32_t)image_float_to_half(0) << 16;
            nf[4 * k + 1] = image_float_to_half(1) | (uint32_t)image_float_to_half(1) << 16;
            nf[4 * k + 2] = image_float_to_half(1) | (uint32_t)image_float_to_half(1) << 16;
            memcpy(&nf[4 * k + 3], &q, 4);
        }
}

static uint64_t rng = 0x853c49e6748fea9bull;
static double uniform01(void)
{
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(rng >> 11) * (1.0 / 9007199254740992.0);
}

static void test_estimators_cpu(void)
{
    const uint32_t S = 32, N = 256, K = 64;
    float *pos = malloc(S * S * 16);
    uint32_t *nf = malloc(S * S * 16);
    rsm_layer_cpu m;
    synthetic_map(&m, pos, nf, S);
    float(*table)[4] = malloc(N * sizeof *table);
    rsm_sample_table(N, table);
    vec3 x = v3(0.43f, 0.57f, 0.35f), n = v3(0, 0, -1);
    for (int paper = 0; paper < 2; paper++) {
        const float r_max = 1.5f; // covers the whole map from anywhere in it
        double norm = paper ? rsm_norm_paper((const float(*)[4])table, N, r_max, S) : rsm_norm_normalized(N, r_max, S);
        // What the estimator converges to: the sum over texels (normalised), or the sum reweighted by
        // 3 r_p / (2 r_max), r_p the texel's distance from (s, t) in uv units (paper; docs/rsm.md).
        double target = 0, st[2] = {0.43, 0.57};
        for (uint32_t j = 0; j < S; j++)
            for (uint32_t i = 0; i < S; i++) {
                double du = (i + 0.5) / S - st[0], dv = (j + 0.5) / S - st[1], rp = sqrt(du * du + dv * dv);
                const float *p = pos + 4 * ((size_t)j * S + i);
                double d[3] = {p[0] - x.x, p[1] - x.y, p[2] - x.z}, d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                float q;
                memcpy(&q, &nf[4 * ((size_t)j * S + i) + 3], 4);
                // E_p / (colour rho) = q max(0, n_p.(x - x_p)) max(0, n.(x_p - x)) / (pi |d|^2 (|d|^2 + a_p)), n_p = +Z, n = -Z
                double term = q * fmax(0, -d[2]) * fmax(0, -d[2]) / (d2 * (d2 + p[3])) / M_PI;
                target += paper ? term * 3 * rp / (2 * r_max) : term;
            }
        double sum = 0, sum2 = 0;
        for (uint32_t k = 0; k < K; k++) {
            double E[3];
            rsm_gather_cpu(&m, 1, (const float(*)[4])table, N, r_max, norm, paper ? RSM_FLAG_PAPER : 0, (float)uniform01(), 0, 0,
                           x, n, E);
            sum += E[0], sum2 += E[0] * E[0];
        }
        double mean = sum / K, sd = sqrt(fmax(0, sum2 / K - mean * mean)), se = sd / sqrt(K);
        printf("synthetic map, %s weights: mean of %u rotations %.6g (sd %.3g), predicted %.6g\n", paper ? "paper" : "normalised", K,
               mean, sd, target);
        // Random rotations make each estimate an unbiased sample up to the radial midpoint rule (xi1 fixed at
        // (k + 1/2)/N; its error is O(1/N^2), < 0.5 % here); 4 standard errors leave a 6e-5 chance of a false alarm.
        CHECK(fabs(mean - target) <= 4 * se + 5e-3 * target, "%s: %g vs %g (se %g)", paper ? "paper" : "normalised", mean, target, se);
        if (!paper) {
            double E[3];
            rsm_gather_cpu(&m, 1, NULL, 0, 0, 1, RSM_FLAG_EXHAUSTIVE, 0, 0, 0, x, n, E);
            CHECK_REL(E[0], target, 1e-9, 0); // the exhaustive path sums the same terms
        }
    }
    free(table);
    free(pos);
    free(nf);
}

// ---- GPU: the RSM itself -------------------------------------------------------------------------------------

static double flux_sum(rsm_renderer *r, uint32_t layer)
{
    rsm_layer_cpu m;
    if (rsm_layer_read(&ctx, r, layer, &m)) return NAN;
    double sum = 0;
    bool finite = true;
    for (uint32_t j = 0; j < m.size; j++)
        for (uint32_t i = 0; i < m.size; i++) {
            vec3 f = rsm_texel_flux(&m, i, j);
            finite &= isfinite(f.x) && f.x >= 0;
            sum += f.x;
        }
    CHECK(finite);
    rsm_layer_free(&m);
    return sum;
}

static void test_flux(void)
{
    const float rho = 0.6f;
    for (int kind = 0; kind < 3; kind++) { // spot, directional at 30 degrees, directional at 5 degrees (grazing)
        scene_builder b;
        scene_builder_init(&b, "rsm-flux");
        scene_material m = scene_material_diffuse("floor", rho, rho, rho);
        int mat = scene_builder_add_material(&b, &m);
        scene_builder_add_quad(&b, "floor", mat, v3(-2, 0, 2), v3(4, 0, 0), v3(0, 0, -4), 1, 1);
        const float inner = (float)(30 * M_PI / 180), outer = (float)(55 * M_PI / 180), I = 10.0f, E = 10.0f;
        float elev = (float)((kind == 1 ? 30 : 5) * M_PI / 180);
        scene_light l = kind == 0 ? scene_light_spot("spot", v3(0, 1, 0), v3(0, -1, 0), I, inner, outer, v3(1, 1, 1))
                                  : scene_light_directional("sun", v3(0, -sinf(elev), -cosf(elev)), E, v3(1, 1, 1));
        scene_builder_add_light(&b, &l);
        scene s;
        scene_builder_finish(&b, &s);
        gpu_scene gs;
        CHECK(gpu_scene_create(&ctx, &s, &gs) == BN_OK);
        gpu_environment env;
        CHECK(gpu_environment_create(&ctx, NULL, 1, &env) == BN_OK);
        render_camera cam;
        camera_from_scene(&s, -1, 32, 18, &cam);
        rsm_settings rs = base(32, 18);
        rs.rsm_size = 256;
        rsm_renderer r;
        CHECK(rsm_create(&ctx, &gs, &rs, &r) == BN_OK);
        rsm_frame f;
        CHECK(rsm_frame_render(&ctx, &r, &gs, &env, &cam, &f) == BN_OK);
        rsm_frame_free(&f);
        double got = flux_sum(&r, 0), want;
        if (kind == 0) // rho * integral of I a^2 over the cone (the floor catches all of it: radius 1.43 m < 2 m)
            want = rho * 2 * M_PI * I * ((1 - cos(inner)) + (cos(inner) - cos(outer)) / 3);
        else // rho * E * (the floor's area seen by the light) = rho E sin(elevation) A
            want = rho * E * sin(elev) * 16.0;
        printf("RSM flux, %s: %.6g lm, closed form %.6g (%.2e)\n", kind == 0 ? "spot" : kind == 1 ? "sun at 30 deg" : "sun at 5 deg", got,
               want, fabs(got - want) / want);
        // Spot: texels sample a^2 at their centres (a smooth integrand: O(1/S^2), measured 1.5e-4); directional: the
        // floor's edges cut texels, each of which counts whole or not at all: measured 8e-5 at 30 degrees, and 2.0e-2
        // at 5 degrees, where the projected floor is 0.35 m = 15.8 texels (of 2.2 cm) tall, so one row of texels
        // more or less at its near and far edges is up to +-6 %: bounded at 4 %.
        CHECK_REL(got, want, kind == 0 ? 1e-3 : kind == 1 ? 3e-3 : 4e-2, 0);
        rsm_destroy(&ctx, &r);
        gpu_environment_destroy(&ctx, &env);
        gpu_scene_destroy(&ctx, &gs);
        scene_free(&s);
    }
}

// The GPU gather against rsm_gather_cpu on the read-back RSM and G-buffer, pixel by pixel.
static void test_mirror(void)
{
    scene s;
    CHECK(scene_builtin("cornell", &s) == BN_OK);
    rsm_testbed t;
    CHECK(rsm_testbed_init(&t, &ctx, &s, 48, 27, 48, 0.2) == BN_OK);
    for (int cfg = 0; cfg < 5; cfg++) {
        rsm_settings rs = base(48, 27);
        rs.rsm_size = 32;
        rs.rotate = cfg == 1 || cfg == 2;
        if (cfg == 4) rs.pattern = RSM_PATTERN_INTERLEAVED; // at F = 1 the gathering cell is the pixel
        rs.paper_weights = cfg == 2;
        rs.samples = cfg == 3 ? 0 : 64;
        rs.rotation_turns = 0.3f;
        rsm_renderer r;
        CHECK(rsm_create(&ctx, &t.gs, &rs, &r) == BN_OK);
        rsm_frame f;
        CHECK(rsm_frame_render(&ctx, &r, &t.gs, &t.env, &t.cam, &f) == BN_OK);
        CHECK(rsm_frame_nonfinite(&f) == 0);
        rsm_layer_cpu m;
        CHECK(rsm_layer_read(&ctx, &r, 0, &m) == BN_OK);
        float(*table)[4] = malloc(RSM_MAX_SAMPLES * sizeof *table);
        rsm_sample_table(rs.samples, table);
        uint32_t flags = (rs.rotate ? RSM_FLAG_ROTATE : 0) | (cfg == 4 ? RSM_FLAG_INTERLEAVE : 0) | (rs.paper_weights ? RSM_FLAG_PAPER : 0) | (rs.samples ? 0 : RSM_FLAG_EXHAUSTIVE);
        double norm = rs.samples ? (rs.paper_weights ? r.norm_paper : r.norm_normalized) : 1;
        int compared = 0, off = 0;
        double worst_inlier = 0;
        for (uint32_t y = 0; y < 27; y++)
            for (uint32_t x = 0; x < 48; x++) {
                size_t i = (size_t)y * 48 + x;
                const float *al = f.albedo + 4 * i, *p = f.position + 4 * i, *nn = f.normal + 4 * i;
                if (p[3] == 0 || al[3] == 0) continue;
                double E[3];
                rsm_gather_cpu(&m, 1, (const float(*)[4])table, rs.samples, rs.r_max, norm, flags, rs.rotation_turns, x, y,
                               v3(p[0], p[1], p[2]), v3_norm(v3(nn[0], nn[1], nn[2])), E);
                for (int c = 0; c < 3; c++) {
                    if (al[c] < 0.05f) continue;
                    double gpu = f.indirect[4 * i + c] / (al[c] / M_PI);
                    double rel = fabs(gpu - E[c]) / fmax(E[c], 1e-6);
                    compared++;
                    // The two agree to float rounding, except where cos/sin of the rotation round differently and a
                    // sample lands on the neighbouring texel (a few pixels in a thousand).
                    if (rel > 1e-4) off++;
                    else worst_inlier = fmax(worst_inlier, rel);
                }
            }
        printf("mirror, %s: %d values, %d beyond 1e-4, worst inlier %.2e\n",
               cfg == 0 ? "fixed" : cfg == 1 ? "rotated" : cfg == 2 ? "paper rotated" : cfg == 3 ? "exhaustive" : "interleaved", compared, off, worst_inlier);
        CHECK(compared > 1000);
        CHECK(off <= (cfg == 3 ? 0 : compared / 100), "%d of %d", off, compared);
        free(table);
        rsm_layer_free(&m);
        rsm_frame_free(&f);
        rsm_destroy(&ctx, &r);
    }
    rsm_testbed_finish(&t, &ctx);
    scene_free(&s);
}

// ---- GPU: accuracy against the reference -----------------------------------------------------------------------

// Every texel summed (no sampling): what is left is the map's discretisation (texel size, the clamp).
// t: the box's bed at 80x45, a reference at every pixel, 6 cm cells (BOX_BED).
static void test_exhaustive(rsm_testbed *t, const char *label, double bound_all, const double bound_region[4])
{
    rsm_settings rs = base(80, 45);
    rs.rsm_size = 128, rs.samples = 0;
    rsm_frame f;
    if (rsm_test_render(&ctx, t, &rs, &f)) {
        rsm_error e;
        rsm_compare(t->s, &t->rcv, t->E_ref, &f, 1.0, NULL, &e);
        char what[96];
        snprintf(what, sizeof what, "exhaustive S=128, %s:", label);
        print_error(what, &e);
        CHECK(e.pixels[RSM_REGION_ALL] > 2000);
        CHECK(e.rel_l1[RSM_REGION_ALL] < bound_all, "%s: %g", label, e.rel_l1[RSM_REGION_ALL]);
        for (int r = 0; r < 4; r++)
            if (e.pixels[r] > 50) CHECK(e.rel_l1[r] < bound_region[r], "%s %s: %g", label, rsm_region_names[r], e.rel_l1[r]);
        rsm_frame_free(&f);
    }
}

// The normalised estimator against N (r_max covering the map), against the exhaustive sum of the same map: the
// sampling error alone. Then its unbiasedness, over random rotations. t: the built-in box's BOX_BED.
static void test_convergence(rsm_testbed *t)
{
    const scene *s = t->s;
    rsm_settings rs = base(80, 45);
    rs.r_max = 1.5f;
    rs.samples = 0;
    rsm_frame exh;
    if (!rsm_test_render(&ctx, t, &rs, &exh)) return;
    rsm_error ee;
    rsm_compare(s, &t->rcv, t->E_ref, &exh, 1.0, NULL, &ee);
    const uint32_t ns[4] = {16, 64, 256, 1024};
    double rms[4], l1[4], ref_err[4];
    rs.rotate = true;
    for (int k = 0; k < 4; k++) {
        rs.samples = ns[k];
        rsm_frame f;
        if (!rsm_test_render(&ctx, t, &rs, &f)) return;
        frame_diff(&f, &exh, &rms[k], &l1[k]);
        rsm_error e;
        rsm_compare(s, &t->rcv, t->E_ref, &f, 1.0, NULL, &e);
        ref_err[k] = e.rel_l1[RSM_REGION_ALL];
        printf("N %4u (rotated, r_max 1.5): sampling error rms %.4f l1 %.4f; against the reference %.4f (exhaustive %.4f)\n", ns[k],
               rms[k], l1[k], ref_err[k], ee.rel_l1[RSM_REGION_ALL]);
        rsm_frame_free(&f);
    }
    // Monte Carlo: the RMS error falls as 1/sqrt(N), i.e. halves per 4x samples; we ask for a factor 1.6 per step
    // (the stratified radii do better than independent samples at first, and the discrete map makes the last
    // steps flatter).
    for (int k = 0; k + 1 < 4; k++) CHECK(rms[k + 1] < rms[k] / 1.6, "N %u -> %u: %g -> %g", ns[k], ns[k + 1], rms[k], rms[k + 1]);
    // At N = 1024 the sampling error adds little to the map's own: the error against the reference stays
    // within the exhaustive error plus the sampling RMS.
    CHECK(ref_err[3] <= ee.rel_l1[RSM_REGION_ALL] + rms[3], "%g vs %g + %g", ref_err[3], ee.rel_l1[RSM_REGION_ALL], rms[3]);
    // Unbiased: the mean of K independent rotations of N = 64 converges to the exhaustive sum. The statistic is the
    // image total T_k (all covered pixels and channels) of each rotation: the K totals are independent, so their
    // spread gives the standard error of their mean, pixel correlations included. 4 standard errors plus 1 % for the
    // radial midpoint rule (xi1 = (k + 1/2)/N is not random).
    const int K = 8;
    rs.samples = 64;
    double T[8], exh_total = 0, tm = 0, tv = 0;
    for (size_t i = 0; i < 80 * 45; i++)
        if (exh.position[4 * i + 3] != 0 && exh.albedo[4 * i + 3] != 0)
            for (int c = 0; c < 3; c++) exh_total += exh.indirect[4 * i + c];
    for (int k = 0; k < K; k++) {
        rs.rotation_turns = (float)uniform01();
        rsm_frame f;
        T[k] = 0;
        if (!rsm_test_render(&ctx, t, &rs, &f)) return;
        for (size_t i = 0; i < 80 * 45; i++)
            if (exh.position[4 * i + 3] != 0 && exh.albedo[4 * i + 3] != 0)
                for (int c = 0; c < 3; c++) T[k] += f.indirect[4 * i + c];
        tm += T[k] / K;
        rsm_frame_free(&f);
    }
    for (int k = 0; k < K; k++) tv += (T[k] - tm) * (T[k] - tm) / (K - 1);
    double se = sqrt(tv / K);
    printf("unbiased: mean image total of %d rotations (N = 64) %.6g +- %.3g vs exhaustive %.6g\n", K, tm, se, exh_total);
    CHECK(fabs(tm - exh_total) <= 4 * se + 0.01 * exh_total, "%g vs %g (se %g)", tm, exh_total, se);
    rsm_frame_free(&exh);
}

// The paper's speed-up: F = 4 against F = 1 at the same N.
static void test_lowres(void)
{
    scene s;
    CHECK(scene_builtin("cornell", &s) == BN_OK);
    rsm_testbed t;
    CHECK(rsm_testbed_init(&t, &ctx, &s, 160, 90, 2, 0.06) == BN_OK);
    rsm_settings rs = base(160, 90);
    rs.r_max = 0.7f; // the bounds below were measured at this r_max (the default until 2026-12-24)
    rsm_frame full, low;
    if (!rsm_test_render(&ctx, &t, &rs, &full)) return;
    rs.lowres = 4;
    rsm_renderer r;
    CHECK(rsm_create(&ctx, &t.gs, &rs, &r) == BN_OK);
    CHECK(rsm_frame_render(&ctx, &r, &t.gs, &t.env, &t.cam, &low) == BN_OK);
    CHECK(rsm_frame_nonfinite(&low) == 0);
    uint32_t listed = r.recomputed_pixels;
    rsm_destroy(&ctx, &r);
    rsm_error ef, el;
    rsm_compare(&s, &t.rcv, t.E_ref, &full, 1.0, NULL, &ef);
    rsm_compare(&s, &t.rcv, t.E_ref, &low, 1.0, NULL, &el);
    print_error("F = 1:", &ef);
    print_error("F = 4:", &el);
    // Exactly gathered pixels (w = 1: the low-resolution samples' own pixels and the recomputed ones) equal the
    // full-resolution gather: the same function of the same pixel.
    int exact = 0, mismatch = 0;
    double rms, l1;
    for (size_t i = 0; i < 160 * 90; i++) {
        if (low.position[4 * i + 3] == 0 || low.albedo[4 * i + 3] == 0 || low.indirect[4 * i + 3] != 1) continue;
        exact++;
        for (int c = 0; c < 3; c++)
            if (fabs(low.indirect[4 * i + c] - full.indirect[4 * i + c]) > 1e-6 * fabs(full.indirect[4 * i + c]) + 1e-12) mismatch++;
    }
    frame_diff(&low, &full, &rms, &l1);
    printf("F = 4: %.1f %% of the pixels recomputed (%u), %d exact pixels, interpolation vs F = 1: rms %.4f l1 %.4f\n",
           100 * low.recomputed_fraction, listed, exact, rms, l1);
    CHECK(mismatch == 0, "%d", mismatch);
    // The interpolation alone, on a noise-free field (every texel summed, S = 64): within 6 % of the full-resolution
    // image at this small size, where an F = 4 cell spans a good part of a wall (measured 4.1 % with the default
    // of 2 suitable corners, 2.0 % with the paper's 3; at 640x360 0.42 % and 0.24 %); most of it at the edges the
    // upsampling accepted.
    {
        rsm_settings ex = base(160, 90);
        ex.samples = 0;
        rsm_frame a, b;
        double erms, el1;
        if (rsm_test_render(&ctx, &t, &ex, &a)) {
            ex.lowres = 4;
            if (rsm_test_render(&ctx, &t, &ex, &b)) {
                frame_diff(&b, &a, &erms, &el1);
                printf("F = 4 on the exhaustive field: interpolation error vs F = 1: rms %.4f l1 %.4f\n", erms, el1);
                CHECK(el1 < 0.06, "%g", el1);
                rsm_frame_free(&b);
            }
            rsm_frame_free(&a);
        }
    }
    CHECK(exact >= (int)listed);
    // The recomputed pixels are the edges: at 160x90 4.9 % measured (1.4 % at 640x360).
    CHECK(low.recomputed_fraction > 0.01 && low.recomputed_fraction < 0.2, "%g", low.recomputed_fraction);
    // The target: no more than 1.2x the full-resolution gather's error against the reference.
    CHECK(el.rel_l1[RSM_REGION_ALL] <= 1.2 * ef.rel_l1[RSM_REGION_ALL], "%g vs %g", el.rel_l1[RSM_REGION_ALL], ef.rel_l1[RSM_REGION_ALL]);
    // With N = 64 and the fixed pattern the full-resolution image carries its own banding, which the interpolation
    // averages: the two differ by about that (measured 8 %).
    CHECK(l1 < 0.15, "%g", l1);
    rsm_frame_free(&full);
    rsm_frame_free(&low);
    rsm_testbed_finish(&t, &ctx);
    scene_free(&s);
}

// ---- GPU: stability ----------------------------------------------------------------------------------------------

// K = 4 rotations (rsm_rotation_sigma).
static double rotation_sigma(rsm_testbed *t, const rsm_settings *rs, const rsm_frame *a, void *arg)
{
    (void)arg;
    return rsm_rotation_sigma(&ctx, t, rs, a, 4, uniform01);
}

// Flicker: the spot turns by 0.25 degrees per frame; on the static pixels the indirect image changes by the true
// change plus the change of the estimator's error. Its bias (the truncation to r_max, the same in both frames)
// cancels; its random part is what moves when the samples land on other texels. We measure that part as sigma,
// the RMS over pixels of the spread of each pixel's estimate over K global rotations of the pattern (new sample
// positions, same map). Two frames' random errors are at most independent, so the RMS of their difference is at
// most sqrt(2) sigma, and flicker <= sqrt(d^2 + 2 sigma^2), d the exhaustive sum's change (no sampling), plus 25 %
// for the map's own re-rasterisation.
static void test_flicker(rsm_testbed *t)
{
    for (int rot = 0; rot < 2; rot++) {
        rsm_settings rs = base(80, 45);
        rs.rotate = rot;
        rs.r_max = 0.7f; // the bounds below were measured at this r_max (the default until 2026-12-24)
        if (!rsm_check_flicker(&ctx, t, t->s, &rs, rotation_sigma, NULL, rot ? "rotated pattern" : "fixed pattern")) break;
    }
}

// Near-contact corners: pixels within 5 cm of another surface, every texel of a 256^2 map summed. At full
// resolution the clamp leaves no fireflies: the largest ratio to the reference stays near 1 (measured 1.14 at
// 160x90; the bound 1.5). With F = 4 the interpolation across the steep rise of the light towards a corner
// overestimates by up to 2.2x (measured, 160x90): the paper's scheme is not made for such gradients; bounded at 3.
// box: the built-in box's BOX_BED (the 80x45 case); the 160x90 case makes its own.
static void test_corners(rsm_testbed *box)
{
    scene *sp = box->s;
    for (int low = 0; low < 2; low++) {
        uint32_t w = low ? 160 : 80, h = low ? 90 : 45;
        rsm_testbed bed, *t = box;
        if (low) {
            CHECK(rsm_testbed_init(&bed, &ctx, sp, w, h, 1, 0.06) == BN_OK);
            t = &bed;
        }
        const scene *s = t->s;
        uint8_t *mask = rsm_contact_mask(s, &t->rcv, 0.05);
        CHECK(mask != NULL);
        rsm_settings rs = base(w, h);
        rs.rsm_size = 256, rs.samples = 0, rs.lowres = low ? 4 : 1;
        rsm_frame f;
        if (mask && rsm_test_render(&ctx, t, &rs, &f)) {
            rsm_error e;
            rsm_compare(s, &t->rcv, t->E_ref, &f, 1.0, mask, &e);
            print_error(low ? "corners, F = 4, 160x90:" : "corners, F = 1, 80x45:", &e);
            printf("  largest ratio to the reference %.2f on %u pixels\n", e.max_ratio[RSM_REGION_ALL], e.pixels[RSM_REGION_ALL]);
            CHECK(e.pixels[RSM_REGION_ALL] > (low ? 300u : 100u));
            // Measured 3.8 % (F = 1) and 5.2 % (F = 4), dominated by the boxes' feet (11 %).
            CHECK(e.rel_l1[RSM_REGION_ALL] < 0.10, "%g", e.rel_l1[RSM_REGION_ALL]);
            CHECK(e.max_ratio[RSM_REGION_ALL] < (low ? 3.0 : 1.5), "%g", e.max_ratio[RSM_REGION_ALL]);
            rsm_frame_free(&f);
        }
        free(mask);
        if (low) rsm_testbed_finish(&bed, &ctx);
    }
}

// The clamp itself, on the CPU mirror: a receiver facing a lit floor from h above it, over a texel's centre. The
// point-emitter term grows as 1/h^2; the clamped one tends to the texel's exitance Phi_p / A_p (docs/rsm.md),
// which is also the most a diffuse plane of that exitance can deliver.
static void test_clamp(void)
{
    scene_builder b;
    scene_builder_init(&b, "rsm-clamp");
    scene_material m = scene_material_diffuse("floor", 0.5f, 0.5f, 0.5f);
    int mat = scene_builder_add_material(&b, &m);
    scene_builder_add_quad(&b, "floor", mat, v3(-2, 0, 2), v3(4, 0, 0), v3(0, 0, -4), 1, 1);
    scene_light l = scene_light_spot("spot", v3(0, 1, 0), v3(0, -1, 0), 10.0f, 0.5f, 0.9f, v3(1, 1, 1));
    scene_builder_add_light(&b, &l);
    scene s;
    scene_builder_finish(&b, &s);
    rsm_testbed t;
    CHECK(rsm_testbed_init(&t, &ctx, &s, 32, 18, 32, 0.5) == BN_OK);
    rsm_settings rs = base(32, 18);
    rsm_renderer r;
    CHECK(rsm_create(&ctx, &t.gs, &rs, &r) == BN_OK);
    rsm_frame f;
    CHECK(rsm_frame_render(&ctx, &r, &t.gs, &t.env, &t.cam, &f) == BN_OK);
    rsm_frame_free(&f);
    rsm_layer_cpu mp;
    CHECK(rsm_layer_read(&ctx, &r, 0, &mp) == BN_OK);
    uint32_t S = mp.size, ci = S / 2 + 3, cj = S / 2 - 2;
    const float *p = mp.position + 4 * ((size_t)cj * S + ci);
    vec3 flux = rsm_texel_flux(&mp, ci, cj);
    double area = M_PI * p[3], exitance = flux.x / area;
    // The same map without its areas (a_p = 0): the point emitter of the paper.
    float *bare = malloc((size_t)S * S * 16);
    memcpy(bare, mp.position, (size_t)S * S * 16);
    for (size_t k = 0; k < (size_t)S * S; k++) bare[4 * k + 3] = 0;
    rsm_layer_cpu mb = mp;
    mb.position = bare;
    for (int k = 0; k < 3; k++) {
        double hgt = k == 0 ? 1e-2 : k == 1 ? 1e-3 : 1e-5, Ec[3], Eb[3];
        vec3 x = v3(p[0], p[1] + (float)hgt, p[2]), n = v3(0, -1, 0);
        rsm_gather_cpu(&mp, 1, NULL, 0, 0, 1, RSM_FLAG_EXHAUSTIVE, 0, 0, 0, x, n, Ec);
        rsm_gather_cpu(&mb, 1, NULL, 0, 0, 1, RSM_FLAG_EXHAUSTIVE, 0, 0, 0, x, n, Eb);
        printf("clamp: receiver %.0e m over a texel (exitance %.4g): clamped %.4g, point emitter %.4g\n", hgt, exitance, Ec[0], Eb[0]);
        CHECK(isfinite(Ec[0]) && isfinite(Eb[0]));
        // Clamped: at most the exitance of the texel under it plus what its neighbours add (a plane of equal
        // exitance delivers at most that exitance): 1.25x leaves room for the spot's gradient across the map.
        CHECK(Ec[0] <= 1.25 * exitance, "%g vs %g", Ec[0], exitance);
        if (k == 2) CHECK(Eb[0] > 100 * exitance, "the point emitter should blow up: %g", Eb[0]);
    }
    free(bare);
    rsm_layer_free(&mp);
    rsm_destroy(&ctx, &r);
    rsm_testbed_finish(&t, &ctx);
    scene_free(&s);
}

// Grazing light (5 degrees over the floor) and thin geometry (a zero-thickness double-sided panel).
static void test_grazing_thin(void)
{
    for (int which = 0; which < 2; which++) {
        scene s;
        if (which == 0) rsm_scene_grazing(&s, 5.0f);
        else rsm_scene_thin(&s);
        rsm_testbed t;
        CHECK(rsm_testbed_init(&t, &ctx, &s, 80, 45, 1, 0.06) == BN_OK);
        rsm_settings rs = base(80, 45);
        rs.rsm_size = 256, rs.samples = 0, rs.lowres = 4;
        rsm_frame f;
        if (rsm_test_render(&ctx, &t, &rs, &f)) {
            rsm_error e;
            rsm_compare(&s, &t.rcv, t.E_ref, &f, 1.0, NULL, &e);
            print_error(which ? "thin panel:" : "grazing light, 5 degrees:", &e);
            int r = RSM_REGION_WALLS;
            CHECK(e.pixels[r] > 200);
            if (which == 0) {
                // The floor is 15 texels tall in the light's view: the wall's indirect light, all of it from the
                // floor, is within 15 % (measured 4 %).
                CHECK(e.rel_l1[r] < 0.15, "%g", e.rel_l1[r]);
            } else {
                // The panel's unlit face sees only the lit floor beyond its edges; the lit face's texels, 0 m away,
                // face the other way and contribute nothing (no leak): within 10 % (measured 2 %), and no light
                // appears from nowhere (mean ratio < 1.1).
                CHECK(e.rel_l1[r] < 0.10, "%g", e.rel_l1[r]);
                CHECK(e.gpu_mean[r] < 1.1 * e.ref_mean[r]);
            }
            rsm_frame_free(&f);
        }
        rsm_testbed_finish(&t, &ctx);
        scene_free(&s);
    }
}

// A point light over a single plane: since 2026-12-25 it gets six RSM layers and no warning (test_rsm_point.c checks
// their light); a plane cannot light itself (cos = 0 at every texel), so the indirect light is 0 and the final image
// the direct one.
static void test_point_light(void)
{
    scene_builder b;
    scene_builder_init(&b, "rsm-point");
    scene_material m = scene_material_diffuse("floor", 0.5f, 0.5f, 0.5f);
    int mat = scene_builder_add_material(&b, &m);
    scene_builder_add_quad(&b, "floor", mat, v3(-1, 0, 1), v3(2, 0, 0), v3(0, 0, -2), 1, 1);
    scene_light l = scene_light_point("bulb", v3(0, 1, 0), 5.0f, v3(1, 1, 1));
    scene_builder_add_light(&b, &l);
    scene s;
    scene_builder_finish(&b, &s);
    rsm_testbed t;
    CHECK(rsm_testbed_init(&t, &ctx, &s, 32, 18, 32, 0.5) == BN_OK);
    int warns = log_warn_count();
    rsm_settings rs = base(32, 18);
    rsm_frame f;
    if (rsm_test_render(&ctx, &t, &rs, &f)) {
        CHECK(log_warn_count() == warns, "%d warnings", log_warn_count() - warns);
        bool zero = true, same = true;
        for (size_t i = 0; i < 32 * 18 * 4; i++) {
            if (i % 4 != 3) zero &= f.indirect[i] == 0;
            if (i % 4 != 3) same &= f.final[i] == f.direct[i];
        }
        CHECK(zero && same);
        rsm_frame_free(&f);
    }
    rsm_testbed_finish(&t, &ctx);
    scene_free(&s);
}

// The direct part is the foundation renderer's image, bit for bit, and the final image is direct + indirect:
// with K = 0, the final image is the raster renderer's.
static void test_direct_is_raster(void)
{
    scene s;
    CHECK(scene_builtin("cornell-open", &s) == BN_OK);
    rsm_testbed t;
    CHECK(rsm_testbed_init(&t, &ctx, &s, 48, 27, 48, 0.5) == BN_OK);
    raster_settings rs0 = {.width = 48, .height = 27, .shadow_size = 256, .pcf_radius = 1};
    raster_renderer rr;
    CHECK(raster_create(&ctx, &t.gs, &rs0, &rr) == BN_OK);
    VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.raster");
    gpu_timer_frame_begin(&ctx, &rr.timer, cmd);
    raster_record(&ctx, cmd, &rr, &t.gs, &t.env, &t.cam);
    CHECK(gpu_cmd_submit_wait(&ctx, cmd, NULL) == BN_OK);
    float *raster = malloc(48 * 27 * 16);
    CHECK(gpu_image_readback(&ctx, &rr.hdr, 0, raster, 48 * 27 * 16) == BN_OK);
    raster_destroy(&ctx, &rr);
    rsm_settings rs = base(48, 27);
    rs.indirect_scale = 0;
    rsm_frame f;
    if (rsm_test_render(&ctx, &t, &rs, &f)) {
        CHECK(memcmp(f.direct, raster, 48 * 27 * 16) == 0, "the direct AOV differs from --method raster");
        bool same = true;
        for (size_t i = 0; i < 48 * 27 * 4; i++)
            if (i % 4 != 3) same &= f.final[i] == raster[i];
        CHECK(same, "K = 0 should give the raster image");
        rsm_frame_free(&f);
    }
    free(raster);
    rsm_testbed_finish(&t, &ctx);
    scene_free(&s);
}

static double t_last;
static void lap(const char *what)
{
    double now = time_now_s();
    printf("[%s: %.1f s]\n", what, now - t_last);
    t_last = now;
}

// With the argument "shared" (the ctest entry test_rsm_shared): the shared box's accuracy check only.
int main(int argc, char **argv)
{
    t_last = time_now_s();
    if (test_shared_part(argc, argv)) {
        const char *shared = test_shared_or_skip("cornell/cornell_box.gltf");
        gpu_test_init(&ctx, false);
        scene s;
        bool loaded = rsm_scene_shared_cornell(shared, &s) == BN_OK;
        CHECK(loaded, "load %s", shared);
        rsm_testbed t;
        if (loaded && rsm_testbed_init(&t, &ctx, &s, BOX_BED) == BN_OK) {
            // The bounds as for the built-in box below.
            test_exhaustive(&t, "shared cornell + spot", 0.025, (const double[4]){0.065, 0.005, 0.025, 0.06});
            rsm_testbed_finish(&t, &ctx);
        } else if (loaded) {
            CHECK(false, "shared cornell test bed");
        }
        if (loaded) scene_free(&s);
        gpu_test_finish(&ctx);
        return check_report();
    }
    test_solid_angle();
    test_estimators_cpu();
    lap("cpu");
    gpu_test_init(&ctx, false);
    test_flux();
    lap("flux");
    test_mirror();
    lap("mirror");
    // One bed of the built-in box (its reference computed once) for the tests at 80x45 with every pixel's reference.
    scene s;
    CHECK(scene_builtin("cornell", &s) == BN_OK);
    rsm_testbed box;
    bool have_box = rsm_testbed_init(&box, &ctx, &s, BOX_BED) == BN_OK;
    CHECK(have_box, "built-in cornell test bed");
    // Measured 0.9 % overall at S = 128 (floor 3.4, walls 0.4, ceiling 0.1, boxes 2.9 %); the shared box 1.5 %
    // (floor 4.2, walls 1.4, ceiling 0.2, boxes 3.8 %). The bounds: about 1.5x the worse of the two.
    if (have_box) test_exhaustive(&box, "built-in cornell", 0.025, (const double[4]){0.065, 0.005, 0.025, 0.06});
    lap("exhaustive");
    if (have_box) test_convergence(&box);
    lap("convergence");
    test_lowres();
    lap("lowres");
    if (have_box) test_flicker(&box);
    lap("flicker");
    if (have_box) test_corners(&box);
    lap("corners");
    if (have_box) rsm_testbed_finish(&box, &ctx);
    scene_free(&s);
    test_clamp();
    test_grazing_thin();
    lap("clamp, grazing, thin");
    test_point_light();
    test_direct_is_raster();
    lap("point light, direct");
    gpu_test_finish(&ctx);
    return check_report();
}
