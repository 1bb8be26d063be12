// PRT glossy transport of the glTF BRDF (prt/prt_glossy_gltf.h) against a brute-force double integral, for one
// tilted normal and one coloured, half-metallic material, with no occluder:
//     M_ji = int_H dw int_H do Y_i(w) (n.w) f(w, o) Y_j(o)
// by the midpoint rule in (theta, phi) over both hemispheres, in a frame about n other than the bake's, with
// brdf_gltf.h's bg_eval (no table, no Monte Carlo, no SH rotation). Also: the table's interpolation in mu against
// the lobe projection computed at the point itself, the vertex materials from a metallic-roughness texture, and the
// whole bake against the per-vertex estimator.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "brdf_gltf.h"
#include "check.h"
#include "prt/prt_glossy_gltf.h"
#include "scene/build.h"
#include "support/gltf_brute.h"
#include "support/path_gltf_twin.h"

#ifndef BOUNCE_TEST_TMP
#define BOUNCE_TEST_TMP "/tmp"
#endif

#define ORDER 5
#define NK (ORDER * ORDER)
#define ROUGH 0.6f
#define METAL 0.5f
static const float BASE[3] = {0.8f, 0.5f, 0.2f};

static void unit(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int c = 0; c < 3; c++) v[c] /= l;
}

// The brute-force reference (support/gltf_brute.h) in a frame about n other than the bake's: [j][i][channel].
static void reference(const double n[3], int nt, double *m)
{
    double t[3] = {0.2, 1, -0.3};
    double d = t[0] * n[0] + t[1] * n[1] + t[2] * n[2];
    for (int c = 0; c < 3; c++) t[c] -= d * n[c];
    unit(t);
    gltf_brute_matrix(ORDER, n, t, (bg_material){.base = BG_V3(BASE[0], BASE[1], BASE[2]), .metallic = METAL, .roughness = ROUGH, .aniso_cos = 1},
                      nt, m);
}

// The error of the table's linear interpolation in mu: h^2/8 |G0''| between nodes, with h^2 G0'' estimated by the
// second difference of the nodes, |G(k-1) - 2 G(k) + G(k+1)|; the largest over every coefficient and corner.
static double table_interpolation_error(const prt_gltf_lobe *lobe)
{
    double worst = 0;
    for (int c = 0; c < 4; c++)
        for (int k = 1; k + 1 < PRT_GLTF_MU; k++)
            for (int q = 0; q < NK; q++)
                worst = fmax(worst, fabs(lobe->g[c][k - 1][q] - 2 * lobe->g[c][k][q] + lobe->g[c][k + 1][q]) / 8);
    return worst;
}

// The error of the linear interpolation between the roughness grid's tables (k, k + 1 around r): w (1 - w) / 2
// h^2 |G''| <= h^2 |G''| / 8, with h^2 G'' from the second differences of the tables k - 1 .. k + 2.
static double roughness_interpolation_error(float r)
{
    int k = (int)floorf(r * PRT_GLTF_ROUGH_STEPS);
    prt_gltf_lobe *t = malloc(4 * sizeof *t);
    for (int i = 0; i < 4; i++) prt_gltf_lobe_build((float)(k - 1 + i) / PRT_GLTF_ROUGH_STEPS, ORDER, false, &t[i]);
    double worst = 0;
    for (int i = 1; i <= 2; i++)
        for (int c = 0; c < 4; c++)
            for (int m = 0; m < PRT_GLTF_MU; m++)
                for (int q = 0; q < NK; q++)
                    worst = fmax(worst, fabs(t[i - 1].g[c][m][q] - 2 * t[i].g[c][m][q] + t[i + 1].g[c][m][q]) / 8);
    free(t);
    return worst;
}

static void check_matrix(void)
{
    double n[3] = {0.3, -0.4, 0.85};
    unit(n);
    size_t ne = NK * NK * 3;
    double *ref = malloc(sizeof(double) * ne), *coarse = malloc(sizeof(double) * ne), *sum = calloc(ne, sizeof(double)),
           *sum2 = calloc(ne, sizeof(double)), *one = malloc(sizeof(double) * ne);
    reference(n, 32, ref);
    reference(n, 16, coarse);
    prt_mesh m;
    rt_bvh bvh;
    gltf_one_triangle(n, BASE, &m, &bvh);
    prt_gltf_lobe *lobe = malloc(sizeof *lobe);
    prt_gltf_lobe_for(ROUGH, ORDER, false, lobe);
    double interp = table_interpolation_error(lobe) + roughness_interpolation_error(ROUGH);
    const int seeds = 6;
    prt_settings s;
    prt_settings_default(&s, PRT_GLOSSY);
    s.order = ORDER, s.rays = 4096;
    float mat[5] = {BASE[0], BASE[1], BASE[2], METAL, ROUGH};
    for (int k = 0; k < seeds; k++) {
        s.seed = 11 + (uint64_t)k;
        prt_gltf_bake_vertex(&m, &bvh, &s, mat, lobe, 0, one);
        for (size_t e = 0; e < ne; e++) sum[e] += one[e], sum2[e] += one[e] * one[e];
    }
    // Tolerance per entry, from the three error sources of the bake and the reference's own:
    //  * Monte Carlo: 4 standard errors of the mean of the seeds (sample standard deviation / sqrt(seeds));
    //  * the tables' linear interpolation in mu and in roughness: |dM_ji| <= int cos |Y_i| |dG_j| dw <= pi max|Y_i| max|dG|, with
    //    max|Y_i| <= sqrt((2l+1)/(4 pi)) = 0.85 for l <= 4 (|Y_lm| <= that bound for real SH), taken as 1.5;
    //  * the reference's midpoint rule (error ~ h^2): |fine - coarse| / 3 estimates the fine one's, counted 3 times.
    double worst = 0, largest = 0, worst_tol = 0;
    int bad = 0;
    for (size_t e = 0; e < ne; e++) {
        double mean = sum[e] / seeds, var = fmax(0, (sum2[e] - seeds * mean * mean) / (seeds - 1));
        double tol = 4 * sqrt(var / seeds) + M_PI * 1.5 * interp + fabs(ref[e] - coarse[e]) + 1e-6;
        double err = fabs(mean - ref[e]);
        largest = fmax(largest, fabs(ref[e]));
        if (err > worst) worst = err, worst_tol = tol;
        if (err > tol && bad++ < 5) printf("entry %zu (j %zu i %zu ch %zu): bake %.6f ref %.6f tol %.2e\n", e, e / 3 / NK, e / 3 % NK, e % 3, mean, ref[e], tol);
    }
    printf("glTF glossy matrix, order %d, roughness %.2f, metallic %.2f: worst |bake - reference| %.3e (its tolerance %.3e), "
           "largest entry %.4f, table interpolation bound (mu, roughness) %.2e, reference grid change %.2e\n",
           ORDER, ROUGH, METAL, worst, worst_tol, largest, M_PI * 1.5 * interp, fabs(ref[0] - coarse[0]));
    CHECK(bad == 0, "%d of %zu matrix entries outside their tolerance", bad, ne);
    CHECK(largest > 0.1, "the reference is not trivial (largest entry %.3f)", largest);
    rt_bvh_finish(&bvh);
    prt_mesh_free(&m);
    free(lobe), free(ref), free(coarse), free(sum), free(sum2), free(one);
}

// A scene for the material checks: a 2 x 1 metallic-roughness texture (left texel G = 255, B = 0: rough dielectric;
// right G = 64, B = 255: metal of roughness 0.25), nearest, factors 0.8 (roughness) and 1 (metallic).
static void mr_scene(scene *s)
{
    scene_builder bld;
    scene_builder_init(&bld, "mr");
    scene_material mt = scene_material_diffuse("mr", 1, 1, 1);
    mt.roughness = 0.8f, mt.metallic = 1;
    int mi = scene_builder_add_material(&bld, &mt);
    float pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0}, nrm[] = {0, 0, 1, 0, 0, 1, 0, 0, 1}, uv[] = {0.25f, 0.5f, 0.75f, 0.5f, 0.25f, 0.5f};
    uint32_t idx[] = {0, 1, 2};
    scene_builder_add_mesh(&bld, "tri", mi, pos, nrm, uv, 3, idx, 3, m4_identity());
    scene_builder_finish(&bld, s);
    static const uint8_t px[8] = {0, 255, 0, 255, 0, 64, 255, 255};
    s->textures = calloc(1, sizeof *s->textures);
    s->textures[0] = (scene_texture){.width = 2, .height = 1, .rgba8 = malloc(8), .nearest = true};
    memcpy(s->textures[0].rgba8, px, 8);
    s->texture_count = 1;
    s->materials[0].metallic_roughness_texture = 0; // after finish: the builder checks textures it holds
}

// Materials at the vertices from mr_scene's texture.
static void check_materials(void)
{
    scene s;
    mr_scene(&s);
    prt_mesh m;
    BN_CHECK(prt_mesh_build(&s, 0, 0, &m) == BN_OK);
    float mat[15];
    BN_CHECK(prt_gltf_vertex_materials(&s, &m, mat) == BN_OK);
    CHECK_NEAR(mat[3], 0.0, 1e-6);
    CHECK_NEAR(mat[4], 0.8, 1e-6);
    CHECK_NEAR(mat[5 + 3], 1.0, 1e-6);
    CHECK_NEAR(mat[5 + 4], 0.8 * 64 / 255.0, 1e-6);
    CHECK_NEAR(mat[0], 1.0, 1e-6);
    prt_mesh_free(&m);
    scene_free(&s);
}

// The settings a render looks the cache up with: s plus the BRDF key of the scene's bake mesh.
static prt_settings keyed(const scene *sc, prt_settings s)
{
    prt_mesh m;
    BN_CHECK(prt_mesh_build(sc, 0, 0, &m) == BN_OK && prt_gltf_brdf_key_of(sc, &m, s.order, &s.brdf_key) == BN_OK);
    prt_mesh_free(&m);
    return s;
}

static prt_cache_status lookup(const char *path, const scene *sc, const prt_settings *want)
{
    prt_data d;
    char why[512] = "";
    prt_cache_status st = prt_cache_read(path, sc, want, &d, why, sizeof why);
    if (st == PRT_CACHE_OK) prt_data_free(&d);
    else printf("  cache miss as expected? %s\n", why);
    return st;
}

// The cache of the glTF transport (render_prt_gltf_data's): the bake, written and read back, is the bake bit for bit
// (f32 both ways); every part of the key misses when changed: order (the fit does not truncate), rays, seed, a
// material factor (the scene hash does not see a change made after loading; the key's materials do) and the Phong
// transport's settings (brdf_key 0), which also get another default file name.
static void check_cache(void)
{
    scene sc;
    mr_scene(&sc);
    prt_settings s;
    prt_settings_default(&s, PRT_GLOSSY);
    s.order = 3, s.rays = 64, s.max_edge_m = 0;
    prt_mesh m;
    prt_data d, back;
    BN_CHECK(prt_mesh_build(&sc, 0, 0, &m) == BN_OK && prt_gltf_bake(&sc, &m, &s, 1, &d) == BN_OK);
    prt_settings want = keyed(&sc, s);
    CHECK(want.brdf_key != 0 && d.settings.brdf_key == want.brdf_key, "the bake records the key the lookup computes");
    char path[512], why[512] = "";
    snprintf(path, sizeof path, "%s/test_prt_gltf_cache.prt", BOUNCE_TEST_TMP);
    BN_CHECK(prt_cache_write(path, &d, true) == BN_OK);
    CHECK(prt_cache_read(path, &sc, &want, &back, why, sizeof why) == PRT_CACHE_OK, "cache read: %s", why);
    size_t ng = (size_t)d.mesh.vertex_count * prt_glossy_floats(s.order, 3);
    CHECK(back.channels == 3 && back.mesh.vertex_count == d.mesh.vertex_count && back.glossy &&
              memcmp(back.glossy, d.glossy, ng * sizeof(float)) == 0 &&
              memcmp(back.mesh.positions, d.mesh.positions, 9 * sizeof(float)) == 0,
          "cached transport = fresh bake, bit for bit");
    prt_data_free(&back);
    prt_settings o = s;
    o.order = 2;
    CHECK(lookup(path, &sc, (o = keyed(&sc, o), &o)) == PRT_CACHE_STALE, "order 2 misses an order-3 glTF bake");
    o = s, o.rays = 32;
    CHECK(lookup(path, &sc, (o = keyed(&sc, o), &o)) == PRT_CACHE_STALE, "other rays miss");
    o = s, o.seed = 2;
    CHECK(lookup(path, &sc, (o = keyed(&sc, o), &o)) == PRT_CACHE_STALE, "another seed misses");
    CHECK(lookup(path, &sc, &s) == PRT_CACHE_STALE, "the Phong transport's settings (brdf_key 0) miss");
    char p0[1024], p1[1024];
    CHECK(prt_cache_default_path(&sc, &s, p0, sizeof p0) && prt_cache_default_path(&sc, &want, p1, sizeof p1) && strcmp(p0, p1) != 0,
          "the glTF and the Phong transport have different default files");
    sc.materials[0].metallic = 0.5f;
    o = keyed(&sc, s);
    CHECK(o.brdf_key != want.brdf_key && lookup(path, &sc, &o) == PRT_CACHE_STALE, "a changed material factor misses");
    remove(path);
    prt_data_free(&d);
    scene_free(&sc);
}

// The outgoing fit (prt_gltf_lobe_fit) against the plain projection, under the white furnace (L_env = 1, l_00 =
// sqrt(4 pi)): L_o(o) = sum_j c_j Y_j(o) must approach the directional albedo E(o) = int f cos dw (path_gltf_twin.h's
// albedo, by quadrature over the half vector) at the views the renders see (n.o from 0.44 to 1). The fit exists
// because the projection rings at grazing views (prt_glossy_gltf.h), so the check is that it does better there, for
// the specular-only black dielectric and a metal, both rough; the numbers are printed.
static void check_fit(void)
{
    double n[3] = {0, 0, 1};
    prt_mesh m;
    rt_bvh bvh;
    gltf_one_triangle(n, BASE, &m, &bvh);
    prt_settings s;
    prt_settings_default(&s, PRT_GLOSSY);
    s.order = ORDER, s.rays = 4096;
    static const float mats[2][5] = {{0, 0, 0, 0, 1.0f}, {1, 1, 1, 1, 0.6f}};
    static const char *const name[2] = {"black dielectric, roughness 1", "white metal, roughness 0.6"};
    prt_gltf_lobe *lobe = malloc(sizeof *lobe);
    double *mx = malloc(sizeof(double) * NK * NK * 3);
    for (int k = 0; k < 2; k++) {
        double worst[2] = {0, 0}, grazing[2] = {0, 0};
        for (int fit = 0; fit < 2; fit++) {
            prt_gltf_lobe_for(mats[k][4], ORDER, fit, lobe);
            prt_gltf_bake_vertex(&m, &bvh, &s, mats[k], lobe, 0, mx);
            for (double mu = 0.12; mu <= 1.0001; mu += 0.08) {
                double o[3] = {sqrt(fmax(0, 1 - mu * mu)), 0, mu}, y[NK], lo = 0;
                sh_eval_d(ORDER, o, y);
                for (int j = 0; j < NK; j++) lo += sqrt(4 * M_PI) * mx[(j * NK + 0) * 3 + 1] * y[j];
                bg_material bm = {.base = BG_V3(mats[k][0], mats[k][1], mats[k][2]), .metallic = mats[k][3], .roughness = mats[k][4],
                                  .aniso_cos = 1};
                double e = albedo(bm, mu);
                if (mu >= 0.44 - 1e-9) worst[fit] = fmax(worst[fit], fabs(lo - e) / e);
                else grazing[fit] = fmax(grazing[fit], fabs(lo - e) / e);
            }
        }
        printf("white furnace, %s: worst relative error over n.o in [0.44, 1]: projection %.1f %%, fit %.1f %%; "
               "in [0.12, 0.44): projection %.1f %%, fit %.1f %%\n", name[k], 100 * worst[0], 100 * worst[1], 100 * grazing[0],
               100 * grazing[1]);
        CHECK(worst[1] < worst[0], "%s: the fit (%.3f) does not beat the projection (%.3f)", name[k], worst[1], worst[0]);
    }
    free(lobe), free(mx);
    rt_bvh_finish(&bvh);
    prt_mesh_free(&m);
}

int main(void)
{
    check_fit();
    check_materials();
    check_cache();
    check_matrix();
    return check_report();
}
