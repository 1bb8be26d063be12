// PRT glossy transport of the glTF BRDF with KHR_materials_anisotropy (prt/prt_glossy_gltf.h "Anisotropy"):
//  1. the anisotropic tables at strength 0 against the isotropic ones, and the anisotropic estimator on them against
//     the isotropic estimator (to rounding: the same integral by another quadrature and another rotation);
//  2. one anisotropic vertex's order-5 matrix against a brute-force double integral over both hemispheres in the
//     anisotropy's own frame (bg_eval, no table, no Monte Carlo, no SH rotation); the isotropic matrix is far from it;
//  3. the vertex direction from the tangent, its handedness, the rotation and the subdivided mesh's tangents;
//  4. the GPU bake against its C twin on a small scene of an anisotropic and an isotropic material (lavapipe,
//     validation), and a scene with strength 0 baked bit for bit as without the extension;
//  5. PRT against the path tracer (--brdf gltf, bounces 0) on a built-in anisotropic floor under the sky: anisotropic
//     PRT is closer to it than isotropic PRT by more than the reference's noise.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "brdf_gltf.h"
#include "gpu_test.h"
#include "image/envmap.h"
#include "passes/path.h"
#include "passes/prt_gltf_bake.h"
#include "passes/prt_render.h"
#include "scene/build.h"
#include "support/gltf_brute.h"
#include "support/path_bed.h"

#define ORDER 5
#define NK (ORDER * ORDER)
#define ROUGH 0.625f          // on the roughness grid (20 / 32): one table; the outgoing grid's smallest (64 x 128)
#define STRENGTH 1.0f         // strength^2 = 1, the strength grid's last node: one table
#define METAL 0.5f
static const float BASE[3] = {0.8f, 0.5f, 0.2f};

static gpu_context ctx;

// The test's material for the brute-force integral (support/gltf_brute.h), its anisotropy along the frame's x axis.
static bg_material brute_material(float strength)
{
    return (bg_material){.base = BG_V3(BASE[0], BASE[1], BASE[2]), .metallic = METAL, .roughness = ROUGH, .anisotropy = strength, .aniso_cos = 1};
}

static void unit(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int c = 0; c < 3; c++) v[c] /= l;
}

// The linear interpolations' error in mu and phi, integrated as the estimator sees it: at a node the error is
// h^2/8 |G''| (h^2 G'' from the second differences of the nodes, periodic in phi), the largest over phi, entries and
// corners (the bake's corner mix is convex: (1-m)(1-b), m(1-b), (1-m)b, mb); |dM_ji| <= int mu |Y_i| |dG| dw <=
// 1.5 x 2 pi sum_k mu_k e_k / MU (max|Y_i| taken as 1.5). Also the largest |G|.
static double interpolation_error(const prt_gltf_alobe *t, double *gmax)
{
    double bound = 0;
    *gmax = 0;
    for (int k = 0; k < PRT_GLTF_MU; k++) {
        double e = 0;
        for (int c = 0; c < 4; c++)
            for (int j = 0; j < PRT_GLTF_PHI; j++)
                for (int q = 0; q < NK; q++) {
                    double g = t->g[c][k][j][q];
                    *gmax = fmax(*gmax, fabs(g));
                    double gp = t->g[c][k][(j + 1) % PRT_GLTF_PHI][q], gm = t->g[c][k][(j + PRT_GLTF_PHI - 1) % PRT_GLTF_PHI][q];
                    e = fmax(e, fabs(gp - 2 * g + gm) / 8);
                    int k1 = k == 0 ? 1 : k == PRT_GLTF_MU - 1 ? PRT_GLTF_MU - 2 : k; // the end nodes: their neighbour's
                    e = fmax(e, fabs(t->g[c][k1 + 1][j][q] - 2 * t->g[c][k1][j][q] + t->g[c][k1 - 1][j][q]) / 8);
                }
        bound += (k + 0.5) / PRT_GLTF_MU * e / PRT_GLTF_MU;
    }
    return 1.5 * 2 * M_PI * bound;
}

// 1. Strength 0: G'(mu, phi_k) = G0(mu) for every phi node (the builder's full quadrature and m < 0 parts against
// the isotropic one: the same midpoint points mirrored, so equal but for bg_eval's float rounding of the rotated l, v:
// a few ulps (2^-23) of each vector, amplified about 4x through D ~ 1/q^2 and the half vector, some 20 ulps = 2.4e-6
// of each f, so at most that of the largest entry; 1e-5 allows 4x), and the
// anisotropic estimator on the tables copied from the isotropic ones = the isotropic estimator at any psi (the pair
// rotation with zero sine parts is the isotropic rule; bound 1e-12 relative, double rounding of a few thousand terms).
static void check_strength_zero(void)
{
    prt_gltf_lobe *iso = malloc(sizeof *iso);
    prt_gltf_alobe *a0 = malloc(sizeof *a0), *copy = malloc(sizeof *copy);
    prt_gltf_lobe_build(ROUGH, ORDER, true, iso);
    prt_gltf_alobe_build(ROUGH, 0, ORDER, true, a0);
    prt_gltf_alobe_from_iso(iso, copy);
    double worst = 0, largest = 0;
    for (int c = 0; c < 4; c++)
        for (int k = 0; k < PRT_GLTF_MU; k++)
            for (int j = 0; j < PRT_GLTF_PHI; j++)
                for (int q = 0; q < NK; q++) {
                    largest = fmax(largest, fabs(iso->g[c][k][q]));
                    worst = fmax(worst, fabs(a0->g[c][k][j][q] - iso->g[c][k][q]));
                }
    printf("strength 0: anisotropic table vs isotropic: worst %.3g (largest entry %.3g)\n", worst, largest);
    CHECK(worst <= 1e-5 * largest && largest > 0.1, "strength-0 table differs from the isotropic one by %.3g", worst);
    double n[3] = {0.3, -0.4, 0.85};
    unit(n);
    prt_mesh m;
    rt_bvh bvh;
    gltf_one_triangle(n, NULL, &m, &bvh);
    prt_settings s;
    prt_settings_default(&s, PRT_GLOSSY);
    s.order = ORDER, s.rays = 256;
    float mat[5] = {BASE[0], BASE[1], BASE[2], METAL, ROUGH}, an[2] = {0, 1.1f};
    size_t ne = NK * NK * 3;
    double *a = malloc(sizeof(double) * ne), *b = malloc(sizeof(double) * ne), d = 0, big = 0;
    const prt_gltf_alobe *tab[4] = {copy, NULL, NULL, NULL};
    const double tw[4] = {1, 0, 0, 0};
    prt_gltf_bake_vertex(&m, &bvh, &s, mat, iso, 0, a);
    prt_gltf_bake_vertex_aniso(&m, &bvh, &s, mat, an, tab, tw, 0, b);
    for (size_t e = 0; e < ne; e++) d = fmax(d, fabs(a[e] - b[e])), big = fmax(big, fabs(a[e]));
    printf("strength 0: anisotropic estimator vs isotropic: worst %.3g (largest entry %.3g)\n", d, big);
    CHECK(d <= 1e-12 * big && big > 0.1, "the anisotropic estimator at strength 0 differs by %.3g", d);
    rt_bvh_finish(&bvh);
    prt_mesh_free(&m);
    free(iso), free(a0), free(copy), free(a), free(b);
}

// 2. One anisotropic vertex against the brute-force integral. psi = 0.7 from the bake frame's t (prt_gltf_frame).
static void check_matrix(void)
{
    double n[3] = {0.3, -0.4, 0.85}, t[3], b[3], psi = 0.7, dir[3];
    unit(n);
    prt_gltf_frame(n, t, b);
    for (int c = 0; c < 3; c++) dir[c] = cos(psi) * t[c] + sin(psi) * b[c];
    size_t ne = NK * NK * 3;
    double *ref = malloc(sizeof(double) * ne), *coarse = malloc(sizeof(double) * ne), *iso = malloc(sizeof(double) * ne),
           *sum = calloc(ne, sizeof(double)), *sum2 = calloc(ne, sizeof(double)), *one = malloc(sizeof(double) * ne);
    gltf_brute_matrix(ORDER, n, dir, brute_material(STRENGTH), 24, ref);
    gltf_brute_matrix(ORDER, n, dir, brute_material(STRENGTH), 12, coarse);
    gltf_brute_matrix(ORDER, n, dir, brute_material(0), 12, iso); // the isotropic material's matrix (coarse: it only has to be far)
    prt_mesh m;
    rt_bvh bvh;
    gltf_one_triangle(n, NULL, &m, &bvh);
    prt_gltf_alobe *tb = malloc(sizeof *tb);
    prt_gltf_alobe_build(ROUGH, STRENGTH, ORDER, false, tb); // the plain projection: what the brute force integrates
    double gmax, interp = interpolation_error(tb, &gmax);
    int idx[4];
    double tw[4];
    prt_gltf_aniso_tables_of(ROUGH, STRENGTH, idx, tw);
    int nz = 0;
    for (int t = 0; t < 4; t++) nz += tw[t] != 0;
    CHECK(nz == 1 && tw[0] + tw[1] + tw[2] + tw[3] == 1, "roughness %.3f, strength^2 %.2f are grid nodes: one table (weights %g %g %g %g)",
          ROUGH, STRENGTH * STRENGTH, tw[0], tw[1], tw[2], tw[3]);
    const prt_gltf_alobe *tab[4] = {tb, tb, tb, tb};
    const int seeds = 6;
    prt_settings s;
    prt_settings_default(&s, PRT_GLOSSY);
    s.order = ORDER, s.rays = 4096;
    float mat[5] = {BASE[0], BASE[1], BASE[2], METAL, ROUGH}, an[2] = {STRENGTH, (float)psi};
    for (int k = 0; k < seeds; k++) {
        s.seed = 11 + (uint64_t)k;
        prt_gltf_bake_vertex_aniso(&m, &bvh, &s, mat, an, tab, tw, 0, one);
        for (size_t e = 0; e < ne; e++) sum[e] += one[e], sum2[e] += one[e] * one[e];
    }
    // Tolerance per entry (test_prt_gltf.c's, the strength and roughness on grid nodes so no grid interpolation):
    // 4 standard errors of the seeds' mean; the tables' interpolation in mu and phi (interpolation_error); the
    // reference's midpoint rule, |fine - coarse| (3 x its h^2 estimate).
    double worst = 0, worst_tol = 0, largest = 0, iso_far = 0;
    int bad = 0;
    for (size_t e = 0; e < ne; e++) {
        double mean = sum[e] / seeds, var = fmax(0, (sum2[e] - seeds * mean * mean) / (seeds - 1));
        double tol = 4 * sqrt(var / seeds) + interp + fabs(ref[e] - coarse[e]) + 1e-6;
        double err = fabs(mean - ref[e]);
        largest = fmax(largest, fabs(ref[e]));
        iso_far = fmax(iso_far, fabs(iso[e] - ref[e]));
        if (err > worst) worst = err, worst_tol = tol;
        if (err > tol && bad++ < 5)
            printf("entry %zu (j %zu i %zu ch %zu): bake %.6f ref %.6f tol %.2e\n", e, e / 3 / NK, e / 3 % NK, e % 3, mean, ref[e], tol);
    }
    printf("anisotropic glTF glossy matrix, order %d, roughness %.2f, strength %.3f, metallic %.2f: worst |bake - reference| %.3e "
           "(its tolerance %.3e), largest entry %.4f, table interpolation bound %.2e; the isotropic material's matrix is up to %.3e off\n",
           ORDER, ROUGH, STRENGTH, METAL, worst, worst_tol, largest, interp, iso_far);
    CHECK(bad == 0, "%d of %zu matrix entries outside their tolerance", bad, ne);
    // The interpolation bound is loose (second differences at grazing mu, where the lobe changes fastest), so the
    // check's power is shown on the measured error: the isotropic material's matrix is 10x further from the reference.
    CHECK(largest > 0.1 && iso_far > 10 * worst, "the check sees the anisotropy (isotropic matrix %.3g off, the bake %.3g)", iso_far, worst);
    rt_bvh_finish(&bvh);
    prt_mesh_free(&m);
    free(tb), free(ref), free(coarse), free(iso), free(sum), free(sum2), free(one);
}

// A floor quad (tangent +x, or w = -1: the mirrored frame) of material strength/rotation, roughness r, metallic 1.
static void floor_scene(scene *out, float strength, float rotation, float r, float w, int div)
{
    scene_builder bd;
    scene_builder_init(&bd, "aniso-floor");
    scene_material a = scene_material_diffuse("aniso", 0.9f, 0.8f, 0.7f);
    a.roughness = r, a.metallic = 1, a.anisotropy_strength = strength, a.anisotropy_rotation = rotation;
    int ma = scene_builder_add_material(&bd, &a);
    scene_builder_add_quad(&bd, "floor", ma, v3(-1, 0, 1), v3(2, 0, 0), v3(0, 0, -2), div, div);
    scene_builder_finish(&bd, out);
    out->tangents = malloc(sizeof(float) * 4 * out->vertex_count);
    for (uint32_t v = 0; v < out->vertex_count; v++) memcpy(out->tangents + 4 * v, (const float[4]){1, 0, 0, w}, sizeof(float) * 4);
}

// 3. The direction: the rotation turns the tangent (1, 0, 0) towards the bitangent w n x t (n = +y: n x t = -z), so
// the world direction is (cos r, 0, -w sin r); psi is its angle in the bake frame; a subdivided mesh keeps the tangents.
static void check_direction(void)
{
    for (int k = 0; k < 2; k++) {
        float w = k ? -1.0f : 1.0f, rot = 0.4f;
        scene sc;
        floor_scene(&sc, 0.6f, rot, 0.5f, w, 1);
        prt_mesh m;
        BN_CHECK(prt_mesh_build(&sc, 0.3f, 0, &m) == BN_OK);
        CHECK(m.tangents != NULL && m.vertex_count > 4, "the subdivided bake mesh has tangents (%u vertices)", m.vertex_count);
        float *an = malloc(sizeof(float) * PRT_GLTF_ANISO_FLOATS * m.vertex_count);
        BN_CHECK(prt_gltf_vertex_aniso(&sc, &m, an) == BN_OK);
        double worst = 0;
        for (uint32_t v = 0; v < m.vertex_count; v++) {
            double n[3] = {m.normals[3 * v], m.normals[3 * v + 1], m.normals[3 * v + 2]}, t[3], b[3];
            prt_gltf_frame(n, t, b);
            double a[3] = {cos(rot), 0, -w * sin(rot)}, psi = atan2(a[0] * b[0] + a[1] * b[1] + a[2] * b[2], a[0] * t[0] + a[1] * t[1] + a[2] * t[2]);
            double d = fabs(remainder(an[2 * v + 1] - psi, 2 * M_PI));
            worst = fmax(worst, fmax(d, fabs(an[2 * v] - 0.6)));
        }
        CHECK(worst < 1e-5, "handedness %+.0f: the vertices' (strength, psi) off by %.3g", w, worst);
        free(an);
        prt_mesh_free(&m);
        scene_free(&sc);
    }
}

// 4. GPU against the C twin: a floor (anisotropic, roughness 0.78 and strength^2 0.3: off both grids, four tables)
// under an isotropic sphere (shadows), order 4, 64 rays. Tolerance as test_prt_gltf_gpu.c derives it (float sums,
// float tables, GPU transcendentals), with the phi interpolation's slope added to the direction term (|dG/dphi| <=
// 2 G PHI / pi per radian: 5 G) and psi's float cos / sin (1e-7); grazing-visibility flips counted (at most 2 %).
static bn_result bake(const scene *sc, const prt_settings *s, bool gpu, prt_data *out)
{
    prt_mesh m;
    bn_result r = prt_mesh_build(sc, 0, 0, &m);
    if (!r) r = gpu ? prt_gltf_gpu_bake(&ctx, sc, &m, s, 0, out) : prt_gltf_bake(sc, &m, s, 0, out);
    prt_mesh_free(&m);
    return r;
}

static void check_gpu_twin(void)
{
    const int order = 4;
    scene sc;
    scene_builder bd;
    scene_builder_init(&bd, "aniso-twin");
    scene_material a = scene_material_diffuse("floor", 0.9f, 0.5f, 0.2f), b = scene_material_diffuse("ball", 0.7f, 0.7f, 0.8f);
    a.roughness = 0.78f, a.metallic = 0.3f, a.anisotropy_strength = sqrtf(0.3f), a.anisotropy_rotation = 0.5f;
    b.roughness = 0.8f, b.metallic = 1;
    int ma = scene_builder_add_material(&bd, &a), mb = scene_builder_add_material(&bd, &b);
    scene_builder_add_quad(&bd, "floor", ma, v3(-2, 0, 2), v3(4, 0, 0), v3(0, 0, -4), 8, 8);
    scene_builder_add_uv_sphere(&bd, "ball", mb, m4_translate(v3(0, 0.6f, 0)), 0.5f, 12, 6);
    scene_builder_finish(&bd, &sc);
    sc.tangents = malloc(sizeof(float) * 4 * sc.vertex_count);
    for (uint32_t v = 0; v < sc.vertex_count; v++) memcpy(sc.tangents + 4 * v, (const float[4]){0.8f, 0, 0.6f, 1}, sizeof(float) * 4);
    prt_settings s;
    prt_settings_default(&s, PRT_GLOSSY);
    s.order = order, s.rays = 64, s.max_edge_m = 0;
    prt_data g, c;
    BN_CHECK(bake(&sc, &s, true, &g) == BN_OK && bake(&sc, &s, false, &c) == BN_OK);
    CHECK(g.settings.brdf_key == c.settings.brdf_key, "the GPU bake keys the cache as the CPU bake does");
    // G: the largest table entry, taken from the isotropic tables of the two materials' roughnesses (an anisotropic
    // lobe of the same alpha_b has alpha_t >= alpha_b, so D's peak 1 / (pi alpha_t alpha_b) and its table are lower).
    double G = 0;
    prt_gltf_lobe *lobe = malloc(sizeof *lobe);
    const float rough[2] = {a.roughness, b.roughness};
    for (int k = 0; k < 2; k++) {
        prt_gltf_lobe_for(rough[k], order, true, lobe);
        for (int c = 0; c < 4; c++)
            for (int i = 0; i < PRT_GLTF_MU; i++)
                for (int q = 0; q < PRT_GLTF_MAX_NK; q++) G = fmax(G, fabs(lobe->g[c][i][q]));
    }
    free(lobe);
    double Y = 0.85, eps = 0x1p-24;
    double tol = 2 * 3 * M_PI * G * Y * ((63 + s.rays / 64.0 + 8) * eps + (133 + 5) * 1e-6 + 1e-7);
    size_t ng = prt_glossy_floats(order, 3);
    uint32_t flips = 0, aniso_v = 0;
    double worst = 0, largest = 0;
    for (uint32_t v = 0; v < g.mesh.vertex_count; v++) {
        double d = 0;
        aniso_v += g.mesh.surfaces[0].first_vertex <= v && v < g.mesh.surfaces[0].first_vertex + g.mesh.surfaces[0].vertex_count;
        for (size_t e = 0; e < ng; e++) {
            d = fmax(d, fabs((double)g.glossy[v * ng + e] - c.glossy[v * ng + e]));
            largest = fmax(largest, fabs(c.glossy[v * ng + e]));
        }
        if (d > tol) flips++;
        else worst = fmax(worst, d);
    }
    double frac = (double)flips / g.mesh.vertex_count;
    printf("anisotropic glTF glossy, order %d, %u rays, %u vertices (%u anisotropic): GPU vs CPU twin: %u beyond %.2g (%.2f %%), the "
           "rest by <= %.2g (largest entry %.3f)\n", order, s.rays, g.mesh.vertex_count, aniso_v, flips, tol, 100 * frac, worst, largest);
    CHECK(aniso_v >= 81 && frac <= 0.02, "%u of %u vertices differ beyond the tolerance", flips, g.mesh.vertex_count);
    CHECK(largest > 100 * tol, "the transport is not trivial against the tolerance (largest %.3g)", largest);
    prt_data_free(&g);
    prt_data_free(&c);
    // Strength 0 with a rotation: every vertex takes the isotropic path, the bake equals the one without the
    // extension bit for bit, and so does the cache key.
    sc.materials[ma].anisotropy_strength = 0;
    BN_CHECK(bake(&sc, &s, false, &g) == BN_OK);
    sc.materials[ma].anisotropy_rotation = 0;
    free(sc.tangents), sc.tangents = NULL;
    BN_CHECK(bake(&sc, &s, false, &c) == BN_OK);
    CHECK(memcmp(g.glossy, c.glossy, sizeof(float) * ng * g.mesh.vertex_count) == 0 && g.settings.brdf_key == c.settings.brdf_key,
          "strength 0: the bake and its key are those without anisotropy, bit for bit");
    prt_data_free(&g);
    prt_data_free(&c);
    scene_free(&sc);
}

// 5. PRT against the path tracer on the floor (strength 1, roughness 0.625: one table; metallic 1) under
// the sun-less sky, both --brdf gltf with no bounces (nothing occludes the floor), a perspective camera over it:
// the mean relative luminance error over the floor's pixels of anisotropic PRT and of isotropic PRT (the same floor
// with the anisotropy removed, what the bake did before) against the path tracer's mean. The check: anisotropic PRT
// is closer by more than 3 x the reference's noise (mean sigma / mean over the pixels: E|e| <= sigma per pixel, so
// noise moves either MRE by at most that much).
#define PW 48
#define PH 36
#define PATH_SPP 64
static void prt_render_image(const prt_data *d, gpu_scene *gs, gpu_environment *env, const render_camera *cam, float *out)
{
    prt_renderer pr;
    sh_coeffs light;
    BN_CHECK(prt_lighting_project(&ctx, env, ORDER, &light) == BN_OK);
    BN_CHECK(prt_renderer_create(&ctx, d, &(prt_render_settings){.width = PW, .height = PH, .shading = PRT_SHADING_VERTEX, .order = ORDER,
                                                                .timer_slots = 1, .gltf = true}, &pr) == BN_OK);
    prt_renderer_set_lighting(&pr, &light);
    VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.prt_aniso");
    gpu_timer_frame_begin(&ctx, &pr.timer, cmd);
    prt_record(&ctx, cmd, &pr, gs, env, cam);
    bn_result r = gpu_cmd_submit_wait(&ctx, cmd, NULL);
    gpu_timer_collect(&ctx, &pr.timer);
    if (!r) r = gpu_image_readback(&ctx, &pr.hdr, 0, out, (size_t)PW * PH * 16);
    CHECK(r == BN_OK, "prt render");
    prt_renderer_destroy(&ctx, &pr);
}

static double lum(const float *p) { return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]; }

static void check_vs_path(void)
{
    scene sc;
    floor_scene(&sc, 1.0f, 0.3f, 0.625f, 1, 16);
    image env;
    BN_CHECK(envmap_open("sky:sun=0", 128, &env) == BN_OK);
    render_camera cam;
    camera_look_at(&cam, v3(0.3f, 0.9f, 1.9f), v3(0, 0, -0.2f), 0.9f, PW, PH, 0.1f, 20);
    path_settings set = {.bounces = 0, .strategy = PATH_STRATEGY_MIS, .env_scale = 1, .seed = 3, .gltf = true};
    result p;
    BN_CHECK(path_bed_render(&ctx, &sc, &env, &cam, &set, PATH_SPP, &p));
    prt_settings s;
    prt_settings_default(&s, PRT_GLOSSY);
    s.order = ORDER, s.rays = 256, s.max_edge_m = 0;
    prt_data da, di;
    BN_CHECK(bake(&sc, &s, false, &da) == BN_OK);
    sc.materials[0].anisotropy_strength = 0;
    BN_CHECK(bake(&sc, &s, false, &di) == BN_OK);
    gpu_scene gs;
    gpu_environment genv;
    BN_CHECK(gpu_scene_create(&ctx, &sc, &gs) == BN_OK && gpu_environment_create(&ctx, &env, 1, &genv) == BN_OK);
    float *ia = malloc(sizeof(float) * 4 * PW * PH), *ii = malloc(sizeof(float) * 4 * PW * PH);
    prt_render_image(&da, &gs, &genv, &cam, ia);
    prt_render_image(&di, &gs, &genv, &cam, ii);
    double ea = 0, ei = 0, noise = 0;
    int n = 0;
    for (uint32_t y = 0; y < PH; y++)
        for (uint32_t x = 0; x < PW; x++) {
            vec3 o, d;
            camera_pixel_ray(&cam, x + 0.5f, y + 0.5f, &o, &d);
            float t = d.y < 0 ? -o.y / d.y : -1;
            vec3 h = v3_add(o, v3_scale(d, t));
            if (!(t > 0 && fabsf(h.x) < 0.95f && fabsf(h.z) < 0.95f)) continue; // the floor, off its edges
            size_t i = (size_t)y * PW + x;
            double ref = lum(p.mean.px + 4 * i);
            if (!(ref > 1e-4)) continue;
            ea += fabs(lum(ia + 4 * i) - ref) / ref, ei += fabs(lum(ii + 4 * i) - ref) / ref;
            noise += sqrt(0.2126 * 0.2126 * p.var[3 * i] + 0.7152 * 0.7152 * p.var[3 * i + 1] + 0.0722 * 0.0722 * p.var[3 * i + 2]) / ref;
            n++;
        }
    ea /= n ? n : 1, ei /= n ? n : 1, noise /= n ? n : 1;
    printf("anisotropic floor under the sky, %d floor pixels, path %u spp (noise %.2f %%): MRE anisotropic PRT %.2f %%, isotropic PRT "
           "%.2f %%\n", n, PATH_SPP, 100 * noise, 100 * ea, 100 * ei);
    CHECK(n > PW * PH / 4 && ea + 3 * noise < ei, "anisotropic PRT (%.2f %%) is not closer to the path tracer than isotropic PRT "
          "(%.2f %%) by 3 x the noise (%.2f %%)", 100 * ea, 100 * ei, 100 * noise);
    free(ia), free(ii);
    gpu_environment_destroy(&ctx, &genv);
    gpu_scene_destroy(&ctx, &gs);
    prt_data_free(&da), prt_data_free(&di);
    result_free(&p);
    image_free(&env);
    scene_free(&sc);
}

int main(int argc, char **argv)
{
    setvbuf(stdout, NULL, _IOLBF, 0);
    const char *only = argc > 1 ? argv[1] : ""; // a part's name runs it alone (debugging)
    if (!*only || !strcmp(only, "zero")) check_strength_zero();
    if (!*only || !strcmp(only, "matrix")) check_matrix();
    if (!*only || !strcmp(only, "direction")) check_direction();
    if (!*only || !strcmp(only, "gpu") || !strcmp(only, "path")) {
        gpu_test_init(&ctx, true);
        if (strcmp(only, "path")) check_gpu_twin();
        if (strcmp(only, "gpu")) check_vs_path();
        gpu_test_finish(&ctx);
    }
    return check_report();
}
