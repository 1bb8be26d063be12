// Temporal accumulation of the RSM indirect light (passes/rsm_temporal.h, docs/rsm.md "Temporal accumulation"), with
// validation (and synchronization validation) on, on the built-in Cornell box at the defaults (S 64 to keep the
// exhaustive sum affordable):
//  static camera: after n frames the accumulated indirect is the mean of the n frames' own indirect layers (the
//        running mean, to rounding), and its relative RMS error against the converged image (every texel, F = 1)
//        falls as averaging rotations predicts: e_n^2 <= b^2 + v / n, with v the per-frame variance over the
//        rotations and b^2 <= e_64^2 the bias the mean keeps (truncation, filter, interpolation);
//  camera move: the pixels the move disoccludes (their previous-frame surface is another one) keep no history (no
//        ghosting): there the result is the fresh frame; the surfaces seen before keep theirs; the GPU pass equals
//        the C twin (rsm_temporal_cpu) on that frame; a light move drops all history.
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

static bool run_init(run *u, rsm_testbed *tb, uint32_t max_frames)
{
    rsm_settings s = defaults();
    memset(u, 0, sizeof *u);
    if (rsm_create(&ctx, &tb->gs, &s, &u->r) != BN_OK) return false;
    return rsm_temporal_create(&ctx, &(rsm_temporal_desc){.name = "test.temporal", .width = W, .height = H, .max_frames = max_frames},
                               &u->t) == BN_OK;
}

static void run_finish(run *u)
{
    rsm_temporal_destroy(&ctx, &u->t);
    rsm_destroy(&ctx, &u->r);
}

// The pixels rsm_flicker compares (a surface in both, lit material): their indirect channels' mean in c.
static bool covered(const rsm_frame *c, size_t i) { return c->position[4 * i + 3] != 0 && c->albedo[4 * i + 3] != 0; }

// (a) Static camera, K frames: accumulated = running mean of the frames; the error falls as the rotations' average.
// Under independent rotations E[e_n^2] = b^2 + v/n (b the mean's bias, v the per-pixel variance of one frame,
// both relative to the converged image's mean, pooled as rsm_indirect_rel_rms); the R2 rotations are stratified,
// which only lowers the random part. b^2 <= e_K^2 (the K-frame mean's error, its residual noise included). The
// tolerance: the pooled e^2 of one frame fluctuates from frame to frame with the standard deviation s measured
// over the K frames, and the noise term of an n-frame mean is 1/n of a frame's, so 3 s / n.
static void test_static(rsm_testbed *tb)
{
    rsm_settings conv = defaults();
    conv.samples = 0, conv.lowres = 1;
    rsm_frame C;
    if (!rsm_test_render(&ctx, tb, &conv, &C)) return;
    enum { K = 64 };
    run u;
    if (!run_init(&u, tb, K)) {
        CHECK(false, "create");
        return;
    }
    size_t npx = (size_t)W * H;
    double *s1 = calloc(npx * 3, sizeof(double)), *s2 = calloc(npx * 3, sizeof(double)), e1[K], en[K + 1] = {0};
    double mean_diff[K + 1] = {0};
    for (int k = 0; k < K; k++) {
        tframe f;
        if (!run_frame(&u, tb, &tb->cam, &f)) break;
        e1[k] = rsm_indirect_rel_rms(&f.cur, &C);
        en[k + 1] = rsm_indirect_rel_rms(&f.acc, &C);
        double dd = 0, mm = 0;
        size_t cnt = 0;
        for (size_t i = 0; i < npx * 3; i++) {
            double v = f.cur.indirect[4 * (i / 3) + i % 3];
            s1[i] += v, s2[i] += v * v;
            if (!covered(&C, i / 3)) continue;
            double d = f.acc.indirect[4 * (i / 3) + i % 3] - s1[i] / (k + 1);
            dd += d * d, mm += s1[i] / (k + 1), cnt++;
        }
        mean_diff[k + 1] = cnt ? sqrt(dd / cnt) / (mm / cnt) : 1;
        tframe_free(&f);
    }
    double var = 0, mean = 0, m1 = 0, m2 = 0;
    size_t cnt = 0;
    for (size_t i = 0; i < npx * 3; i++) {
        if (!covered(&C, i / 3)) continue;
        double m = s1[i] / K;
        var += fmax(0, s2[i] / K - m * m) * K / (K - 1), mean += C.indirect[4 * (i / 3) + i % 3], cnt++;
    }
    double v = var / cnt / ((mean / cnt) * (mean / cnt)), b2 = en[K] * en[K];
    for (int k = 0; k < K; k++) m1 += e1[k] * e1[k], m2 += e1[k] * e1[k] * e1[k] * e1[k];
    double s = sqrt(fmax(0, m2 / K - (m1 / K) * (m1 / K)) * K / (K - 1));
    printf("static camera (%dx%d, S 64, defaults): per-frame random error sqrt(v) %.4f, one frame's e^2 spread s %.2e; "
           "%d-frame mean's error %.4f (bias bound)\n", W, H, sqrt(v), s, K, en[K]);
    for (int n = 1; n <= 16; n *= 4) {
        double pred = b2 + v / n, tol = 3 * s / n;
        printf("  %2d frames: error %.4f (expected <= sqrt(%.5f + %.5f / %d) = %.4f, tolerance %.2e on e^2); accumulated vs "
               "the frames' mean: %.1e relative\n", n, en[n], b2, v, n, sqrt(pred), tol, mean_diff[n]);
        CHECK(en[n] * en[n] <= pred + tol, "%d frames: e^2 %g > %g", n, en[n] * en[n], pred + tol);
        // The running mean (no cap below K) in float: n roundings of 2^-24, and the reprojection onto the pixel's own
        // centre, off by the float rounding of the projection (~1e-5 pixel), which leaks that much of a neighbour.
        CHECK(mean_diff[n] <= 1e-4, "%d frames: %g", n, mean_diff[n]);
    }
    CHECK(en[16] < en[4] && en[4] < en[1], "the error must fall: %g %g %g", en[1], en[4], en[16]);
    free(s1), free(s2);
    rsm_frame_free(&C);
    run_finish(&u);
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

// (b) Eight frames at the test bed's camera, then the camera moves 0.25 m to the right (its target with it): the
// pixels the move disoccludes must start afresh (frame count 1, the result = the frame's own indirect, which is the
// fresh frame of that seed: checked against a separate renderer), the surfaces seen before keep their history (9
// frames); the GPU pass = the twin on that frame; then a light turns and every pixel starts afresh.
static void test_move(rsm_testbed *tb, scene *s)
{
    run u;
    if (!run_init(&u, tb, RSM_TEMPORAL_DEFAULT_FRAMES)) {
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
    // The fresh frame: a new renderer at this frame's seed (frame 8 of the sequence).
    rsm_settings fs = defaults();
    rsm_temporal_seed(8, 0, 0, &fs.rotation_turns, &fs.jitter_turns);
    rsm_testbed moved = *tb;
    moved.cam = cam;
    rsm_frame fresh;
    uint32_t dis = 0, ghost = 0, seen = 0, seen_kept = 0;
    double fresh_diff = 0, dis_diff = 0;
    if (rsm_test_render(&ctx, &moved, &fs, &fresh)) {
        for (size_t i = 0; i < (size_t)W * H; i++) {
            for (int c = 0; c < 3; c++) fresh_diff = fmax(fresh_diff, fabs(fresh.indirect[4 * i + c] - f.cur.indirect[4 * i + c]));
            if (!covered(&f.cur, i)) continue;
            int d = disoccluded(&tb->cam, pos0, &f.cur, i);
            if (d == 1) {
                dis++;
                ghost += f.acc.indirect[4 * i + 3] != 1.0f;
                for (int c = 0; c < 3; c++) dis_diff = fmax(dis_diff, fabs(f.acc.indirect[4 * i + c] - fresh.indirect[4 * i + c]));
            } else if (d == 0) {
                seen++;
                seen_kept += f.acc.indirect[4 * i + 3] == 9.0f;
            }
        }
        rsm_frame_free(&fresh);
    }
    printf("camera move 0.25 m: %u disoccluded pixels, %u with history (ghosts), largest difference from the fresh frame there "
           "%.2e; %u of %u pixels seen before kept all 9 frames; the pass's input = the fresh frame to %.2e\n", dis, ghost, dis_diff,
           seen_kept, seen, fresh_diff);
    CHECK(dis >= 200, "the move must disocclude something: %u", dis);
    CHECK(ghost == 0 && dis_diff == 0, "%u ghosts, %g", ghost, dis_diff);
    CHECK(fresh_diff == 0, "%g", fresh_diff);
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
        printf("light turned 5 degrees: %u pixels kept history\n", old);
        CHECK(old == 0, "%u", old);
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
