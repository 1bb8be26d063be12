// The low-resolution grid jittered per frame (rsm_settings.lowres_jitter, rsm_lowres_offset; docs/rsm-temporal.md
// "The jittered grid"), with validation (and synchronization validation) on, on the built-in Cornell box:
//  offsets: frame 0 is the fixed grid's F/2 for every F (so a single frame is today's); for F = 2, 4, 8 every run of
//        F^2 frames from 0 visits each offset of the F x F cell once, and every aligned run of 4 frames one offset in
//        each 2 x 2 quarter of the cell (the Bayer order); other F stay inside 0..F-1;
//  twin: at a jittered frame with an odd offset and one with an even one, the GPU's low-resolution samples sit at
//        pixels F (i, j) + o (their positions are the G-buffer's there, bit for bit) and hold the C twin's gather at
//        that pixel (rsm_gather_cpu); every pixel's upsampling is the C twin's (rsm_upsample_cpu): the same verdict
//        (no surface / interpolated / listed), the interpolated indirect light to float rounding, the list's size;
//  accuracy: 16 frames accumulated with the jittered grid are closer to the converged image (every texel, F = 1)
//        than 16 frames with the fixed grid, by more than the frame-to-frame noise of the two errors.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "gpu_test.h"
#include "passes/rsm_temporal.h"
#include "support/rsm_eval.h"
#include "support/rsm_render.h"

static gpu_context ctx;

static void test_offsets(void)
{
    for (uint32_t F = 1; F <= 9; F++) {
        uint32_t o[2];
        rsm_lowres_offset(F, 0, o);
        CHECK(o[0] == F / 2 && o[1] == F / 2, "F %u: frame 0 at (%u, %u)", F, o[0], o[1]);
        bool pow2 = (F & (F - 1)) == 0;
        uint32_t seen[81] = {0}; // F <= 9
        for (uint32_t k = 0; k < F * F; k++) {
            rsm_lowres_offset(F, k, o);
            CHECK(o[0] < F && o[1] < F, "F %u frame %u: (%u, %u)", F, k, o[0], o[1]);
            if (o[0] < F && o[1] < F) seen[o[1] * F + o[0]]++;
            if (!pow2 || F < 2 || k % 4 != 3) continue;
            // The 4 frames k - 3 .. k: one in each quarter (offsets taken from F/2: quarter = (o - F/2) mod F < F/2).
            uint32_t quarters = 0;
            for (uint32_t j = k - 3; j <= k; j++) {
                rsm_lowres_offset(F, j, o);
                uint32_t qx = ((o[0] + F - F / 2) % F) >= F / 2, qy = ((o[1] + F - F / 2) % F) >= F / 2;
                quarters |= 1u << (qy * 2 + qx);
            }
            CHECK(quarters == 15, "F %u frames %u..%u: quarters %x", F, k - 3, k, quarters);
        }
        if (!pow2) continue;
        uint32_t once = 0;
        for (uint32_t i = 0; i < F * F; i++) once += seen[i] == 1;
        CHECK(once == F * F, "F %u: %u of %u offsets visited once in %u frames", F, once, F * F, F * F);
    }
    printf("offsets: frame 0 at F/2 for F = 1..9; F = 2, 4, 8: each offset once per F^2 frames, every 4 frames the 4 quarters\n");
}

// One frame of settings rs with the grid at jitter frame k: the GPU's samples and pixels against the twins.
static void check_frame(rsm_testbed *t, rsm_settings rs, uint32_t k)
{
    rs.lowres_jitter = k;
    rsm_renderer r;
    CHECK(rsm_create(&ctx, &t->gs, &rs, &r) == BN_OK);
    rsm_frame f;
    CHECK(rsm_frame_render(&ctx, &r, &t->gs, &t->env, &t->cam, &f) == BN_OK);
    CHECK(rsm_frame_nonfinite(&f) == 0);
    uint32_t W = rs.width, H = rs.height, F = rs.lowres, lw = r.lowres_width, lh = r.lowres_height, o[2];
    rsm_lowres_offset(F, k, o);
    rsm_gather_params p = rsm_gather_params_of(&r, &t->cam);
    CHECK(p.grid.x == o[0] && p.grid.y == o[1], "the gather's offset (%u, %u), expected (%u, %u)", p.grid.x, p.grid.y, o[0], o[1]);
    rsm_lowres_sample *ls = calloc((size_t)lw * lh, sizeof *ls);
    CHECK(gpu_buffer_readback(&ctx, &r.lowres, 0, ls, (size_t)lw * lh * sizeof *ls) == BN_OK);
    rsm_layer_cpu m;
    CHECK(rsm_layer_read(&ctx, &r, 0, &m) == BN_OK);
    float(*table)[4] = malloc(RSM_MAX_SAMPLES * sizeof *table);
    rsm_sample_table(rs.samples, table);
    // The gather at the jittered sample pixels: positions bit for bit, irradiance as test_rsm's mirror (float
    // rounding, except a sample whose uv lies within rounding of a texel edge and reads the neighbour: rare).
    uint32_t covered = 0, misplaced = 0, off = 0;
    double worst = 0;
    for (uint32_t j = 0; j < lh; j++)
        for (uint32_t i = 0; i < lw; i++) {
            const rsm_lowres_sample *s = &ls[j * lw + i];
            uint32_t px = F * i + o[0] < W ? F * i + o[0] : W - 1, py = F * j + o[1] < H ? F * j + o[1] : H - 1;
            size_t q = (size_t)py * W + px;
            const float *pos = &f.position[4 * q], *nn = &f.normal[4 * q];
            if (s->irradiance.w == 0) continue;
            covered++;
            misplaced += memcmp(&s->position.x, pos, 3 * sizeof(float)) != 0;
            double E[3];
            rsm_gather_cpu(&m, 1, (const float(*)[4])table, rs.samples, rs.r_max, r.norm_normalized, 0, rs.rotation_turns, px, py,
                           v3(pos[0], pos[1], pos[2]), v3_norm(v3(nn[0], nn[1], nn[2])), E);
            for (int c = 0; c < 3; c++) {
                double rel = fabs((&s->irradiance.x)[c] - E[c]) / fmax(E[c], 1e-6);
                if (rel > 1e-4) off++;
                else worst = fmax(worst, rel);
            }
        }
    // The upsampling: the twin's verdict and value at every pixel. A pixel whose plane or distance test lies within
    // float rounding of its tolerance may flip between interpolated and listed (the shader may fuse multiply-adds):
    // at most 0.1 % of the pixels.
    uint32_t flips = 0, interp = 0, listed = 0;
    double uworst = 0, umax = 0;
    for (uint32_t y = 0; y < H; y++)
        for (uint32_t x = 0; x < W; x++) {
            float E[3];
            int v = rsm_upsample_cpu(&p, ls, f.position, f.normal, f.albedo, x, y, E);
            const float *g = &f.indirect[4 * ((size_t)y * W + x)], *al = &f.albedo[4 * ((size_t)y * W + x)];
            listed += v == 2;
            if (v == 2) {
                flips += g[3] != 1.0f; // the list pass gathered it exactly
                continue;
            }
            if (v == 0) {
                flips += g[0] != 0 || g[1] != 0 || g[2] != 0;
                continue;
            }
            interp++;
            for (int c = 0; c < 3; c++) {
                double want = rs.indirect_scale * al[c] * (1.0 / M_PI) * E[c];
                uworst = fmax(uworst, fabs(g[c] - want)), umax = fmax(umax, fabs(want));
            }
        }
    printf("jitter frame %u, offset (%u, %u): %u samples, %u misplaced, gather = twin (%u values beyond 1e-4, worst inlier %.1e); "
           "upsampling = twin on %u interpolated pixels (worst %.1e of max %.3g), %u listed (GPU list %u), %u verdicts differ\n", k, o[0],
           o[1], covered, misplaced, off, worst, interp, uworst, umax, listed, r.recomputed_pixels, flips);
    CHECK(covered > lw * lh / 2 && misplaced == 0, "%u misplaced of %u", misplaced, covered);
    CHECK(off <= 3 * covered / 100, "%u of %u", off, 3 * covered);
    CHECK(interp > W * H / 2 && uworst <= 1e-5 * umax, "%u interpolated, worst %g", interp, uworst);
    uint32_t dl = listed > r.recomputed_pixels ? listed - r.recomputed_pixels : r.recomputed_pixels - listed;
    CHECK(flips + dl <= W * H / 1000 + 1, "%u verdicts, list %u vs %u", flips, listed, r.recomputed_pixels);
    free(table);
    rsm_layer_free(&m);
    free(ls);
    rsm_frame_free(&f);
    rsm_destroy(&ctx, &r);
}

static void test_twin(rsm_testbed *t)
{
    rsm_settings rs = {.width = 96, .height = 54, .rsm_size = 32, .samples = 32, .r_max = RSM_DEFAULT_RMAX, .indirect_scale = 1,
                       .lowres = 4, .pattern = RSM_PATTERN_FIXED, .filter = RSM_FILTER_NONE, .store_indirect = true,
                       .direct = {.shadow_size = 256, .pcf_radius = 1}};
    check_frame(t, rs, 5); // offset (1, 1)
    check_frame(t, rs, 1); // offset (0, 0)
}

// n frames accumulated at the test bed's camera against the converged layer C: the n-frame error, and s, the standard
// deviation of one frame's e^2 over the n frames (test_rsm_temporal's measure of how much a pooled e^2 fluctuates).
static double accumulate(rsm_testbed *t, const rsm_settings *rs, const rsm_frame *C, int n, bool fixed, double *s)
{
    rsm_renderer r;
    rsm_temporal tp;
    memset(&tp, 0, sizeof tp);
    bool ok = rsm_create(&ctx, &t->gs, rs, &r) == BN_OK;
    ok = ok && rsm_temporal_create(&ctx, &(rsm_temporal_desc){.name = "test.jitter", .width = rs->width, .height = rs->height,
                                                              .fixed_grid = fixed}, &tp) == BN_OK;
    CHECK(ok, "create");
    size_t npx = (size_t)rs->width * rs->height;
    double e = -1, m1 = 0, m2 = 0;
    rsm_frame f = *C;
    f.indirect = calloc(npx * 4, sizeof(float));
    for (int k = 0; ok && k < n; k++) {
        VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.jitter");
        rsm_frame_begin(&ctx, &r, cmd);
        rsm_temporal_frame_begin(&tp, &r);
        rsm_record(&ctx, cmd, &r, &t->gs, &t->env, &t->cam);
        rsm_temporal_record(&ctx, cmd, &tp, &r, &t->cam);
        ok = gpu_cmd_submit_wait(&ctx, cmd, NULL) == BN_OK;
        rsm_collect(&ctx, &r);
        ok = ok && gpu_image_readback(&ctx, &r.indirect, 0, f.indirect, npx * 16) == BN_OK;
        double e1 = ok ? rsm_indirect_rel_rms(&f, C) : 0;
        m1 += e1 * e1, m2 += e1 * e1 * e1 * e1;
        if (k == n - 1) ok = ok && gpu_image_readback(&ctx, &tp.indirect, 0, f.indirect, npx * 16) == BN_OK, e = rsm_indirect_rel_rms(&f, C);
    }
    CHECK(ok, "frames");
    *s = sqrt(fmax(0, m2 / n - (m1 / n) * (m1 / n)) * n / (n - 1));
    free(f.indirect);
    rsm_temporal_destroy(&ctx, &tp);
    rsm_destroy(&ctx, &r);
    return e;
}

// The accumulated e_n^2 = b^2 + (noise left after n frames); the noise part of a pooled e^2 fluctuates with the
// standard deviation s of one frame's e^2, 1/n of it after n frames (test_rsm_temporal's argument), so two n-frame
// errors differ by chance by at most 3 (s_j + s_f) / n on e^2: the jittered grid must gain more than that.
static void test_accuracy(rsm_testbed *t, uint32_t W, uint32_t H)
{
    rsm_settings rs = {.width = W, .height = H, .rsm_size = 32, .samples = 64, .r_max = RSM_DEFAULT_RMAX,
                       .indirect_scale = 1, .lowres = RSM_DEFAULT_LOWRES, .filter = RSM_FILTER_NONE, .store_indirect = true,
                       .direct = {.shadow_size = 256, .pcf_radius = 1}};
    rsm_settings conv = rs;
    conv.samples = 0, conv.lowres = 1;
    rsm_frame C;
    if (!rsm_test_render(&ctx, t, &conv, &C)) return;
    enum { N = 16 };
    double sj, sf, ej = accumulate(t, &rs, &C, N, false, &sj), ef = accumulate(t, &rs, &C, N, true, &sf);
    double tol = 3 * (sj + sf) / N;
    printf("accuracy (%ux%u, S 32, N %u, no filter), %d frames: jittered grid %.4f, fixed grid %.4f (e^2 gap %.2e, noise bound %.2e)\n", W, H,
           rs.samples, N, ej, ef, ef * ef - ej * ej, tol);
    CHECK(ej >= 0 && ef >= 0 && ef * ef - ej * ej > tol, "jittered %g, fixed %g, tolerance %g", ej, ef, tol);
    rsm_frame_free(&C);
}

int main(void)
{
    gpu_test_init(&ctx, true);
    test_offsets();
    scene s;
    CHECK(scene_builtin("cornell", &s) == BN_OK);
    rsm_testbed t;
    CHECK(rsm_testbed_init(&t, &ctx, &s, 96, 54, 96, 0.5) == BN_OK);
    test_twin(&t);
    rsm_testbed_finish(&t, &ctx);
    enum { AW = 128, AH = 72 };
    CHECK(rsm_testbed_init(&t, &ctx, &s, AW, AH, AW, 0.5) == BN_OK);
    test_accuracy(&t, AW, AH);
    rsm_testbed_finish(&t, &ctx);
    scene_free(&s);
    gpu_test_finish(&ctx);
    return check_report();
}
