// RSM indirect visibility (--visibility rsm|screen|both, shaders/rsm_visibility.glsl, docs/rsm.md "Indirect
// visibility"), with validation (synchronization included) on; every frame must be free of NaN and Inf.
//   - the GPU march against its C twin (rsm_gather_vis_cpu on the read-back RSM and G-buffer), pixel by pixel, every
//     mode, sampled and every texel;
//   - no occluder, no change: in a convex room (a floor and a wall) every segment between two of its points lies in
//     the room, V = 1 exactly, so every mode must give the image of --visibility none bit for bit;
//   - the stability cases of test_rsm.c rerun in the shipped mode (both) against the CPU reference with the
//     indirect segment's visibility tested by rays: flicker under 0.25 degree light steps, near-contact corners,
//     grazing light, thin geometry.
// The region ratios against the path tracer's true one bounce are in test_rsm_path.c.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "gpu_test.h"
#include "scene/build.h"
#include "support/rsm_eval.h"
#include "support/rsm_render.h"

static gpu_context ctx;

static rsm_settings base(uint32_t w, uint32_t h, uint32_t vis)
{
    return (rsm_settings){.width = w, .height = h, .rsm_size = 64, .samples = 64, .r_max = 1.0f, .indirect_scale = 1,
                          .lowres = 1, .store_indirect = true, .pattern = RSM_PATTERN_FIXED, .filter = RSM_FILTER_NONE,
                          .visibility = vis, .direct = {.shadow_size = 256, .pcf_radius = 1}};
}

static const char *mode_name(uint32_t v)
{
    return v == RSM_VISIBILITY_RSM ? "rsm" : v == RSM_VISIBILITY_SCREEN ? "screen" : v == RSM_VISIBILITY_BOTH ? "both" : "none";
}

static void print_error(const char *what, const rsm_error *e)
{
    printf("%-44s", what);
    for (int r = 0; r < RSM_REGION_COUNT; r++)
        if (e->pixels[r])
            printf(" %s %.3f (x%.2f)", rsm_region_names[r], e->rel_l1[r], e->ref_mean[r] > 0 ? e->gpu_mean[r] / e->ref_mean[r] : 0);
    printf("\n");
}

static uint64_t rng = 0x2545f4914f6cdd1dull;
static double uniform01(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) * (1.0 / 9007199254740992.0);
}

// ---- the twin ------------------------------------------------------------------------------------------------------

// One configuration: GPU frame against rsm_gather_vis_cpu, pixel by pixel; *vis_share: the CPU sum with visibility
// over the CPU sum without (what the march removed).
static void twin_case(rsm_testbed *t, const rsm_settings *rs, const char *label, double *vis_share)
{
    rsm_renderer r;
    CHECK(rsm_create(&ctx, &t->gs, rs, &r) == BN_OK);
    rsm_frame f;
    if (rsm_frame_render(&ctx, &r, &t->gs, &t->env, &t->cam, &f) != BN_OK) {
        CHECK(false, "%s: frame", label);
        rsm_destroy(&ctx, &r);
        return;
    }
    CHECK(rsm_frame_nonfinite(&f) == 0);
    rsm_layer_cpu m;
    CHECK(rsm_layer_read(&ctx, &r, 0, &m) == BN_OK);
    float(*table)[4] = malloc(RSM_MAX_SAMPLES * sizeof *table);
    rsm_sample_table(rs->samples, table);
    uint32_t flags = (rs->rotate ? RSM_FLAG_ROTATE : 0) | (rs->samples ? 0 : RSM_FLAG_EXHAUSTIVE);
    double norm = rs->samples ? r.norm_normalized : 1;
    rsm_vis_cpu vis = rsm_vis_setup(&r.settings, &t->cam, f.position);
    uint32_t W = rs->width, H = rs->height;
    int compared = 0, off = 0;
    double worst_inlier = 0, sum_vis = 0, sum_none = 0;
    for (uint32_t y = 0; y < H; y++)
        for (uint32_t x = 0; x < W; x++) {
            size_t i = (size_t)y * W + x;
            const float *al = f.albedo + 4 * i, *p = f.position + 4 * i, *nn = f.normal + 4 * i;
            if (p[3] == 0 || al[3] == 0) continue;
            double E[3], E0[3];
            vec3 px = v3(p[0], p[1], p[2]), pn = v3_norm(v3(nn[0], nn[1], nn[2]));
            rsm_gather_vis_cpu(&m, 1, (const float(*)[4])table, rs->samples, rs->r_max, norm, flags, rs->rotation_turns, x, y, px, pn,
                               &vis, E);
            rsm_gather_cpu(&m, 1, (const float(*)[4])table, rs->samples, rs->r_max, norm, flags, rs->rotation_turns, x, y, px, pn, E0);
            for (int c = 0; c < 3; c++) {
                if (al[c] < 0.05f) continue;
                double gpu = f.indirect[4 * i + c] / (al[c] / M_PI);
                double rel = fabs(gpu - E[c]) / fmax(E[c], 1e-6);
                compared++, sum_vis += E[c], sum_none += E0[c];
                if (rel > 1e-4) off++;
                else worst_inlier = fmax(worst_inlier, rel);
            }
        }
    *vis_share = sum_none > 0 ? sum_vis / sum_none : 0;
    printf("twin, %s: %d values, %d beyond 1e-4, worst inlier %.2e; visibility kept %.3f of the light\n", label, compared, off,
           worst_inlier, *vis_share);
    CHECK(compared > 1000);
    // As test_rsm.c's mirror, the two agree to float rounding except where a rounding difference moves a sample to
    // the neighbouring texel; here also where it moves a step's point across a texel or pixel boundary of a depth
    // test (the projections are interpolated in clip space on both sides but rounded differently by the driver) or
    // across the bias threshold. Each such flip changes one of N terms; 2 % of the values may differ.
    CHECK(off <= compared / 50, "%s: %d of %d", label, off, compared);
    free(table);
    rsm_layer_free(&m);
    rsm_frame_free(&f);
    rsm_destroy(&ctx, &r);
}

static void test_twin(void)
{
    scene s;
    CHECK(scene_builtin("cornell", &s) == BN_OK);
    rsm_testbed t;
    CHECK(rsm_testbed_init(&t, &ctx, &s, 48, 27, 48, 0.2) == BN_OK);
    static const uint32_t modes[3] = {RSM_VISIBILITY_RSM, RSM_VISIBILITY_SCREEN, RSM_VISIBILITY_BOTH};
    for (int cfg = 0; cfg < 5; cfg++) {
        rsm_settings rs = base(48, 27, modes[cfg < 3 ? cfg : 2]);
        rs.rsm_size = 32;
        rs.rotation_turns = 0.3f;
        if (cfg == 3) rs.samples = 0;                   // every texel
        if (cfg == 4) rs.rotate = true, rs.vis_steps = 9; // another K, rotated pattern
        char label[64];
        snprintf(label, sizeof label, "%s%s", mode_name(rs.visibility), cfg == 3 ? ", every texel" : cfg == 4 ? ", K 9, rotated" : "");
        double share = 0;
        twin_case(&t, &rs, label, &share);
        // The built-in box hides 13 % of the one-bounce light from its receivers (docs/rsm.md, the CPU reference with
        // rays); a march that removed less than 3 % would not be working (each view alone removes more: its false
        // occlusions add to the true ones).
        CHECK(share < 0.97 && share > 0.3, "%s: visibility kept %.3f of the light", label, share);
    }
    rsm_testbed_finish(&t, &ctx);
    scene_free(&s);
}

// ---- no occluder, no change ----------------------------------------------------------------------------------------

// A 4 x 4 m floor and a 4 x 2 m wall behind it under a spot: convex, nothing between any two of its points.
static void scene_room(scene *out)
{
    scene_builder b;
    scene_builder_init(&b, "rsm-open-room");
    scene_material m = scene_material_diffuse("white", 0.7f, 0.7f, 0.7f);
    int w = scene_builder_add_material(&b, &m);
    scene_builder_add_quad(&b, "floor", w, v3(-2, 0, 2), v3(4, 0, 0), v3(0, 0, -4), 1, 1);
    scene_builder_add_quad(&b, "back_wall", w, v3(-2, 0, -2), v3(4, 0, 0), v3(0, 2, 0), 1, 1);
    scene_light spot = scene_light_spot("spot", v3(0, 1.8f, 0.3f), v3_norm(v3(0, -1, -0.3f)), 20.0f, (float)(30 * M_PI / 180),
                                        (float)(55 * M_PI / 180), v3(1, 1, 1));
    scene_builder_add_light(&b, &spot);
    scene_camera c = scene_camera_look_at("front", v3(0, 1.2f, 3.2f), v3(0, 0.5f, -1), v3(0, 1, 0), (float)(50 * M_PI / 180), 0.05f, 50);
    scene_builder_add_camera(&b, &c);
    scene_builder_finish(&b, out);
}

static void test_unoccluded(void)
{
    for (int which = 0; which < 2; which++) {
        scene s;
        if (which == 0) scene_room(&s);
        else rsm_scene_grazing(&s, 5.0f); // the floor seen edge-on by the light: the bias's hardest case
        rsm_testbed t;
        CHECK(rsm_testbed_init(&t, &ctx, &s, 80, 45, 80, 0.5) == BN_OK);
        for (int cfg = 0; cfg < 2; cfg++) {
            rsm_settings rn = base(80, 45, RSM_VISIBILITY_NONE);
            if (cfg == 1) rn.samples = RSM_DEFAULT_SAMPLES, rn.rsm_size = 0, rn.r_max = 0, rn.lowres = 0, rn.pattern = 0, rn.filter = 0; // defaults
            rsm_frame fn;
            if (!rsm_test_render(&ctx, &t, &rn, &fn)) continue;
            // Not the screen mode: its bias is not slope-scaled (the G-buffer holds no texel area), and steps just
            // above a floor the camera sees at a grazing angle fall behind the next pixel's surface (docs/rsm.md
            // measured 1836 of 7741 values of the room at the defaults, K = 4). Mode both leaves those to the light's test.
            static const uint32_t exact_modes[2] = {RSM_VISIBILITY_RSM, RSM_VISIBILITY_BOTH};
            for (int vi = 0; vi < 2; vi++) {
                uint32_t v = exact_modes[vi];
                rsm_settings rv = rn;
                rv.visibility = v;
                rsm_frame fv;
                if (!rsm_test_render(&ctx, &t, &rv, &fv)) continue;
                size_t differ = 0, lit = 0;
                for (size_t i = 0; i < (size_t)80 * 45 * 4; i++) differ += fv.indirect[i] != fn.indirect[i], lit += fn.indirect[i] > 0;
                printf("unoccluded %s, %s, %s: %zu of %zu lit values differ from --visibility none\n", which ? "grazing 5 deg" : "room",
                       cfg ? "defaults" : "N 64", mode_name(v), differ, lit);
                CHECK(lit > 1000);
                CHECK(differ == 0, "%s %s: %zu values changed with nothing in the way", which ? "grazing" : "room", mode_name(v), differ);
                rsm_frame_free(&fv);
            }
            rsm_frame_free(&fn);
        }
        rsm_testbed_finish(&t, &ctx);
        scene_free(&s);
    }
}

// ---- stability, in the shipped mode -------------------------------------------------------------------------------

static double rotation_sigma(rsm_testbed *t, const rsm_settings *rs, const rsm_frame *a, void *arg)
{
    (void)arg;
    return rsm_rotation_sigma(&ctx, t, rs, a, 4, uniform01);
}

// test_rsm.c's flicker bound with visibility: flicker <= 1.25 sqrt(d^2 + 2 sigma^2), d the change of the exhaustive
// sum (here with the march: what the light's step changes in V as well), sigma the random error over rotations of
// the pattern (test_rsm.c derives it). The march adds no randomness of its own (its offsets are fixed per sample).
static void test_flicker(void)
{
    scene s;
    CHECK(scene_builtin("cornell", &s) == BN_OK);
    rsm_testbed t;
    CHECK(rsm_testbed_init(&t, &ctx, &s, 80, 45, 80, 0.5) == BN_OK);
    rsm_settings rs = base(80, 45, RSM_VISIBILITY_BOTH);
    rs.r_max = 0.7f;
    rsm_check_flicker(&ctx, &t, &s, &rs, rotation_sigma, NULL, "both");
    rsm_testbed_finish(&t, &ctx);
    scene_free(&s);
}

// Near-contact corners (pixels within 5 cm of another surface; every texel of a 128^2 map, F = 1) against the
// reference with visibility: test_rsm.c's bounds (L1 < 10 %, largest ratio < 1.5: no fireflies). With visibility
// the corners are where the march matters most: a box's foot hides most of the lit walls from the floor beside it.
static void test_corners(void)
{
    scene s;
    CHECK(scene_builtin("cornell", &s) == BN_OK);
    rsm_testbed t;
    CHECK(rsm_testbed_init(&t, &ctx, &s, 80, 45, 1, 0.06) == BN_OK);
    rsm_error e0;
    uint8_t *mask = rsm_contact_mask(&s, &t.rcv, 0.05);
    CHECK(mask != NULL);
    rsm_settings rs = base(80, 45, RSM_VISIBILITY_NONE);
    rs.rsm_size = 96, rs.samples = 0; // S^2 (K + 1) < 65536: llvmpipe's loop limit (rsm_gather.comp)
    rsm_frame f0, f1;
    bool ok = mask && rsm_test_render(&ctx, &t, &rs, &f0);
    rs.visibility = RSM_VISIBILITY_BOTH;
    ok = ok && rsm_test_render(&ctx, &t, &rs, &f1);
    t.visibility = true;
    ok = ok && rsm_testbed_update_reference(&t) == BN_OK;
    if (ok) {
        rsm_error e;
        rsm_compare(&s, &t.rcv, t.E_ref, &f1, 1.0, mask, &e);
        rsm_compare(&s, &t.rcv, t.E_ref, &f0, 1.0, mask, &e0);
        print_error("corners, both, F = 1, vs reference with V:", &e);
        print_error("corners, none, F = 1, vs reference with V:", &e0);
        printf("  largest ratio to the reference %.2f (none: %.2f) on %u pixels\n", e.max_ratio[RSM_REGION_ALL],
               e0.max_ratio[RSM_REGION_ALL], e.pixels[RSM_REGION_ALL]);
        CHECK(e.pixels[RSM_REGION_ALL] > 100u);
        // V is 0 or 1 and multiplies non-negative terms summed in the same order, and correctly rounded addition is
        // monotone, so no pixel can gain light from the march: no firefly can appear that the plain sum lacks
        // (test_rsm.c bounds those against the reference without visibility).
        size_t gained = 0;
        for (size_t i = 0; i < (size_t)80 * 45 * 4; i++) gained += f1.indirect[i] > f0.indirect[i];
        CHECK(gained == 0, "%zu values gained light from the march", gained);
        // Against the reference with visibility the march must do better than the plain sum, in L1 and in the
        // largest ratio (the plain sum is 7.9x where a box's foot hides the lit walls).
        CHECK(e.rel_l1[RSM_REGION_ALL] < e0.rel_l1[RSM_REGION_ALL], "%g vs %g", e.rel_l1[RSM_REGION_ALL], e0.rel_l1[RSM_REGION_ALL]);
        CHECK(e.max_ratio[RSM_REGION_ALL] < e0.max_ratio[RSM_REGION_ALL], "%g vs %g", e.max_ratio[RSM_REGION_ALL], e0.max_ratio[RSM_REGION_ALL]);
    }
    if (ok) rsm_frame_free(&f0), rsm_frame_free(&f1);
    free(mask);
    rsm_testbed_finish(&t, &ctx);
    scene_free(&s);
}

// Grazing light and thin geometry (test_rsm.c's scenes and bounds), in the shipped mode against the reference with
// visibility: the wall's error under the 5-degree sun within 15 %; the thin panel's unlit face within 10 %, mean
// ratio < 1.1 (no leak through the panel).
static void test_grazing_thin(void)
{
    for (int which = 0; which < 2; which++) {
        scene s;
        if (which == 0) rsm_scene_grazing(&s, 5.0f);
        else rsm_scene_thin(&s);
        rsm_testbed t;
        CHECK(rsm_testbed_init(&t, &ctx, &s, 80, 45, 1, 0.06) == BN_OK);
        t.visibility = true;
        CHECK(rsm_testbed_update_reference(&t) == BN_OK);
        rsm_settings rs = base(80, 45, RSM_VISIBILITY_BOTH);
        rs.rsm_size = 96, rs.samples = 0, rs.lowres = 4;
        rsm_frame f;
        if (rsm_test_render(&ctx, &t, &rs, &f)) {
            rsm_error e;
            rsm_compare(&s, &t.rcv, t.E_ref, &f, 1.0, NULL, &e);
            print_error(which ? "thin panel, both:" : "grazing light, 5 degrees, both:", &e);
            int r = RSM_REGION_WALLS;
            CHECK(e.pixels[r] > 200);
            CHECK(e.rel_l1[r] < (which ? 0.10 : 0.15), "%g", e.rel_l1[r]);
            if (which) CHECK(e.gpu_mean[r] < 1.1 * e.ref_mean[r]);
            rsm_frame_free(&f);
        }
        rsm_testbed_finish(&t, &ctx);
        scene_free(&s);
    }
}

static double t_last;
static void lap(const char *what)
{
    double now = time_now_s();
    printf("[%s: %.1f s]\n", what, now - t_last);
    t_last = now;
}

int main(void)
{
    t_last = time_now_s();
    gpu_test_init(&ctx, false);
    test_twin();
    lap("twin");
    test_unoccluded();
    lap("unoccluded");
    test_flicker();
    lap("flicker");
    test_corners();
    lap("corners");
    test_grazing_thin();
    lap("grazing, thin");
    gpu_test_finish(&ctx);
    return check_report();
}
