// Reflective shadow maps of point lights (issue 14, "Every light type"): six cube-face layers per point light
// (rsm_light_setup, shadow_cube_views at exactly 90 degrees). The scene: the built-in Cornell box with its spot
// replaced by a point light (8 cd, glTF range 3 m, so the range window is exercised), written as glTF to the test's
// scratch folder and loaded back. Checks:
//   - the faces' texel solid angles tile the sphere (closed form: 4 pi), and the shader's 2x2 Gauss rule;
//   - every RSM texel's flux factor q (read back) against range window * exact texel solid angle;
//   - the GPU gather against its C twin rsm_gather_cpu over the six layers: every texel, and the sampled pattern;
//   - the every-texel RSM indirect against the independent CPU one-bounce reference (rsm_reference, visibility
//     ignored), against the path tracer's RSM diagnostic D (one bounce, visibility ignored) and against the true one
//     bounce T = (--bounces 1) - (--bounces 0), region by region, within bounds derived below;
//   - the limits: lights beyond RSM_MAX_LAYERS layers get one warning line each and no layer.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/log.h"
#include "core/util.h"
#include "gpu_test.h"
#include "passes/path.h"
#include "passes/shadow.h"
#include "scene/build.h"
#include "support/rsm_eval.h"

#define W 64u
#define H 36u
#define NPX ((size_t)W * H)
#define S_MAP 64u
#define FLT_EPS 5.96e-8 // 2^-24, float's unit roundoff

static gpu_context ctx;

// The built-in box with a point light 0.5 m under the ceiling's centre, through a glTF file and back.
static bool point_box(scene *out)
{
    scene s;
    CHECK(scene_builtin("cornell", &s) == BN_OK);
    float cx = 0.5f * (s.bounds_min[0] + s.bounds_max[0]), cz = 0.5f * (s.bounds_min[2] + s.bounds_max[2]);
    scene_light l = scene_light_point("bulb", v3(cx, s.bounds_max[1] - 0.5f, cz), 8.0f, v3(1.0f, 0.9f, 0.8f));
    l.range = 3.0f;
    s.lights[0] = l;
    s.light_count = 1;
    const char *path = BOUNCE_TEST_TMP "/rsm_point_box.gltf";
    bool ok = scene_write_gltf(&s, path, true) == BN_OK;
    scene_free(&s);
    CHECK(ok, "write %s", path);
    ok = ok && scene_load(path, &(scene_load_opts){0}, out) == BN_OK;
    CHECK(ok, "load %s", path);
    if (!ok) return false;
    const scene_light *g = &out->lights[0];
    CHECK(out->light_count == 1 && g->type == SCENE_LIGHT_POINT && fabsf(g->intensity - 8.0f) < 1e-5f &&
              fabsf(g->range - 3.0f) < 1e-6f, "the point light survives the glTF round trip");
    return true;
}

// ---- CPU: the cube's texels ---------------------------------------------------------------------------------------

// Six faces of S x S texels at tan(fov/2) = 1 cover the sphere exactly once: sum of the closed form = 4 pi (to the
// double rounding of 6 S^2 atan2 terms). Returns the largest relative error of the shader's Gauss rule (float) against
// the closed form over a face: the q bound below rests on it.
static double test_cube_solid_angles(void)
{
    double sum = 0, worst = 0;
    for (uint32_t j = 0; j < S_MAP; j++)
        for (uint32_t i = 0; i < S_MAP; i++) {
            double e = rsm_texel_solid_angle_exact(i, j, S_MAP, 1.0);
            sum += 6 * e;
            worst = fmax(worst, fabs(rsm_texel_solid_angle((float)i, (float)j, (float)S_MAP, 1.0f) - e) / e);
        }
    printf("cube: 6 faces of %u^2 texels: solid angle %.15f (4 pi %.15f), Gauss rule worst %.2e\n", S_MAP, sum, 4 * M_PI, worst);
    CHECK(fabs(sum - 4 * M_PI) < 1e-9, "%.15f", sum);
    CHECK(fabs(rsm_frustum_solid_angle(1.0) - 4 * M_PI / 6) < 1e-12);
    // The 2x2 Gauss rule on a texel of 2/64 of the face is accurate to ~1e-6 (its error term is the 4th derivative
    // of the kernel times h^4); float rounding of its 4 terms adds ~1e-7.
    CHECK(worst < 1e-5, "%.2e", worst);
    return worst;
}

// ---- GPU: the maps and the gather ---------------------------------------------------------------------------------

static rsm_settings every_texel(void)
{
    return (rsm_settings){.width = W, .height = H, .rsm_size = S_MAP, .samples = 0, .r_max = 1.0f, .indirect_scale = 1,
                          .lowres = 1, .store_indirect = true, .pattern = RSM_PATTERN_FIXED, .filter = RSM_FILTER_NONE,
                          .direct = {.shadow_size = 256, .pcf_radius = 1}};
}

// q of every texel with geometry: the light's flux through the texel per unit colour * intensity, range window *
// solid angle (docs/rsm.md). Bound: the Gauss rule's error (measured above) plus the float arithmetic of the window
// (d from the interpolated position: a few ulps; d ln w^2 / d ln d = 8 r^4 / (1 - r^4) <= 2.3 in this box, r <= 0.7),
// 64 ulps in all.
static void check_flux_factors(const rsm_layer_cpu *maps, const scene_light *l, double gauss)
{
    double worst = 0, omega = 0;
    uint32_t texels = 0, lit = 0;
    for (uint32_t f = 0; f < 6; f++)
        for (uint32_t j = 0; j < S_MAP; j++)
            for (uint32_t i = 0; i < S_MAP; i++) {
                const float *p = maps[f].position + 4 * ((size_t)j * S_MAP + i);
                if (p[3] == 0) continue;
                texels++;
                vec3 nrm;
                float q = rsm_texel_decode(&maps[f], i, j, &nrm, NULL);
                double d[3] = {p[0] - l->position[0], p[1] - l->position[1], p[2] - l->position[2]};
                double dist = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
                double facing = nrm.x * d[0] + nrm.y * d[1] + nrm.z * d[2];
                double r = dist / l->range, w = fmin(fmax(1 - r * r * r * r, 0), 1);
                double want = facing < 0 ? w * w * rsm_texel_solid_angle_exact(i, j, S_MAP, 1.0) : 0;
                if (want == 0) {
                    CHECK(q == 0, "face %u texel %u %u: q %g, expected 0", f, i, j, q);
                    continue;
                }
                lit++;
                omega += rsm_texel_solid_angle_exact(i, j, S_MAP, 1.0);
                worst = fmax(worst, fabs(q - want) / want);
            }
    double bound = gauss + 64 * FLT_EPS;
    printf("maps: %u texels with geometry, %u lit, solid angle lit %.4f sr (of 4 pi = %.4f; the box is open at the front), "
           "q worst relative error %.2e (bound %.2e)\n", texels, lit, omega, 4 * M_PI, worst, bound);
    CHECK(lit > 6 * S_MAP * S_MAP / 2, "%u lit texels", lit);
    CHECK(worst <= bound, "q: %.2e > %.2e", worst, bound);
}

// The GPU gather against rsm_gather_cpu over the six layers, pixel by pixel. Every texel: the shader sums 6 S^2 positive
// terms in float (per layer, then over layers), so its relative error is at most n u (n = 6 S^2 = 24576, u = 2^-24:
// 1.5e-3, Higham's bound for recursive summation); the double twin's is negligible. Sampled: the same, with n = 6 N,
// except where the pattern's rotation rounds differently and a sample lands on the neighbouring texel (test_rsm.c's
// mirror allows 1 % of the values for it).
static void check_mirror(const rsm_frame *f, const rsm_layer_cpu *maps, const rsm_settings *rs, const rsm_renderer *r)
{
    float(*table)[4] = malloc(RSM_MAX_SAMPLES * sizeof *table);
    rsm_sample_table(rs->samples, table);
    uint32_t flags = rs->samples ? (rs->pattern == RSM_PATTERN_INTERLEAVED ? RSM_FLAG_INTERLEAVE : 0) : RSM_FLAG_EXHAUSTIVE;
    double norm = rs->samples ? r->norm_normalized : 1;
    double bound = (rs->samples ? 6.0 * rs->samples : 6.0 * S_MAP * S_MAP) * FLT_EPS;
    int compared = 0, off = 0;
    double worst = 0;
    for (uint32_t y = 0; y < H; y++)
        for (uint32_t x = 0; x < W; x++) {
            size_t i = (size_t)y * W + x;
            const float *al = f->albedo + 4 * i, *p = f->position + 4 * i, *nn = f->normal + 4 * i;
            if (p[3] == 0 || al[3] == 0) continue;
            double E[3];
            rsm_gather_cpu(maps, 6, (const float(*)[4])table, rs->samples, rs->r_max, norm, flags, rs->rotation_turns, x, y,
                           v3(p[0], p[1], p[2]), v3_norm(v3(nn[0], nn[1], nn[2])), E);
            for (int c = 0; c < 3; c++) {
                if (al[c] < 0.05f || !(E[c] > 1e-6)) continue;
                double rel = fabs(f->indirect[4 * i + c] / (al[c] / M_PI) - E[c]) / E[c];
                compared++;
                if (rel > bound) off++;
                else worst = fmax(worst, rel);
            }
        }
    printf("mirror, %s: %d values, %d beyond %.1e, worst inlier %.2e\n", rs->samples ? "sampled" : "every texel", compared, off,
           bound, worst);
    CHECK(compared > 1000, "%d values", compared);
    CHECK(off <= (rs->samples ? compared / 100 : 0), "%d of %d values beyond %.1e", off, compared, bound);
    free(table);
}

// One frame with settings rs; its six layers into maps (read back), r's estimator constant into *norm.
static bool render_point(rsm_testbed *t, rsm_settings rs, rsm_frame *f, rsm_layer_cpu maps[6], double gauss)
{
    rsm_renderer r;
    if (rsm_create(&ctx, &t->gs, &rs, &r) != BN_OK) {
        CHECK(false, "rsm_create");
        return false;
    }
    CHECK(r.light_count == 6 && r.rsm_lights == 1, "%u layers, %u lights", r.light_count, r.rsm_lights);
    bool ok = r.light_count == 6 && rsm_frame_render(&ctx, &r, &t->gs, &t->env, &t->cam, f) == BN_OK;
    CHECK(ok, "frame");
    for (uint32_t k = 0; ok && k < 6; k++) ok = rsm_layer_read(&ctx, &r, k, &maps[k]) == BN_OK;
    if (ok) {
        CHECK(rsm_frame_nonfinite(f) == 0);
        if (gauss >= 0) check_flux_factors(maps, &t->s->lights[0], gauss);
        check_mirror(f, maps, &rs, &r);
    }
    rsm_destroy(&ctx, &r);
    return ok;
}

// ---- against the references ----------------------------------------------------------------------------------------

// The every-texel RSM's discretisation (texel footprint, the near-contact clamp), per region (floor, ceiling, walls,
// boxes): test_rsm.c's bounds on the relative L1 error against the CPU reference for the spot at S = 128, whose
// texels subtend 2 tan(58.5 deg) / 128 = 0.026 rad at the map's centre; a cube face's at S = 64 subtend 2 / 64 =
// 0.031 rad, the same scale. A region's mean ratio is off by at most its L1 error.
static const double disc_bound[4] = {0.065, 0.005, 0.025, 0.06};

// One path-traced image (radiance, 3 per pixel) and its variance layer (s^2 / n per pixel and channel).
static bool path_image(rsm_testbed *t, path_mode mode, int bounces, uint32_t spp, double *L, double *var)
{
    path_settings set = {.bounces = bounces, .seed = 7, .mode = mode, .strategy = PATH_STRATEGY_MIS, .env_scale = 1.0f};
    path_tracer pt;
    if (path_tracer_create(&ctx, t->s, NULL, &t->cam, &set, &pt) != BN_OK) {
        CHECK(false, "path_tracer_create");
        return false;
    }
    image mean = {0};
    float *v = NULL;
    bool ok = path_tracer_add_samples(&ctx, &pt, spp) == BN_OK && path_tracer_read(&ctx, &pt, &mean, &v) == BN_OK;
    path_tracer_destroy(&ctx, &pt);
    CHECK(ok, "path tracing (mode %d, bounces %d)", (int)mode, bounces);
    for (size_t i = 0; ok && i < NPX; i++)
        for (int c = 0; c < 3; c++) L[3 * i + c] = mean.px[4 * i + c], var[3 * i + c] = v[3 * i + c];
    image_free(&mean);
    free(v);
    return ok;
}

// Region of every pixel whose ray-cast receiver is the surface the G-buffer sees (position within 1e-3 of the camera
// distance, normal within 25 degrees, as rsm_compare); 0xff elsewhere.
static void pixel_regions(rsm_testbed *t, const rsm_frame *f, uint8_t *reg)
{
    rsm_receivers rcv;
    memset(reg, 0xff, NPX);
    if (rsm_receivers_from_camera(t->s, &t->bvh, &t->cam, &rcv) != BN_OK) {
        CHECK(false, "receivers");
        return;
    }
    for (size_t i = 0; i < NPX; i++) {
        if (rcv.surface[i] < 0) continue;
        int r = rsm_region_of_surface(t->s, rcv.surface[i]);
        const float *p = f->position + 4 * i, *n = f->normal + 4 * i;
        const double *q = rcv.position + 3 * i, *rn = rcv.normal + 3 * i;
        double d2 = 0, c2 = 0, dot = 0, nn = 0;
        for (int k = 0; k < 3; k++)
            d2 += (p[k] - q[k]) * (p[k] - q[k]), c2 += (q[k] - rcv.camera[k]) * (q[k] - rcv.camera[k]), dot += n[k] * rn[k],
                nn += n[k] * n[k];
        if (r <= RSM_REGION_BOXES && p[3] != 0 && f->albedo[4 * i + 3] != 0 && d2 <= 1e-6 * c2 && dot >= 0.9 * sqrt(nn))
            reg[i] = (uint8_t)r;
    }
    rsm_receivers_free(&rcv);
}

// The every-texel indirect light against: the CPU reference (same quantity, no noise: the discretisation alone), the
// path tracer's diagnostic D (same quantity, noise sigma_D) and the true one bounce T (noise sigma_T, and RSM's known
// bias: it ignores the visibility of the indirect segment, so it can only add light, by the factor D / T that the path
// tracer measures itself). Region means; 4 sigma: a false failure once in 16000 comparisons.
static void test_against_references(rsm_testbed *t, const rsm_frame *f)
{
    rsm_error e;
    rsm_compare(t->s, &t->rcv, t->E_ref, f, 1.0, NULL, &e);
    uint8_t *reg = malloc(NPX);
    double *D = malloc(3 * NPX * sizeof(double)), *vD = malloc(3 * NPX * sizeof(double));
    double *B1 = malloc(3 * NPX * sizeof(double)), *v1 = malloc(3 * NPX * sizeof(double));
    double *B0 = malloc(3 * NPX * sizeof(double)), *v0 = malloc(3 * NPX * sizeof(double));
    pixel_regions(t, f, reg);
    bool ok = path_image(t, PATH_MODE_RSM_DIAGNOSTIC, 1, 512, D, vD) && path_image(t, PATH_MODE_FULL, 1, 512, B1, v1) &&
              path_image(t, PATH_MODE_FULL, 0, 2, B0, v0);
    for (int r = 0; ok && r <= RSM_REGION_BOXES; r++) {
        double sr = 0, sd = 0, sdv = 0, st = 0, stv = 0;
        uint32_t px = 0;
        for (size_t i = 0; i < NPX; i++) {
            if (reg[i] != r) continue;
            px++;
            for (int c = 0; c < 3; c++) {
                size_t k = 3 * i + c;
                sr += f->indirect[4 * i + c], sd += D[k], sdv += vD[k], st += B1[k] - B0[k], stv += v1[k] + v0[k];
            }
        }
        double ref = e.gpu_mean[r] / e.ref_mean[r], rD = sr / sd, rT = sr / st, sD = sqrt(sdv) / sd, sT = sqrt(stv) / st;
        printf("%-8s %4u px: RSM / CPU reference %.4f (L1 %.4f), RSM / D %.4f (sigma %.4f), RSM / T %.4f (sigma %.4f), "
               "visibility bias D / T %.3f\n", rsm_region_names[r], px, ref, e.rel_l1[r], rD, sD, rT, sT, sd / st);
        CHECK(px > 50 && e.pixels[r] > 10, "%s: %u pixels, %u reference pixels", rsm_region_names[r], px, e.pixels[r]);
        CHECK(e.rel_l1[r] <= disc_bound[r], "%s: L1 %.4f against the CPU reference > %.3f", rsm_region_names[r], e.rel_l1[r],
              disc_bound[r]);
        CHECK(fabs(rD - 1) <= disc_bound[r] + 4 * sD, "%s: RSM / D = %.4f", rsm_region_names[r], rD);
        CHECK(rT >= 1 - disc_bound[r] - 4 * sT, "%s: RSM / T = %.4f below 1: RSM ignores visibility, it cannot lose light",
              rsm_region_names[r], rT);
        CHECK(fabs(rT - sd / st) <= (disc_bound[r] + 4 * sD) * sd / st + 4 * sT * rT, "%s: RSM / T %.4f, D / T %.4f",
              rsm_region_names[r], rT, sd / st);
    }
    CHECK(ok, "path renders");
    uint32_t bad = 0;
    for (size_t k = 0; ok && k < 3 * NPX; k++) bad += v0[k] != 0;
    CHECK(bad == 0, "the bounces-0 image (one shadow ray to the point light per pixel centre) has %u noisy values", bad);
    free(reg), free(D), free(vD), free(B1), free(v1), free(B0), free(v0);
}

// Lights beyond the layer budget: 4 point lights fill RSM_MAX_LAYERS = 24 layers, a fifth gets one warning and none.
static void test_limits(void)
{
    scene_builder b;
    scene_builder_init(&b, "rsm-point-limits");
    scene_material m = scene_material_diffuse("floor", 0.5f, 0.5f, 0.5f);
    int mat = scene_builder_add_material(&b, &m);
    scene_builder_add_quad(&b, "floor", mat, v3(-1, 0, 1), v3(2, 0, 0), v3(0, 0, -2), 1, 1);
    _Static_assert(RSM_MAX_LAYERS / 6 == 4, "the test fills the layers with 4 point lights");
    for (int k = 0; k < 5; k++) {
        scene_light l = scene_light_point("bulb", v3(-0.8f + 0.4f * (float)k, 1, 0), 2.0f, v3(1, 1, 1));
        scene_builder_add_light(&b, &l);
    }
    scene s;
    scene_builder_finish(&b, &s);
    gpu_scene gs;
    CHECK(gpu_scene_create(&ctx, &s, &gs) == BN_OK);
    int warns = log_warn_count();
    rsm_settings rs = every_texel();
    rs.rsm_size = 16;
    rsm_renderer r;
    CHECK(rsm_create(&ctx, &gs, &rs, &r) == BN_OK);
    CHECK(log_warn_count() == warns + 1, "%d warnings", log_warn_count() - warns);
    CHECK(r.light_count == RSM_MAX_LAYERS && r.rsm_lights == 4, "%u layers, %u lights", r.light_count, r.rsm_lights);
    for (uint32_t k = 0; k < r.light_count; k++) CHECK(r.light_index[k] == (int)(k / 6));
    rsm_destroy(&ctx, &r);
    gpu_scene_destroy(&ctx, &gs);
    scene_free(&s);
}

int main(void)
{
    double gauss = test_cube_solid_angles();
    gpu_test_init(&ctx, false);
    scene s;
    if (point_box(&s)) {
        rsm_testbed t;
        // The CPU reference at one pixel of every 2 x 2 cell, 4 cm cells (test_rsm.c's exhaustive test takes 6 cm).
        if (rsm_testbed_init(&t, &ctx, &s, W, H, 2, 0.04) == BN_OK) {
            rsm_frame f;
            rsm_layer_cpu maps[6];
            rsm_settings rs = every_texel();
            if (render_point(&t, rs, &f, maps, gauss)) {
                test_against_references(&t, &f);
                for (int k = 0; k < 6; k++) rsm_layer_free(&maps[k]);
                rsm_frame_free(&f);
            }
            rs.samples = 64, rs.r_max = 0.5f, rs.rotation_turns = 0.3f;
            if (render_point(&t, rs, &f, maps, -1)) {
                for (int k = 0; k < 6; k++) rsm_layer_free(&maps[k]);
                rsm_frame_free(&f);
            }
            rsm_testbed_finish(&t, &ctx);
        } else {
            CHECK(false, "test bed");
        }
        scene_free(&s);
    }
    test_limits();
    gpu_test_finish(&ctx);
    return check_report();
}
