// Reflective shadow maps (passes/rsm.h) against the path tracer (passes/path.h), issue 6 "Accuracy": on the built-in
// Cornell box and on ../shared/data/cornell/ with the spot of rsm_scene_shared_cornell, at 80x45, region by region
// (floor, ceiling, walls, boxes, and the box tops: box pixels whose normal points up):
//   - D, the path tracer's RSM diagnostic (PATH_MODE_RSM_DIAGNOSTIC: one bounce of the spot, indirect visibility
//     ignored, indirect only): what RSM approximates;
//   - T, the true one-bounce light of the spot: (--bounces 1) - (--bounces 0). The built-in box has no emission and
//     no environment, so the difference is the spot's one bounce exactly; the shared box's emissive quad is switched
//     off here (emission set to 0, its geometry and albedo kept), so that both renders hold the spot's light only.
//     With no jitter, the bounces-0 image (one shadow ray to a point light at every pixel centre) has no noise;
//   - RSM's indirect AOV (r->indirect) at the default settings and with every texel, against both.
// The path images' noise comes from their variance layer (s^2 / n per pixel and channel), checked here against the
// difference of two independent halves of each render (seeds 1 and 2). A relative L1 error measured against a noisy
// reference is biased up by the noise: with L_ref = L + n, E|a - L - n| lies in [|a - L|, |a - L| + E|n|], so the
// true error lies in [measured - floor, measured], floor = sqrt(2/pi) sum sigma / sum L_ref (Gaussian noise). Means
// over a region carry almost no noise: their ratios are what most bounds below rest on.
// With BOUNCE_RSM_PATH_REPORT=1 the program prints the table of docs/rsm.md ("Against the path tracer"): error
// against N (16, 64, 160, 400, 1024, every texel) and the low-resolution factor F (1, 2, 4), per region, against
// both path references, with more samples per pixel, and a map of the visibility factor per pixel (with =map: the
// map only). Nothing more is asserted in that mode.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "gpu_test.h"
#include "passes/path.h"
#include "support/rsm_eval.h"

#define W 80u
#define H 45u
#define NPX ((size_t)W * H)

static gpu_context ctx;

enum { CAT_FLOOR, CAT_CEILING, CAT_WALLS, CAT_BOXES, CAT_TOPS, CAT_ALL, CAT_COUNT };
static const char *const cat_names[CAT_COUNT] = {"floor", "ceiling", "walls", "boxes", "box tops", "all"};
#define CAT_NONE 0xffu

// A radiance image, 3 doubles per pixel, and the variance of each value (NULL: exact).
typedef struct img3 {
    double *L, *var;
} img3;

static void img3_free(img3 *m)
{
    free(m->L);
    free(m->var);
    memset(m, 0, sizeof *m);
}

typedef struct bed {
    scene *s;
    const char *label;
    rt_bvh bvh;
    render_camera cam;
    rsm_receivers rcv;
    gpu_scene gs;
    gpu_environment env;
    uint8_t cat[NPX];     // CAT_FLOOR .. CAT_BOXES, or CAT_NONE: not compared
    uint8_t top[NPX];     // a box pixel with an upward normal
    double to_E[3 * NPX]; // pi / rho per channel (0 where rho = 0): radiance to irradiance
} bed;

static bool bed_init(bed *b, scene *s, const char *label)
{
    memset(b, 0, sizeof *b);
    b->s = s, b->label = label;
    bool ok = rt_bvh_init_scene(&b->bvh, s, NULL) == BN_OK && camera_from_scene(s, -1, W, H, &b->cam) == BN_OK &&
              rsm_receivers_from_camera(s, &b->bvh, &b->cam, &b->rcv) == BN_OK && gpu_scene_create(&ctx, s, &b->gs) == BN_OK &&
              gpu_environment_create(&ctx, NULL, 1.0f, &b->env) == BN_OK;
    CHECK(ok, "%s: test bed", label);
    for (size_t i = 0; i < NPX; i++) {
        b->cat[i] = CAT_NONE;
        int surf = ok ? b->rcv.surface[i] : -1;
        if (surf < 0) continue;
        int reg = rsm_region_of_surface(s, surf);
        if (reg > RSM_REGION_BOXES) continue;
        b->cat[i] = (uint8_t)reg;
        b->top[i] = reg == RSM_REGION_BOXES && b->rcv.normal[3 * i + 1] > 0.9;
        const float *rho = s->materials[s->surfaces[surf].material].base_color;
        for (int c = 0; c < 3; c++) b->to_E[3 * i + c] = rho[c] > 0 ? M_PI / rho[c] : 0;
    }
    return ok;
}

static void bed_finish(bed *b)
{
    if (b->gs.src) gpu_scene_destroy(&ctx, &b->gs);
    gpu_environment_destroy(&ctx, &b->env);
    rsm_receivers_free(&b->rcv);
    rt_bvh_finish(&b->bvh);
}

// Leaves out the pixels where the GPU G-buffer sees another surface than the receivers' ray cast (silhouettes and
// edges), as rsm_compare does: position within 1e-3 of the camera distance, normal within 25 degrees.
static void bed_mask(bed *b, const rsm_frame *f)
{
    for (size_t i = 0; i < NPX; i++) {
        if (b->cat[i] == CAT_NONE) continue;
        const float *p = f->position + 4 * i, *n = f->normal + 4 * i;
        const double *q = b->rcv.position + 3 * i, *rn = b->rcv.normal + 3 * i, *cam = b->rcv.camera;
        double d2 = 0, c2 = 0, dot = 0, nn = 0;
        for (int k = 0; k < 3; k++)
            d2 += (p[k] - q[k]) * (p[k] - q[k]), c2 += (q[k] - cam[k]) * (q[k] - cam[k]), dot += n[k] * rn[k], nn += n[k] * n[k];
        if (p[3] == 0 || f->albedo[4 * i + 3] == 0 || d2 > 1e-6 * c2 || dot < 0.9 * sqrt(nn)) b->cat[i] = CAT_NONE;
    }
}

// ---- the path tracer ---------------------------------------------------------------------------------------------

// One render of spp samples per pixel; NaN, Inf or a negative variance fails.
static bool path_render(bed *b, path_mode mode, int bounces, uint32_t spp, uint64_t seed, img3 *out)
{
    memset(out, 0, sizeof *out);
    path_settings set = {.bounces = bounces, .seed = seed, .mode = mode, .strategy = PATH_STRATEGY_MIS, .env_scale = 1.0f};
    path_tracer pt;
    if (path_tracer_create(&ctx, b->s, NULL, &b->cam, &set, &pt) != BN_OK) {
        CHECK(false, "%s: path_tracer_create", b->label);
        return false;
    }
    image mean = {0};
    float *var = NULL;
    bool ok = path_tracer_add_samples(&ctx, &pt, spp) == BN_OK && path_tracer_read(&ctx, &pt, &mean, &var) == BN_OK;
    path_tracer_destroy(&ctx, &pt);
    CHECK(ok, "%s: path tracing", b->label);
    if (ok) {
        out->L = bn_xmalloc(3 * NPX * sizeof(double));
        out->var = bn_xmalloc(3 * NPX * sizeof(double));
        uint32_t bad = 0;
        for (size_t i = 0; i < NPX; i++)
            for (int c = 0; c < 3; c++) {
                out->L[3 * i + c] = mean.px[4 * i + c], out->var[3 * i + c] = var[3 * i + c];
                bad += !isfinite(mean.px[4 * i + c]) || !isfinite(var[3 * i + c]) || var[3 * i + c] < 0;
            }
        CHECK(bad == 0, "%s: %u non-finite values or negative variances (mode %d, bounces %d)", b->label, bad, (int)mode, bounces);
    }
    image_free(&mean);
    free(var);
    return ok;
}

// A render as the mean of two independent halves (seeds 1 and 2), with the variance layer's sum (v1 + v2) / 4. The
// halves test the layer: over the compared pixels, sum (A - B)^2 / sum (vA + vB) has expectation 1.
static bool path_halves(bed *b, path_mode mode, int bounces, uint32_t spp, img3 *out, double *var_check)
{
    img3 h[2];
    bool ok = path_render(b, mode, bounces, spp / 2, 1, &h[0]);
    ok = path_render(b, mode, bounces, spp / 2, 2, &h[1]) && ok;
    memset(out, 0, sizeof *out);
    if (ok) {
        out->L = bn_xmalloc(3 * NPX * sizeof(double));
        out->var = bn_xmalloc(3 * NPX * sizeof(double));
        double sq = 0, v = 0;
        for (size_t k = 0; k < 3 * NPX; k++) {
            out->L[k] = 0.5 * (h[0].L[k] + h[1].L[k]);
            out->var[k] = 0.25 * (h[0].var[k] + h[1].var[k]);
            if (b->cat[k / 3] == CAT_NONE) continue;
            double d = h[0].L[k] - h[1].L[k];
            sq += d * d, v += h[0].var[k] + h[1].var[k];
        }
        *var_check = v > 0 ? sq / v : NAN;
    }
    img3_free(&h[0]), img3_free(&h[1]);
    return ok;
}

// ---- RSM ---------------------------------------------------------------------------------------------------------

// RSM's indirect radiance (the AOV) with S texels per side, N samples (0 = every texel) and low-resolution factor F;
// r_max 0.7, the fixed pattern and no filter: the settings the bounds below were measured with (2026-12-14; the
// defaults until 2026-12-24). The first frame also makes the pixel mask.
static bool rsm_render(bed *b, uint32_t S, uint32_t N, uint32_t F, bool make_mask, img3 *out, double *recomputed)
{
    memset(out, 0, sizeof *out);
    rsm_settings rs = {.width = W, .height = H, .rsm_size = S, .samples = N, .r_max = 0.7f, .indirect_scale = 1,
                       .lowres = F, .store_indirect = true, .pattern = RSM_PATTERN_FIXED, .filter = RSM_FILTER_NONE, .direct = {.shadow_size = 256, .pcf_radius = 1}};
    rsm_renderer r;
    if (rsm_create(&ctx, &b->gs, &rs, &r) != BN_OK) {
        CHECK(false, "%s: rsm_create", b->label);
        return false;
    }
    rsm_frame f;
    bool ok = rsm_frame_render(&ctx, &r, &b->gs, &b->env, &b->cam, &f) == BN_OK;
    rsm_destroy(&ctx, &r);
    CHECK(ok, "%s: RSM frame", b->label);
    if (!ok) return false;
    uint32_t bad = rsm_frame_nonfinite(&f);
    CHECK(bad == 0, "%s: RSM S %u N %u F %u: %u non-finite values", b->label, S, N, F, bad);
    if (make_mask) bed_mask(b, &f);
    out->L = bn_xmalloc(3 * NPX * sizeof(double));
    for (size_t i = 0; i < NPX; i++)
        for (int c = 0; c < 3; c++) out->L[3 * i + c] = f.indirect[4 * i + c];
    if (recomputed) *recomputed = f.recomputed_fraction;
    rsm_frame_free(&f);
    return true;
}

// An RSM frame with settings rs (width, height, store_indirect set here), its indirect layer into *out.
static bool rsm_render_with(bed *b, rsm_settings rs, img3 *out)
{
    memset(out, 0, sizeof *out);
    rs.width = W, rs.height = H, rs.store_indirect = true, rs.indirect_scale = 1;
    rs.direct = (raster_settings){.shadow_size = 256, .pcf_radius = 1};
    rsm_renderer r;
    if (rsm_create(&ctx, &b->gs, &rs, &r) != BN_OK) {
        CHECK(false, "%s: rsm_create", b->label);
        return false;
    }
    rsm_frame f;
    bool ok = rsm_frame_render(&ctx, &r, &b->gs, &b->env, &b->cam, &f) == BN_OK;
    rsm_destroy(&ctx, &r);
    CHECK(ok, "%s: RSM frame", b->label);
    if (!ok) return false;
    CHECK(rsm_frame_nonfinite(&f) == 0, "%s: non-finite values", b->label);
    out->L = bn_xmalloc(3 * NPX * sizeof(double));
    for (size_t i = 0; i < NPX; i++)
        for (int c = 0; c < 3; c++) out->L[3 * i + c] = f.indirect[4 * i + c];
    rsm_frame_free(&f);
    return true;
}

// ---- comparisons -------------------------------------------------------------------------------------------------

typedef struct cmp {
    double l1[CAT_COUNT];     // sum |a - ref| / sum ref over pixels and channels
    double floor[CAT_COUNT];  // the noise's share of l1: sqrt(2/pi) sum sqrt(var_a + var_ref) / sum ref
    double ratio[CAT_COUNT];  // sum a / sum ref
    double sigma[CAT_COUNT];  // standard deviation of the ratio (from the variance layers)
    // Relative RMS error with the noise removed: E (a - ref)^2 = (a - L)^2 + var, so
    // sqrt(max(0, sum (a - ref)^2 - sum var) / n) / mean ref is the noise-free RMS error (unbiased inside the root);
    // and the noise's own relative RMS, sqrt(sum var / n) / mean ref.
    double rms[CAT_COUNT], rms_noise[CAT_COUNT];
    uint32_t px[CAT_COUNT];
} cmp;

// a against ref over the compared pixels; with `irradiance`, values are first turned into irradiance (pi L / rho),
// channels with rho = 0 left out: region sums then weigh pixels as the reference's visibility factors do
// (bench/suite_rsm.c, rsm.visibility: sums of E over the region's receivers and channels).
static void compare(const bed *b, const img3 *a, const img3 *ref, bool irradiance, cmp *out)
{
    double abs_[CAT_COUNT] = {0}, sa[CAT_COUNT] = {0}, sr[CAT_COUNT] = {0}, sd[CAT_COUNT] = {0}, va[CAT_COUNT] = {0},
           vr[CAT_COUNT] = {0}, sq[CAT_COUNT] = {0}, cnt[CAT_COUNT] = {0};
    memset(out, 0, sizeof *out);
    for (size_t i = 0; i < NPX; i++) {
        if (b->cat[i] == CAT_NONE) continue;
        int cats[3] = {b->cat[i], CAT_ALL, b->top[i] ? CAT_TOPS : -1};
        for (int k = 0; k < 3; k++)
            if (cats[k] >= 0) out->px[cats[k]]++;
        for (int c = 0; c < 3; c++) {
            size_t j = 3 * i + c;
            double w = irradiance ? b->to_E[j] : 1.0;
            if (w == 0) continue;
            double x = w * a->L[j], y = w * ref->L[j], vx = a->var ? w * w * a->var[j] : 0, vy = ref->var ? w * w * ref->var[j] : 0;
            for (int k = 0; k < 3; k++) {
                int C = cats[k];
                if (C < 0) continue;
                abs_[C] += fabs(x - y), sa[C] += x, sr[C] += y, sd[C] += sqrt(vx + vy), va[C] += vx, vr[C] += vy;
                sq[C] += (x - y) * (x - y), cnt[C]++;
            }
        }
    }
    for (int C = 0; C < CAT_COUNT; C++) {
        if (sr[C] <= 0) continue;
        out->l1[C] = abs_[C] / sr[C];
        out->floor[C] = sqrt(2 / M_PI) * sd[C] / sr[C];
        out->ratio[C] = sa[C] / sr[C];
        out->sigma[C] = out->ratio[C] * sqrt((sa[C] > 0 ? va[C] / (sa[C] * sa[C]) : 0) + vr[C] / (sr[C] * sr[C]));
        double mean = sr[C] / cnt[C];
        out->rms[C] = sqrt(fmax(0, sq[C] - va[C] - vr[C]) / cnt[C]) / mean;
        out->rms_noise[C] = sqrt((va[C] + vr[C]) / cnt[C]) / mean;
    }
}

static void print_cmp(const char *what, const cmp *e, bool with_floor)
{
    printf("  %-40s", what);
    for (int C = 0; C < CAT_COUNT; C++)
        if (e->px[C]) {
            printf("\n    %-9s L1 %5.1f%%", cat_names[C], 100 * e->l1[C]);
            if (with_floor) printf(" (noise %4.1f%%), RMS noise removed %5.1f%% (noise %4.1f%%)", 100 * e->floor[C], 100 * e->rms[C], 100 * e->rms_noise[C]);
            printf(", ratio %.3f +- %.3f (%4u px)", e->ratio[C], e->sigma[C], e->px[C]);
        }
    printf("\n");
}

// ---- the scenes ----------------------------------------------------------------------------------------------------

// The reference's visibility factors (docs/rsm.md "Visibility": the CPU one-bounce reference with the indirect segment's
// visibility tested over the one without, 80x45, 6 cm cells): floor, ceiling, walls, boxes.
typedef struct expect {
    double visibility[4], tol[4];
} expect;

typedef struct spp_plan {
    uint32_t diag, one; // samples per pixel of D and of the bounces-1 render (each as two halves)
} spp_plan;

// T = (bounces 1) - (bounces 0): the variance is the bounces-1 render's (the bounces-0 one has none: checked).
static bool true_one_bounce(bed *b, uint32_t spp, img3 *T, double *var_check)
{
    img3 b0;
    bool ok = path_halves(b, PATH_MODE_FULL, 1, spp, T, var_check);
    if (!path_render(b, PATH_MODE_FULL, 0, 2, 3, &b0)) ok = false;
    if (ok) {
        double vmax = 0;
        for (size_t k = 0; k < 3 * NPX; k++) T->L[k] -= b0.L[k], vmax = fmax(vmax, b0.var[k]);
        CHECK(vmax == 0, "%s: the bounces-0 image should be noise-free (pixel centres, one point light): variance %g", b->label, vmax);
    }
    img3_free(&b0);
    return ok;
}

// The CPU one-bounce reference (rsm_reference.h, 6 cm cells as for docs/rsm.md's visibility factors) at every
// receiver, as radiance rho / pi E: visibility ignored (what D estimates) or tested (what T estimates).
static bool cpu_reference(bed *b, bool visibility, img3 *out, double *secs)
{
    double t0 = time_now_s();
    memset(out, 0, sizeof *out);
    rsm_reference ref;
    if (rsm_reference_init(&ref, &(rsm_reference_desc){.scene = b->s, .bvh = &b->bvh, .cell_m = 0.06, .visibility = visibility}) != BN_OK)
        return false;
    out->L = bn_xmalloc(3 * NPX * sizeof(double));
    bool ok = rsm_reference_image(&ref, &b->rcv, out->L) == BN_OK;
    rsm_reference_finish(&ref);
    for (size_t k = 0; k < 3 * NPX; k++) out->L[k] = b->to_E[k] > 0 ? out->L[k] / b->to_E[k] : 0; // rho / pi E
    *secs = time_now_s() - t0;
    return ok;
}

// The visibility factor pixel by pixel, from the noise-free CPU references: E with visibility / E without, one
// character per pixel: '0' .. '9' for 0-10 % .. 90-100 %, '#' for 100 %, '.' not compared.
static void print_visibility_map(const bed *b, const img3 *R0, const img3 *R1)
{
    printf("%s: visibility per pixel (CPU reference with / without, irradiance summed over channels; 0 = under 10 %%)\n", b->label);
    for (uint32_t y = 0; y < H; y++) {
        for (uint32_t x = 0; x < W; x++) {
            size_t i = (size_t)y * W + x;
            double e0 = 0, e1 = 0;
            for (int c = 0; c < 3; c++)
                if (b->to_E[3 * i + c] > 0) e0 += b->to_E[3 * i + c] * R0->L[3 * i + c], e1 += b->to_E[3 * i + c] * R1->L[3 * i + c];
            int v = e0 > 0 ? (int)floor(10 * e1 / e0) : -1;
            putchar(b->cat[i] == CAT_NONE || v < 0 ? '.' : v >= 10 ? '#' : (char)('0' + v));
        }
        putchar('\n');
    }
}

static void report_table(bed *b, const img3 *D, const img3 *T)
{
    static const uint32_t Ns[] = {16, 64, 160, 400, 1024, 0};
    static const uint32_t Fs[] = {1, 2, 4};
    printf("\n%s, RSM S = 256, r_max %.2f, fixed pattern; relative L1 error (mean ratio RSM / path) per region\n", b->label, 0.7);
    for (int ref = 0; ref < 2; ref++) {
        printf("against %s:\n| N | F | recomputed |", ref ? "T (path --bounces 1 - --bounces 0)" : "D (path --diagnostic rsm)");
        for (int C = 0; C < CAT_COUNT; C++) printf(" %s |", cat_names[C]);
        printf("\n");
        for (size_t n = 0; n < sizeof Ns / sizeof *Ns; n++)
            for (size_t f = 0; f < sizeof Fs / sizeof *Fs; f++) {
                img3 R;
                double rec = NAN;
                if (!rsm_render(b, 256, Ns[n], Fs[f], false, &R, &rec)) continue;
                cmp e;
                compare(b, &R, ref ? T : D, false, &e);
                if (Ns[n]) printf("| %u | %u | %.2f %% |", Ns[n], Fs[f], 100 * rec);
                else printf("| all | %u | %.2f %% |", Fs[f], 100 * rec);
                for (int C = 0; C < CAT_COUNT; C++) printf(" %.1f %% (x%.2f) |", 100 * e.l1[C], e.ratio[C]);
                printf("\n");
                img3_free(&R);
            }
    }
}

// (e) --visibility (docs/rsm.md "Indirect visibility"): RSM with the march against T, next to RSM without it, every
// texel (S = 96, F = 1: S^2 (K + 1) < 65536, llvmpipe's loop limit, rsm_gather.comp) and at the defaults; and the march against the CPU reference with visibility (R1).
static void check_visibility(bed *b, const img3 *T, const img3 *R1)
{
    typedef struct vcase {
        const char *name;
        uint32_t vis, samples, size, lowres;
    } vcase;
    static const vcase cases[] = {
        {"none, every texel S 96 F 1", RSM_VISIBILITY_NONE, 0, 96, 1},
        {"both, every texel S 96 F 1", RSM_VISIBILITY_BOTH, 0, 96, 1},
        {"rsm, every texel S 96 F 1", RSM_VISIBILITY_RSM, 0, 96, 1},
        {"screen, every texel S 96 F 1", RSM_VISIBILITY_SCREEN, 0, 96, 1},
        {"none, defaults", RSM_VISIBILITY_NONE, RSM_DEFAULT_SAMPLES, 0, 0},
        {"both, defaults", RSM_VISIBILITY_BOTH, RSM_DEFAULT_SAMPLES, 0, 0},
    };
    // BOUNCE_RSM_VIS_STEPS / BOUNCE_RSM_VIS_BIAS: measure another K or kb (docs/rsm.md's table); the bounds below
    // are for the defaults.
    const char *ks = getenv("BOUNCE_RSM_VIS_STEPS"), *kb = getenv("BOUNCE_RSM_VIS_BIAS");
    cmp got[sizeof cases / sizeof cases[0]];
    memset(got, 0, sizeof got);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        rsm_settings rs = {.samples = cases[c].samples, .rsm_size = cases[c].size, .lowres = cases[c].lowres, .visibility = cases[c].vis,
                           .vis_steps = ks ? (uint32_t)atoi(ks) : 0, .vis_bias = kb ? (float)atof(kb) : 0};
        if (!cases[c].samples) rs.filter = RSM_FILTER_NONE;
        img3 R;
        double t0 = time_now_s();
        if (!rsm_render_with(b, rs, &R)) continue;
        double dt = time_now_s() - t0;
        cmp e, er;
        compare(b, &R, T, false, &e);
        compare(b, &R, R1, false, &er);
        printf("  visibility %-32s (%.1f s) vs T:", cases[c].name, dt);
        for (int C = 0; C < CAT_COUNT; C++)
            if (e.px[C]) printf(" %s x%.3f +- %.3f (L1 %.1f%%)", cat_names[C], e.ratio[C], e.sigma[C], 100 * e.l1[C]);
        printf("\n      vs CPU reference with visibility:");
        for (int C = 0; C < CAT_COUNT; C++)
            if (er.px[C]) printf(" %s x%.3f (L1 %.1f%%)", cat_names[C], er.ratio[C], 100 * er.l1[C]);
        printf("\n");
        got[c] = e;
        if (c == 1)
            for (int C = 0; C < 4; C++)
                CHECK(fabs(er.ratio[C] - 1) <= 0.10, "%s %s: --visibility both (every texel) / CPU reference with visibility = %.3f",
                      b->label, cat_names[C], er.ratio[C]);
        img3_free(&R);
    }
    if (ks || kb) return;
    // The target, every region within 10 % of the true one bounce, for the march with every texel (T's noise:
    // 3 sigma of the ratio on top), where without the march the floor is x1.32 .. 1.34 and the walls x1.18 .. 1.20.
    // At the defaults the march must not take a region further from T than the plain gather is (3 sigma), and the
    // regions where visibility matters (the floor and the walls, reference visibility 0.72 .. 0.83) must meet the
    // target there too; the ceiling at the defaults does not (x1.15 .. 1.23 without the march: the sampling's own
    // bias at 80x45, docs/rsm.md), nor do the box tops (x0.63: 12-19 pixels and the pattern).
    for (int C = 0; C < 4; C++) {
        const cmp *all = &got[1], *none = &got[4], *def = &got[5];
        CHECK(fabs(all->ratio[C] - 1) <= 0.10 + 3 * all->sigma[C], "%s %s: --visibility both (every texel) / T = %.3f +- %.3f", b->label,
              cat_names[C], all->ratio[C], all->sigma[C]);
        CHECK(fabs(def->ratio[C] - 1) <= fabs(none->ratio[C] - 1) + 3 * def->sigma[C],
              "%s %s: --visibility both at the defaults / T = %.3f, without %.3f", b->label, cat_names[C], def->ratio[C], none->ratio[C]);
        if (C == CAT_FLOOR || C == CAT_WALLS)
            CHECK(fabs(def->ratio[C] - 1) <= 0.10 + 3 * def->sigma[C], "%s %s: --visibility both at the defaults / T = %.3f +- %.3f",
                  b->label, cat_names[C], def->ratio[C], def->sigma[C]);
    }
}

// The comparisons run_scene checks, printed (the numbers docs/rsm.md quotes).
static void print_cmps(const cmp *allD, const cmp *all4D, double rec_def, const cmp *defD, const cmp *allT, const cmp *defT,
                       const cmp *vis, const cmp *vis_ref, const cmp *DR0, const cmp *TR1, const expect *ex)
{
    print_cmp("RSM every texel, F 1 vs D:", allD, true);
    print_cmp("RSM every texel, F 4 vs D:", all4D, true);
    printf("  (defaults: recomputed %.2f %%)\n", 100 * rec_def);
    print_cmp("RSM, 2026-12-14 defaults (N 160, F 4) vs D:", defD, true);
    print_cmp("RSM every texel, F 1 vs T:", allT, true);
    print_cmp("RSM defaults vs T:", defT, true);
    printf("  visibility T / D (irradiance sums):");
    for (int C = 0; C < CAT_COUNT; C++)
        if (vis->px[C]) printf(" %s %.3f +- %.3f", cat_names[C], vis->ratio[C], vis->sigma[C]);
    printf("\n  the same for the CPU reference:     ");
    for (int C = 0; C < CAT_COUNT; C++)
        if (vis->px[C]) printf(" %s %.3f", cat_names[C], vis_ref->ratio[C]);
    printf("\n  (docs/rsm.md, over every channel:    ");
    for (int C = 0; C < 4; C++) printf(" %s %.3f", cat_names[C], ex->visibility[C]);
    printf(")\n  D / CPU reference without visibility:");
    for (int C = 0; C < CAT_COUNT; C++)
        if (DR0->px[C]) printf(" %s %.3f +- %.3f", cat_names[C], DR0->ratio[C], DR0->sigma[C]);
    printf("\n  T / CPU reference with visibility:   ");
    for (int C = 0; C < CAT_COUNT; C++)
        if (TR1->px[C]) printf(" %s %.3f +- %.3f", cat_names[C], TR1->ratio[C], TR1->sigma[C]);
    printf("\n");
}

static void run_scene(scene *s, const char *label, const expect *ex, spp_plan spp, bool report)
{
    double t0 = time_now_s();
    static bed b; // 125 KiB: not on the stack
    if (!bed_init(&b, s, label)) {
        bed_finish(&b);
        return;
    }
    printf("%s (%ux%u):\n", label, W, H);
    img3 Rdef, Rall, Rall4, D, T, R0 = {0}, R1 = {0};
    double rec_def = NAN, vcD = NAN, vcT = NAN, s0 = 0, s1 = 0;
    bool ok = rsm_render(&b, RSM_DEFAULT_SIZE, 160, RSM_DEFAULT_LOWRES, true, &Rdef, &rec_def); // the defaults of 2026-12-14
    ok = rsm_render(&b, RSM_DEFAULT_SIZE, 0, 1, false, &Rall, NULL) && ok;
    ok = rsm_render(&b, RSM_DEFAULT_SIZE, 0, 4, false, &Rall4, NULL) && ok;
    double t_rsm = time_now_s();
    ok = path_halves(&b, PATH_MODE_RSM_DIAGNOSTIC, 1, spp.diag, &D, &vcD) && ok;
    double t_diag = time_now_s();
    ok = true_one_bounce(&b, spp.one, &T, &vcT) && ok;
    double t_one = time_now_s();
    printf("  RSM frames %.1f s, D %u spp %.1f s, T %u spp %.1f s\n", t_rsm - t0, spp.diag, t_diag - t_rsm, spp.one, t_one - t_diag);
    ok = cpu_reference(&b, false, &R0, &s0) && ok;
    ok = cpu_reference(&b, true, &R1, &s1) && ok;
    CHECK(ok, "%s: renders and references", label);
    printf("  CPU reference %.1f s without visibility, %.1f s with\n", s0, s1);
    if (!ok) goto done;
    uint32_t compared = 0;
    for (size_t i = 0; i < NPX; i++) compared += b.cat[i] != CAT_NONE;
    printf("  %u pixels compared; variance layer check, observed / reported squared difference of the halves: D %.3f, T %.3f\n",
           compared, vcD, vcT);
    CHECK(compared > 2000, "%s: %u pixels compared", label, compared);
    // The variance layer, against the two halves' difference: expectation 1, and over ~7,500 pixel channels its
    // spread is a few % for Gaussian noise; D's per-sample distribution is heavy-tailed (the 1/d^2 kernel near
    // contacts), so the reported variance is itself noisy there. test_path.c measured 0.86 .. 0.99 on its cases.
    CHECK(vcD > 0.7 && vcD < 1.3, "%s: D's variance layer: observed/reported %g", label, vcD);
    CHECK(vcT > 0.7 && vcT < 1.3, "%s: T's variance layer: observed/reported %g", label, vcT);

    cmp allD, allT, all4D, defD, defT, vis, vis_ref, DR0, TR1;
    compare(&b, &D, &R0, true, &DR0);
    compare(&b, &T, &R1, true, &TR1);
    compare(&b, &R1, &R0, true, &vis_ref);
    compare(&b, &Rall, &D, false, &allD);
    compare(&b, &Rall4, &D, false, &all4D);
    compare(&b, &Rdef, &D, false, &defD);
    compare(&b, &Rall, &T, false, &allT);
    compare(&b, &Rdef, &T, false, &defT);
    compare(&b, &T, &D, true, &vis);
    print_cmps(&allD, &all4D, rec_def, &defD, &allT, &defT, &vis, &vis_ref, &DR0, &TR1, ex);

    // (a) RSM with every texel (S = 256, F = 1) against D: the two compute the same quantity, so what separates them
    // is RSM's discretisation (docs/rsm.md, "The map's own error": 1-4 %, means x0.96 .. x0.97 on the floor and the
    // boxes against the CPU reference; test_rsm.c bounds its L1 error by 6.5 / 0.5 / 2.5 / 6 % on floor / ceiling /
    // walls / boxes) plus D's noise. Means: within 4 % + 3 sigma (measured: built-in 1.026 +- 0.017, 0.991, 1.005,
    // 0.993; shared 0.992 +- 0.023, 1.013, 0.977 +- 0.015, 1.016). L1: at most that bound plus the noise floor, with
    // 20 % on the floor for its own scatter (measured L1 / floor on the ceiling, where RSM is within 0.1 %: 0.97 .. 1.01).
    static const double map_l1[4] = {0.065, 0.005, 0.025, 0.06};
    for (int C = 0; C < 4; C++) {
        CHECK(fabs(allD.ratio[C] - 1) <= 0.04 + 3 * allD.sigma[C], "%s %s: RSM (every texel) / D = %.3f +- %.3f", label,
              cat_names[C], allD.ratio[C], allD.sigma[C]);
        CHECK(allD.l1[C] <= map_l1[C] + 1.2 * allD.floor[C], "%s %s: RSM (every texel) vs D: L1 %.3f, noise floor %.3f", label,
              cat_names[C], allD.l1[C], allD.floor[C]);
    }
    // F = 4 adds the interpolation, coarse at 80x45 (a 20 x 12 grid; 9 % of the pixels recomputed): the whole image's
    // mean within 5 % (measured 1.022, 1.021).
    CHECK(fabs(all4D.ratio[CAT_ALL] - 1) <= 0.05 + 3 * all4D.sigma[CAT_ALL], "%s: RSM (every texel, F 4) / D = %.3f", label,
          all4D.ratio[CAT_ALL]);
    // (b) The two path references against the independent CPU reference (rsm_reference.h, 6 cm cells: 0.36 % at most
    // from its own 2 cm result, docs/rsm.md), in irradiance sums per region: D against it without visibility, T
    // against it with visibility (rays between each receiver and each cell), within 2 % (the reference's cells, a
    // cell hidden or not as a whole) + 3 sigma of the path noise. Then T / D, the visibility factor as the path
    // tracer sees it, against the reference's, within 3 % + 3 sigma. Measured with 8192 / 4096 spp (report mode):
    // D / ref 0.990, 0.996, 0.996, 0.986 (built-in) and 0.996, 1.005, 0.999, 0.993 (shared); T / ref 0.996, 0.999,
    // 1.002, 1.005 and 0.996, 0.996, 1.002, 1.008; T / D 0.722, 0.933, 0.817, 0.988 against 0.718, 0.931, 0.812,
    // 0.969, and 0.743, 0.886, 0.832, 0.980 against 0.743, 0.892, 0.831, 0.967. The reference's factors are also
    // compared with docs/rsm.md's table, within 0.005, except on the shared box's walls, where the channels with rho = 0
    // (its red and green walls) are left out here and not there (0.831 here, 0.806 there): 0.03. That last comparison
    // is a CHANGE DETECTOR, not an accuracy check: the table's numbers are this reference's own earlier output, held
    // here so that the docs stay true when the reference changes.
    for (int C = 0; C < 4; C++) {
        CHECK(fabs(DR0.ratio[C] - 1) <= 0.02 + 3 * DR0.sigma[C], "%s %s: D / CPU reference = %.3f +- %.3f", label, cat_names[C],
              DR0.ratio[C], DR0.sigma[C]);
        CHECK(fabs(TR1.ratio[C] - 1) <= 0.02 + 3 * TR1.sigma[C], "%s %s: T / CPU reference (visibility) = %.3f +- %.3f", label,
              cat_names[C], TR1.ratio[C], TR1.sigma[C]);
        CHECK(fabs(vis.ratio[C] - vis_ref.ratio[C]) <= 0.03 + 3 * vis.sigma[C], "%s %s: T / D = %.3f +- %.3f, reference %.3f",
              label, cat_names[C], vis.ratio[C], vis.sigma[C], vis_ref.ratio[C]);
        CHECK(fabs(vis_ref.ratio[C] - ex->visibility[C]) <= ex->tol[C],
              "%s %s: change detector: reference visibility %.3f, docs/rsm.md's table %.3f", label,
              cat_names[C], vis_ref.ratio[C], ex->visibility[C]);
    }
    // (c) RSM against the true one-bounce light T. RSM ignores indirect visibility, so it is brighter than T by
    // 1 / visibility, with the visibility factor taken from the independent CPU reference (R1 / R0 above, rays
    // between every receiver and every cell): RSM / T x (R1 / R0) = RSM / D' where D' is the visibility-free light,
    // which (a) and (b) hold to 1 within RSM's map error (4 %) and the reference's cells (2 %). So, per region:
    // |RSM / T x R1 / R0 - 1| <= 0.06 + 3 sigma (T's noise). Where the reference says light is hidden
    // (visibility < 0.9: the floor, and the walls of the built-in box), the excess itself must show: RSM / T
    // > 1 + 3 sigma, the limit the method's docs describe. No bound here comes from an earlier run's output.
    for (int C = 0; C < 4; C++) {
        double predicted = allT.ratio[C] * vis_ref.ratio[C];
        CHECK(fabs(predicted - 1) <= 0.06 + 3 * allT.sigma[C] * vis_ref.ratio[C],
              "%s %s: RSM (every texel) / T = %.3f, x the CPU reference's visibility %.3f = %.3f (expected 1)", label,
              cat_names[C], allT.ratio[C], vis_ref.ratio[C], predicted);
        if (vis_ref.ratio[C] < 0.9)
            CHECK(allT.ratio[C] > 1 + 3 * allT.sigma[C], "%s %s: RSM (every texel) / T = %.3f +- %.3f: the missing visibility"
                  " (reference %.3f) must show", label, cat_names[C], allT.ratio[C], allT.sigma[C], vis_ref.ratio[C]);
    }
    // The boxes see nearly everything (visibility ~0.97): RSM's L1 error against T within its own map error (test_rsm.c)
    // plus the noise floor, as against D in (a).
    CHECK(allT.l1[CAT_BOXES] <= map_l1[CAT_BOXES] + 1.2 * allT.floor[CAT_BOXES], "%s boxes: RSM (every texel) vs T: L1 %.3f, noise floor %.3f",
          label, allT.l1[CAT_BOXES], allT.floor[CAT_BOXES]);
    check_visibility(&b, &T, &R1);
    if (report) print_visibility_map(&b, &R0, &R1);
    if (report && strcmp(getenv("BOUNCE_RSM_PATH_REPORT"), "map")) report_table(&b, &D, &T);

done:
    img3_free(&Rdef), img3_free(&Rall), img3_free(&Rall4), img3_free(&D), img3_free(&T), img3_free(&R0), img3_free(&R1);
    bed_finish(&b);
    printf("[%s: %.1f s]\n", label, time_now_s() - t0);
}

// Two ctest entries (tests/CMakeLists.txt): without arguments the built-in box; with "shared" the shared Cornell box
// from ../shared/data, which exits 77 (ctest's skip) when the data is absent, so a missing box shows as skipped.
int main(int argc, char **argv)
{
    const char *rep = getenv("BOUNCE_RSM_PATH_REPORT"); // "map": the visibility maps only, at the test's spp
    bool report = rep != NULL, table = report && strcmp(rep, "map");
    bool shared_box = test_shared_part(argc, argv);
    const char *shared = shared_box ? test_shared_or_skip("cornell/cornell_box.gltf") : NULL;
    gpu_test_init(&ctx, false);
    spp_plan spp = table ? (spp_plan){8192, 4096} : (spp_plan){1536, 768};
    scene s;
    if (!shared_box) {
        CHECK(scene_builtin("cornell", &s) == BN_OK);
        run_scene(&s, "built-in cornell", &(expect){{0.718, 0.931, 0.812, 0.969}, {0.005, 0.005, 0.005, 0.005}}, spp, report);
        scene_free(&s);
    } else {
        bool loaded = rsm_scene_shared_cornell(shared, &s) == BN_OK;
        CHECK(loaded, "load %s", shared);
        if (!loaded) goto out;
        // Only the spot: the emissive quad (the fixture) keeps its geometry and albedo but emits nothing.
        for (uint32_t m = 0; m < s.material_count; m++) memset(s.materials[m].emissive, 0, sizeof s.materials[m].emissive);
        scene_update_derived(&s);
        run_scene(&s, "shared cornell + spot", &(expect){{0.743, 0.892, 0.806, 0.967}, {0.005, 0.005, 0.03, 0.005}}, spp, report);
        scene_free(&s);
    }
out:
    gpu_test_finish(&ctx);
    return check_report();
}
