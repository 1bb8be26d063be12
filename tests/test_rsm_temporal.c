// Temporal accumulation of the RSM indirect light (passes/rsm_temporal.h, docs/rsm-temporal.md), with validation (and
// synchronization validation) on, on the built-in Cornell box at the defaults (S 64 to keep the exhaustive sum
// affordable):
//  static camera, the full filter every frame: after n frames the accumulated indirect is the mean of the n frames'
//        own indirect layers (the running mean, to rounding), and its relative RMS error against the converged
//        image (every texel, F = 1) falls as averaging rotations predicts: e_n^2 <= b^2 + v / n, with v the
//        per-frame variance over the rotations and b^2 <= e_64^2 the bias the mean keeps (truncation, filter,
//        interpolation);
//  static camera, the filter relaxing with the history (the default): frame 0 is the plain image, and the error
//        stays within the bound the blend of the unfiltered and the filtered frames' biases and noise gives, falls
//        with n and ends below the full filter's;
//  camera move: the pixels the move disoccludes (their previous-frame surface is another one) keep no history (no
//        ghosting): there the result is the frame's own; the surfaces seen before keep theirs; the GPU pass equals
//        the C twin (rsm_temporal_cpu) on that frame, the filter's passes equal theirs (rsm_filter_cpu) and every
//        sample without history gets the full filter (the fresh frame's, bit for bit); a light move drops all
//        history and the filter's relaxation.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "gpu_test.h"
#include "image/image.h"
#include "passes/rsm_temporal.h"
#include "support/rsm_eval.h"
#include "support/rsm_render.h"

static gpu_context ctx;
enum { W = 320, H = 180 };

static rsm_settings defaults(void)
{
    return (rsm_settings){.width = W, .height = H, .rsm_size = 64, .samples = RSM_DEFAULT_SAMPLES, .r_max = RSM_DEFAULT_RMAX,
                          .indirect_scale = 1, .lowres = RSM_DEFAULT_LOWRES, .store_indirect = true,
                          .direct = {.shadow_size = 256, .pcf_radius = 1}};
}

typedef struct run {
    rsm_renderer r;
    rsm_temporal t;
    rsm_filter_history fh; // what the last frame's filter relaxed with (rsm_temporal_frame_begin's)
} run;

// One frame read back: the frame's own indirect (cur.indirect), the accumulated one (acc.indirect, w = frames), and
// the G-buffer (shared by both); hist: the history texels the frame wrote.
typedef struct tframe {
    rsm_frame cur, acc;
    rsm_temporal_texel *hist;
} tframe;

static float *read_image(gpu_image *img)
{
    size_t n = (size_t)img->width * img->height * 4;
    float *out = calloc(n, sizeof *out);
    if (gpu_format_size(img->format) == 16) {
        CHECK(gpu_image_readback(&ctx, img, 0, out, n * sizeof *out) == BN_OK);
    } else {
        uint16_t *h = calloc(n, sizeof *h);
        CHECK(gpu_image_readback(&ctx, img, 0, h, n * sizeof *h) == BN_OK);
        for (size_t k = 0; k < n; k++) out[k] = image_half_to_float(h[k]);
        free(h);
    }
    return out;
}

static rsm_temporal_texel *read_history(run *u, uint32_t which)
{
    rsm_temporal_texel *h = calloc((size_t)W * H, sizeof *h);
    CHECK(gpu_buffer_readback(&ctx, &u->t.history[which], 0, h, (size_t)W * H * sizeof *h) == BN_OK);
    return h;
}

static void tframe_free(tframe *f)
{
    free(f->acc.indirect);
    f->acc.indirect = NULL;
    rsm_frame_free(&f->cur);
    free(f->hist);
}

static bool run_frame(run *u, rsm_testbed *tb, const render_camera *cam, tframe *f)
{
    VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.temporal");
    rsm_frame_begin(&ctx, &u->r, cmd);
    rsm_temporal_frame_begin(&u->t, &u->r);
    u->fh = u->r.filter_history;
    rsm_record(&ctx, cmd, &u->r, &tb->gs, &tb->env, cam);
    rsm_temporal_record(&ctx, cmd, &u->t, &u->r, cam);
    // The history buffers are read back below (the images' readbacks order themselves).
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_WRITE_BIT, VK_PIPELINE_STAGE_2_COPY_BIT,
                       VK_ACCESS_2_TRANSFER_READ_BIT);
    if (gpu_cmd_submit_wait(&ctx, cmd, NULL) != BN_OK) return false;
    rsm_collect(&ctx, &u->r);
    memset(f, 0, sizeof *f);
    f->cur = (rsm_frame){.width = W, .height = H, .indirect = read_image(&u->r.indirect), .position = read_image(&u->r.direct.gb.position),
                         .normal = read_image(&u->r.direct.gb.normal), .albedo = read_image(&u->r.direct.gb.albedo)};
    f->acc = f->cur;
    f->acc.indirect = read_image(&u->t.indirect);
    f->hist = read_history(u, u->t.cur);
    return true;
}

// m0: the filter's relaxation (0 the default, < 0 off); filter: RSM_FILTER_NONE or 0 (the default a-trous).
static bool run_init(run *u, rsm_testbed *tb, uint32_t max_frames, float m0, uint32_t filter)
{
    rsm_settings s = defaults();
    s.filter = filter;
    memset(u, 0, sizeof *u);
    if (rsm_create(&ctx, &tb->gs, &s, &u->r) != BN_OK) return false;
    return rsm_temporal_create(&ctx, &(rsm_temporal_desc){.name = "test.temporal", .width = W, .height = H, .max_frames = max_frames,
                                                          .filter_m0 = m0}, &u->t) == BN_OK;
}

static void run_finish(run *u)
{
    rsm_temporal_destroy(&ctx, &u->t);
    rsm_destroy(&ctx, &u->r);
}

// The pixels rsm_flicker compares (a surface in both, lit material): their indirect channels' mean in c.
static bool covered(const rsm_frame *c, size_t i) { return c->position[4 * i + 3] != 0 && c->albedo[4 * i + 3] != 0; }

// K frames of one setting at a static camera against the converged layer C: en[n] the n-frame mean's error
// (n = 1..K), sd = sqrt(v) the per-frame random error (the spread over the K frames, pooled relative to C's mean as
// rsm_indirect_rel_rms), s the standard deviation of one frame's e^2 over the K frames; checks that the accumulated
// layer is the running mean of the frames' own layers.
enum { K = 64 };
typedef struct stats {
    double en[K + 1], sd, s;
} stats;

static bool accumulate(rsm_testbed *tb, const rsm_frame *C, int k_frames, float m0, uint32_t filter, stats *st)
{
    run u;
    if (!run_init(&u, tb, K, m0, filter)) {
        CHECK(false, "create");
        return false;
    }
    size_t npx = (size_t)W * H;
    double *s1 = calloc(npx * 3, sizeof(double)), *s2 = calloc(npx * 3, sizeof(double)), e1[K], worst_mean = 0;
    memset(st, 0, sizeof *st);
    int k = 0;
    for (; k < k_frames; k++) {
        tframe f;
        if (!run_frame(&u, tb, &tb->cam, &f)) break;
        e1[k] = rsm_indirect_rel_rms(&f.cur, C);
        st->en[k + 1] = rsm_indirect_rel_rms(&f.acc, C);
        double dd = 0, mm = 0;
        size_t cnt = 0;
        for (size_t i = 0; i < npx * 3; i++) {
            double v = f.cur.indirect[4 * (i / 3) + i % 3];
            s1[i] += v, s2[i] += v * v;
            if (!covered(C, i / 3)) continue;
            double d = f.acc.indirect[4 * (i / 3) + i % 3] - s1[i] / (k + 1);
            dd += d * d, mm += s1[i] / (k + 1), cnt++;
        }
        // The running mean (no cap below K) in float: n roundings of 2^-24, and the reprojection onto the pixel's own
        // centre, off by the float rounding of the projection (~1e-5 pixel), which leaks that much of a neighbour.
        worst_mean = fmax(worst_mean, cnt ? sqrt(dd / cnt) / (mm / cnt) : 1);
        tframe_free(&f);
    }
    double var = 0, mean = 0, m1 = 0, m2 = 0;
    size_t cnt = 0;
    for (size_t i = 0; i < npx * 3; i++) {
        if (!covered(C, i / 3)) continue;
        double m = s1[i] / k;
        var += fmax(0, s2[i] / k - m * m) * k / (k - 1), mean += C->indirect[4 * (i / 3) + i % 3], cnt++;
    }
    st->sd = sqrt(var / cnt) / (mean / cnt);
    for (int j = 0; j < k; j++) m1 += e1[j] * e1[j], m2 += e1[j] * e1[j] * e1[j] * e1[j];
    st->s = sqrt(fmax(0, m2 / k - (m1 / k) * (m1 / k)) * k / (k - 1));
    CHECK(k == k_frames && worst_mean <= 1e-4, "%d frames, accumulated vs the frames' mean %g", k, worst_mean);
    printf("  %d frames (m0 %g, filter %s): one frame's random error sqrt(v) %.4f, e^2 spread s %.2e, accumulated = the frames' mean "
           "to %.1e; error after 1, 4, 16, %d frames: %.4f %.4f %.4f %.4f\n", k, u.t.desc.filter_m0, filter == RSM_FILTER_NONE ? "none" : "a-trous",
           st->sd, st->s, worst_mean, k_frames, st->en[1], st->en[4], st->en[16], st->en[k_frames]);
    free(s1), free(s2);
    run_finish(&u);
    return k == k_frames;
}

// (a) Static camera, the full filter every frame (the relaxation off): the error falls as the rotations' average.
// Under independent rotations E[e_n^2] = b^2 + v/n (b the mean's bias, v the per-pixel variance of one frame,
// both relative to the converged image's mean, pooled as rsm_indirect_rel_rms); the R2 rotations are stratified,
// which only lowers the random part. b^2 <= e_K^2 (the K-frame mean's error, its residual noise included). The
// tolerance: the pooled e^2 of one frame fluctuates from frame to frame with the standard deviation s measured
// over the K frames, and the noise term of an n-frame mean is 1/n of a frame's, so 3 s / n.
// (d) The relaxation (the default): frame j (j frames of history) is R_j = U_j + w_j (A_j - U_j), w_j = m0/(m0 + j),
// with U the unfiltered and A the filtered frame of the same rotation (the blend acts on the low-resolution samples;
// the upsampling is linear in them). The n-frame mean's expectation is mu_U + wbar_n (mu_A - mu_U), wbar_n the mean
// of w_0..w_{n-1}, so its bias is at most (1 - wbar_n) b_U + wbar_n b_A (triangle inequality, b_X <= e_K of X's
// K-frame mean), and its variance at most (1/n^2) sum_j ((1 - w_j) sd_U + w_j sd_A)^2 (Cauchy-Schwarz on the
// covariance of U and A). Tolerance 3 s / n with s the larger frame spread. Frame 0 has no history: it is the plain
// image (the same error to the bit), and the accumulated error must fall with n and end below the full filter's.
static void test_static(rsm_testbed *tb)
{
    rsm_settings conv = defaults();
    conv.samples = 0, conv.lowres = 1;
    rsm_frame C;
    if (!rsm_test_render(&ctx, tb, &conv, &C)) return;
    enum { KU = 32, KR = 32 };
    stats A, U, R;
    printf("static camera (%dx%d, S 64):\n", W, H);
    bool ok = accumulate(tb, &C, K, -1, 0, &A) && accumulate(tb, &C, KU, -1, RSM_FILTER_NONE, &U) && accumulate(tb, &C, KR, 0, 0, &R);
    if (!ok) {
        rsm_frame_free(&C);
        return;
    }
    double bA = A.en[K], bU = U.en[KU], v = A.sd * A.sd;
    printf("full filter: bias bound %.4f (the %d-frame mean's error), per-frame random error %.4f\n", bA, K, A.sd);
    for (int n = 1; n <= 16; n *= 4) {
        double pred = bA * bA + v / n, tol = 3 * A.s / n;
        printf("  %2d frames: error %.4f (expected <= sqrt(%.5f + %.5f / %d) = %.4f, tolerance %.2e on e^2)\n", n, A.en[n], bA * bA, v, n,
               sqrt(pred), tol);
        CHECK(A.en[n] * A.en[n] <= pred + tol, "%d frames: e^2 %g > %g", n, A.en[n] * A.en[n], pred + tol);
    }
    CHECK(A.en[16] < A.en[4] && A.en[4] < A.en[1], "the error must fall: %g %g %g", A.en[1], A.en[4], A.en[16]);
    float m0 = RSM_TEMPORAL_DEFAULT_M0;
    printf("relaxed (m0 %g): unfiltered bias bound %.4f (its %d-frame mean), random error %.4f\n", m0, bU, KU, U.sd);
    double wsum = 0, vsum = 0, s = fmax(A.s, U.s);
    for (int n = 1; n <= KR; n++) {
        double w = m0 / (m0 + (n - 1)), sd = (1 - w) * U.sd + w * A.sd;
        wsum += w, vsum += sd * sd;
        if (n != 1 && n != 4 && n != 16 && n != KR) continue;
        double wbar = wsum / n, b = (1 - wbar) * bU + wbar * bA, pred = b * b + vsum / ((double)n * n), tol = 3 * s / n;
        printf("  %2d frames: error %.4f, full filter %.4f (expected <= sqrt(%.5f + %.5f) = %.4f, wbar %.3f, tolerance %.2e on e^2)\n", n,
               R.en[n], A.en[n], b * b, vsum / ((double)n * n), sqrt(pred), wbar, tol);
        CHECK(R.en[n] * R.en[n] <= pred + tol, "relaxed, %d frames: e^2 %g > %g", n, R.en[n] * R.en[n], pred + tol);
    }
    CHECK(R.en[1] == A.en[1], "frame 0 must be the plain image: %.17g vs %.17g", R.en[1], A.en[1]);
    CHECK(R.en[KR] < R.en[16] && R.en[16] < R.en[4] && R.en[4] < R.en[1], "relaxed: the error must fall: %g %g %g %g", R.en[1], R.en[4],
          R.en[16], R.en[KR]);
    CHECK(R.en[16] < A.en[16] && R.en[KR] < A.en[KR], "relaxed must beat the full filter: %g/%g, %g/%g", R.en[16], A.en[16], R.en[KR], A.en[KR]);
    rsm_frame_free(&C);
}

// Is pixel i of frame `now` disoccluded? Its surface point x seen from the previous camera `prev` lands among four
// pixels of the previous G-buffer `pos0`; disoccluded when none of them (inside the image) shows x's surface: each is
// the background or lies more than 10 footprints off x's plane (the pass's tolerance is 1). Returns -1 for the
// ambiguous pixels in between (some taps near, some far: edges), 1 disoccluded, 0 seen before.
static int disoccluded(const render_camera *prev, const float *pos0, const rsm_frame *now, size_t i)
{
    const float *x = &now->position[4 * i], *g = &now->normal[4 * i];
    float len = sqrtf(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]), n[3] = {g[0] / len, g[1] / len, g[2] / len};
    const float *m = prev->view_proj.m;
    float c[4];
    for (int r = 0; r < 4; r++) c[r] = m[r] * x[0] + m[4 + r] * x[1] + m[8 + r] * x[2] + m[12 + r];
    if (c[3] <= 0) return 1;
    float px = (c[0] / c[3] * 0.5f + 0.5f) * W - 0.5f, py = (c[1] / c[3] * 0.5f + 0.5f) * H - 0.5f;
    float d = sqrtf((x[0] - prev->position.x) * (x[0] - prev->position.x) + (x[1] - prev->position.y) * (x[1] - prev->position.y) +
                    (x[2] - prev->position.z) * (x[2] - prev->position.z));
    float fp = 2.0f * tanf(0.5f * prev->yfov) / H * d;
    int near = 0, far = 0;
    for (int k = 0; k < 4; k++) {
        int qx = (int)floorf(px) + (k & 1), qy = (int)floorf(py) + (k >> 1);
        if (qx < 0 || qy < 0 || qx >= W || qy >= H) continue;
        const float *q = &pos0[4 * ((size_t)qy * W + qx)];
        float e = fabsf(n[0] * (q[0] - x[0]) + n[1] * (q[1] - x[1]) + n[2] * (q[2] - x[2]));
        if (q[3] == 0 || e > 10 * fp) far++;
        else if (e < 0.5f * fp) near++;
        else return -1;
    }
    return near == 0 ? 1 : far == 0 ? 0 : -1;
}

// (c) GPU = C twin on one frame: every pixel's new history texel from the read-back inputs. Tolerance: the twin
// repeats the shader's float operations in order; the device may fuse multiply-adds and its normalize and division
// may differ by a few ulp, so the colours agree to 1e-5 of the frame's largest value; a kept tap whose plane distance
// lies within rounding of the tolerance may flip, so up to 0.1 % of the pixels may differ in their frame count.
static void check_twin(const rsm_temporal_push *p, const rsm_temporal_texel *hist_in, const tframe *f)
{
    double worst = 0, emax = 0;
    uint32_t flips = 0, kept = 0, n = W * H;
    for (uint32_t y = 0; y < H; y++)
        for (uint32_t x = 0; x < W; x++) {
            rsm_temporal_texel t;
            rsm_temporal_cpu(p, hist_in, f->cur.indirect, f->cur.position, f->cur.normal, x, y, &t);
            const rsm_temporal_texel *g = &f->hist[y * W + x];
            if (fabsf(t.indirect.w - g->indirect.w) > 1e-4f) {
                flips++;
                continue;
            }
            kept += t.indirect.w > 1;
            for (int c = 0; c < 3; c++) {
                worst = fmax(worst, fabs((&t.indirect.x)[c] - (&g->indirect.x)[c]));
                emax = fmax(emax, fabs((&g->indirect.x)[c]));
            }
        }
    printf("GPU = C twin: worst colour difference %.2e of max %.3g, %u pixels differ in frames, %u kept history\n", worst, emax, flips, kept);
    CHECK(worst <= 1e-5 * emax, "%g", worst);
    CHECK(flips <= n / 1000, "%u", flips);
    CHECK(kept > n / 4, "the twin check needs kept history: %u", kept); // not vacuous
}

// (e) The filter's relaxation on the frame after a camera move (some samples with history, some without): the GPU
// passes equal the C twin (rsm_filter_cpu) on the read-back inputs: pass 1 from the unfiltered samples it kept
// (RSM_FILTER_BIND_RAW) to its output, pass 2 (the last: the blend with the history) from that output. Tolerance:
// test_rsm_filter's for one pass (Vulkan's pow and exp precision: 4e-5 of the largest E), and a history tap whose
// plane distance lies within rounding of the tolerance may flip (check_twin's 0.1 % of the samples). Then every
// sample without history (the twin's history lookup keeps no tap: n = 0) equals the fresh renderer's sample of the
// same seed bit for bit (the full filter), and samples with history differ from it (the blend acted).
static void check_filter_twin(run *u, const render_camera *cam, const rsm_temporal_texel *hist_in, const rsm_settings *fresh_settings,
                              rsm_testbed *moved)
{
    rsm_renderer *r = &u->r;
    CHECK(r->settings.filter_passes == 2 && r->filter_on && u->fh.buffer, "the check assumes the default 2 passes and a history");
    uint32_t w = r->lowres_width, h = r->lowres_height, n = w * h;
    rsm_lowres_sample *p1 = calloc(n, sizeof *p1), *fin = calloc(n, sizeof *fin), *src = calloc(n, sizeof *src), *cpu = calloc(n, sizeof *cpu),
                      *fresh = calloc(n, sizeof *fresh);
    gvec4 *raw = calloc(n, sizeof *raw);
    CHECK(gpu_buffer_readback(&ctx, &r->lowres_filtered, 0, p1, n * sizeof *p1) == BN_OK);
    CHECK(gpu_buffer_readback(&ctx, &r->lowres, 0, fin, n * sizeof *fin) == BN_OK);
    CHECK(gpu_buffer_readback(&ctx, &r->filter_raw, 0, raw, n * sizeof *raw) == BN_OK);
    double emax = 0, worst1 = 0, worst2 = 0;
    // The unfiltered samples: pass 1 keeps position and normal; the uncovered ones it copies (no raw entry).
    for (uint32_t i = 0; i < n; i++) {
        src[i] = p1[i];
        if (p1[i].irradiance.w != 0) src[i].irradiance = raw[i];
        emax = fmax(emax, fmax(src[i].irradiance.x, fmax(src[i].irradiance.y, src[i].irradiance.z)));
    }
    rsm_filter_push q1 = rsm_filter_params(&r->settings, cam, w, h, 1, &u->fh), q2 = rsm_filter_params(&r->settings, cam, w, h, 2, &u->fh);
    gvec4 *raw_cpu = calloc(n, sizeof *raw_cpu);
    rsm_filter_cpu(src, cpu, raw_cpu, hist_in, &q1);
    for (uint32_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++) worst1 = fmax(worst1, fabs((&cpu[i].irradiance.x)[k] - (&p1[i].irradiance.x)[k]));
    rsm_filter_cpu(p1, cpu, raw, hist_in, &q2);
    // The fresh renderer (no history: the full filter) at this frame's seed.
    rsm_renderer fr;
    rsm_frame ff;
    bool made = rsm_create(&ctx, &moved->gs, fresh_settings, &fr) == BN_OK;
    CHECK(made && rsm_frame_render(&ctx, &fr, &moved->gs, &moved->env, cam, &ff) == BN_OK);
    if (made) {
        CHECK(gpu_buffer_readback(&ctx, &fr.lowres, 0, fresh, n * sizeof *fresh) == BN_OK);
        rsm_frame_free(&ff);
        rsm_destroy(&ctx, &fr);
    }
    uint32_t flips = 0, nohist = 0, nohist_equal = 0, withhist = 0, moved_by_blend = 0;
    for (uint32_t i = 0; i < n; i++) {
        if (p1[i].irradiance.w == 0) continue;
        const gvec4 *x = &p1[i].position;
        float ex = x->x - q2.camera.x, ey = x->y - q2.camera.y, ez = x->z - q2.camera.z;
        float pix = q2.camera.w * sqrtf(ex * ex + ey * ey + ez * ez), hh[4];
        rsm_history_cpu(q2.prev_view_proj.m, W, H, hist_in, &x->x, &p1[i].normal.x, q2.history.z * pix, q2.history.w, hh);
        double d = 0, dfresh = 0;
        for (int k = 0; k < 3; k++) {
            d = fmax(d, fabs((&cpu[i].irradiance.x)[k] - (&fin[i].irradiance.x)[k]));
            dfresh = fmax(dfresh, fabs((&fin[i].irradiance.x)[k] - (&fresh[i].irradiance.x)[k]));
        }
        if (d > 4e-5 * emax) flips++;
        else worst2 = fmax(worst2, d);
        if (hh[3] == 0) nohist++, nohist_equal += dfresh == 0;
        else withhist++, moved_by_blend += dfresh > 1e-4 * emax;
    }
    printf("filter relaxation after the move: GPU = C twin, pass 1 worst %.2e, pass 2 worst %.2e of max E %.3g (%u samples beyond); "
           "%u samples without history, %u of them the fresh frame's bit for bit; %u with history, %u moved by the blend\n", worst1, worst2,
           emax, flips, nohist, nohist_equal, withhist, moved_by_blend);
    CHECK(worst1 <= 4e-5 * emax, "pass 1: %g", worst1);
    CHECK(flips <= n / 1000 + 1, "pass 2: %u samples beyond 4e-5 max E", flips);
    CHECK(nohist >= 8 && nohist_equal == nohist, "%u of %u samples without history got the full filter", nohist_equal, nohist);
    CHECK(withhist > n / 4 && moved_by_blend > withhist / 2, "%u of %u samples with history relaxed", moved_by_blend, withhist);
    free(p1), free(fin), free(src), free(cpu), free(fresh), free(raw), free(raw_cpu);
}

// (b) Eight frames at the test bed's camera (the defaults: the filter relaxes), then the camera moves 0.25 m to the
// right (its target with it): the pixels the move disoccludes must start afresh (frame count 1, the result = the
// frame's own indirect), the surfaces seen before keep their history (9 frames); the GPU temporal pass = its twin
// on that frame and so are the filter's passes (e); then a light turns and every pixel starts afresh.
static void test_move(rsm_testbed *tb, scene *s)
{
    run u;
    if (!run_init(&u, tb, RSM_TEMPORAL_DEFAULT_FRAMES, 0, 0)) {
        CHECK(false, "create");
        return;
    }
    tframe f;
    float *pos0 = NULL;
    for (int k = 0; k < 8; k++) {
        if (!run_frame(&u, tb, &tb->cam, &f)) return;
        if (k == 7) pos0 = f.cur.position, f.cur.position = NULL;
        tframe_free(&f);
    }
    render_camera cam = tb->cam;
    vec3 right = v3_norm(v3_cross(cam.forward, v3(0, 1, 0))), eye = v3_add(cam.position, v3_scale(right, 0.25f));
    camera_look_at(&cam, eye, v3_add(eye, cam.forward), cam.yfov, W, H, tb->cam.znear, tb->cam.zfar);
    rsm_temporal_texel *hist_in = read_history(&u, u.t.cur);
    rsm_temporal_push p = rsm_temporal_params(&u.t, &cam);
    if (!run_frame(&u, tb, &cam, &f)) return;
    check_twin(&p, hist_in, &f);
    // The fresh frame's settings: a new renderer at this frame's seed and grid offset (frame 8 of the sequence).
    rsm_settings fs = defaults();
    rsm_temporal_seed(8, 0, 0, &fs.rotation_turns, &fs.jitter_turns);
    fs.lowres_jitter = 8; // and its low-resolution grid
    rsm_testbed moved = *tb;
    moved.cam = cam;
    check_filter_twin(&u, &cam, hist_in, &fs, &moved);
    uint32_t dis = 0, ghost = 0, seen = 0, seen_kept = 0;
    double dis_diff = 0;
    for (size_t i = 0; i < (size_t)W * H; i++) {
        if (!covered(&f.cur, i)) continue;
        int d = disoccluded(&tb->cam, pos0, &f.cur, i);
        if (d == 1) {
            dis++;
            ghost += f.acc.indirect[4 * i + 3] != 1.0f;
            for (int c = 0; c < 3; c++) dis_diff = fmax(dis_diff, fabs(f.acc.indirect[4 * i + c] - f.cur.indirect[4 * i + c]));
        } else if (d == 0) {
            seen++;
            seen_kept += f.acc.indirect[4 * i + 3] == 9.0f;
        }
    }
    printf("camera move 0.25 m: %u disoccluded pixels, %u with history (ghosts), largest difference from the frame's own indirect "
           "there %.2e; %u of %u pixels seen before kept all 9 frames\n", dis, ghost, dis_diff, seen_kept, seen);
    CHECK(dis >= 200, "the move must disocclude something: %u", dis);
    CHECK(ghost == 0 && dis_diff == 0, "%u ghosts, %g", ghost, dis_diff);
    // Seen before: the 4 taps show x's surface; only tap weights (reprojection onto a pixel's edge) cut a count.
    CHECK(seen_kept >= 0.95 * seen, "%u of %u", seen_kept, seen);
    tframe_free(&f);
    // A light turns: the viewer resets; every pixel is its fresh frame.
    scene_light saved = s->lights[0];
    rsm_turn_light(&s->lights[0], 0, (float)(5 * M_PI / 180));
    u.r.maps_dirty = true;
    rsm_temporal_reset(&u.t);
    if (run_frame(&u, tb, &cam, &f)) {
        uint32_t old = 0;
        for (size_t i = 0; i < (size_t)W * H; i++) old += covered(&f.cur, i) && f.acc.indirect[4 * i + 3] != 1.0f;
        printf("light turned 5 degrees: %u pixels kept history, the filter %s\n", old, u.fh.buffer ? "relaxed" : "full");
        CHECK(old == 0 && !u.fh.buffer, "%u, filter history %p", old, (const void *)u.fh.buffer);
        tframe_free(&f);
    }
    s->lights[0] = saved;
    free(pos0), free(hist_in);
    run_finish(&u);
}

int main(void)
{
    gpu_test_init(&ctx, true);
    scene s;
    CHECK(scene_builtin("cornell", &s) == BN_OK);
    rsm_testbed t;
    // No CPU reference is needed here (stride = the width: one receiver; coarse cells).
    CHECK(rsm_testbed_init(&t, &ctx, &s, W, H, W, 0.5) == BN_OK);
    test_static(&t);
    test_move(&t, &s);
    rsm_testbed_finish(&t, &ctx);
    scene_free(&s);
    gpu_test_finish(&ctx);
    return check_report();
}
