// PRT in PC and SG from the Haar bake's dense transport, and ZH from the SH transport (prt/prt_dense.h,
// passes/prt_dense_bake.h, prt_renderer_create_terms), on lavapipe with validation, at R = 8 on a floor under a
// floating box (313 vertices, the Haar bake test's scene): the dot-product identity on real rows, PC at the full
// cube resolution against the unapproximated relit value, the GPU bake's rows against the C twin, the shading pass's
// per-vertex colours against the CPU dot product, and the ZH fit of real SH transport.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "gpu_test.h"
#include "passes/prt_bake.h"
#include "passes/prt_dense_bake.h"
#include "passes/prt_render.h"
#include "rt/bvh.h"
#include "scene/build.h"
#include "test_prt_common.h"

static gpu_context ctx;
static const double EPS_F = 0x1.0p-24; // half an ulp of 1 in float
static const uint32_t R = 8;

// A fixed positive RGB radiance field with one bright texel (a "sun"), so that every basis approximates it badly.
static void light_field(const basis *b, double *f)
{
    uint64_t x = 0x9E3779B97F4A7C15ull;
    for (uint32_t i = 0; i < 3 * b->texel_count; i++) {
        x ^= x << 13, x ^= x >> 7, x ^= x << 17;
        f[i] = (double)(x >> 11) * 0x1.0p-53;
    }
    uint32_t sun = (2 * R + 3) * R + 5; // face +Y
    for (int c = 0; c < 3; c++) f[3 * sun + c] = 200.0 + c;
}

// Every vertex's Omega-weighted dense shadowed transport by the C twin of the Haar bake (texel_count x vertex_count).
static double *dense_fields(const prt_mesh *m, const basis *b)
{
    rt_bvh bvh;
    float *table;
    CHECK(prt_haar_texel_table(R, &table) == BN_OK);
    CHECK(rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "test", .positions = m->positions, .vertex_count = m->vertex_count,
                                           .indices = m->indices, .tri_count = m->index_count / 3}) == BN_OK);
    double *w = malloc((size_t)m->vertex_count * b->texel_count * sizeof *w);
    for (uint32_t v = 0; v < m->vertex_count; v++) {
        double *wv = w + (size_t)v * b->texel_count;
        prt_haar_cpu_field(m, &bvh, b, PRT_SHADOWED, table, v, wv);
        for (uint32_t t = 0; t < b->texel_count; t++) wv[t] *= basis_texel_sr(b, t);
    }
    rt_bvh_finish(&bvh);
    free(table);
    return w;
}

// The identity: sum_k l_k r_k = (1/pi) sum_t L~_t w_t, L~ the basis's reconstruction of the light, on every vertex's
// real row (double rows). Both sides sum the same products in another order: the rounding is a few ulps of
// sum |l_k r_k| and of sum |L~_t w_t| / pi; 64 ulps of their sum bound it with margin. spec K 0: PC at n = R.
static void test_identity(const prt_mesh *m, const basis_approx_spec *spec, const double *fields, const double *f)
{
    basis b;
    if (spec->terms) {
        CHECK(prt_dense_basis(spec, R, "test", &b) == BN_OK);
    } else {
        CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_PC, .cube_size = R, .terms = R, .what = "test"}) == BN_OK);
    }
    uint32_t k = b.coeff_count, nt = b.texel_count;
    double *phi, *l = malloc(3 * k * sizeof *l), *rec = malloc(3 * nt * sizeof *rec), *row = malloc(k * sizeof *row);
    CHECK(prt_dense_phi(&b, &phi) == BN_OK);
    prt_dense_light(&b, f, 1.0, l);
    basis_reconstruct(&b, BASIS_LIGHT, l, 3, rec);
    uint32_t bad = 0, bad_exact = 0;
    double worst = 0;
    for (uint32_t v = 0; v < m->vertex_count; v++) {
        const double *w = fields + (size_t)v * nt;
        prt_dense_row(&b, phi, w, row);
        for (int c = 0; c < 3; c++) {
            double got = 0, abs_got = 0, want = 0, abs_want = 0, exact = 0;
            for (uint32_t i = 0; i < k; i++) got += l[3 * i + c] * row[i], abs_got += fabs(l[3 * i + c] * row[i]);
            for (uint32_t t = 0; t < nt; t++) {
                want += rec[3 * t + c] * w[t], abs_want += fabs(rec[3 * t + c] * w[t]);
                exact += f[3 * t + c] * w[t];
            }
            want /= M_PI, abs_want /= M_PI, exact /= M_PI;
            double tol = 64 * 0x1.0p-53 * (abs_got + abs_want) + 1e-300;
            bad += fabs(got - want) > tol;
            worst = fmax(worst, fabs(got - want) / tol);
            // PC at n = R reconstructs the field itself: the unapproximated relit value, to the same rounding.
            if (!spec->terms) bad_exact += fabs(got - exact) > tol;
        }
    }
    printf("%s K %u: dot identity on %u vertices x 3 channels: %u beyond 64 ulps (worst %.3f of the bound)%s\n",
           basis_kind_name(b.desc.kind), k, m->vertex_count, bad, worst, spec->terms ? "" : ", the full cube's PC = the exact relit value");
    CHECK(bad == 0);
    CHECK(bad_exact == 0, "%u channels off the unapproximated value", bad_exact);
    free(phi), free(l), free(rec), free(row);
    basis_finish(&b);
}

// The GPU bake's rows against the C twin (prt_dense_cpu_bake), for spec and for a second basis baked from the same
// rays (one bake, two conversions: each must equal its own single bake bit for bit). The dense transport differs per texel by the float
// rounding of V cos Omega, within 12 EPS_F Omega_t (the Haar bake test's bound), so row k within
// (1/pi) sum_t 12 EPS_F Omega_t |phi_k(w_t)| plus the float storage of both rows (EPS_F |r_k| each). Shadowed rows
// may differ where a ray grazes an edge: at most 2 % of the vertices (as the Haar bake test allows).
static void test_gpu_rows(const scene *sc, const basis_approx_spec *spec, prt_dense_data *gd)
{
    prt_haar_settings s;
    prt_haar_settings_default(&s, PRT_SHADOWED);
    s.cube_size = R, s.max_edge_m = 0;
    CHECK(prt_dense_bake_scene(&ctx, sc, &s, spec, 1, true, 50, gd) == BN_OK);
    basis_approx_spec two[2] = {*spec, {.kind = BASIS_SG, .terms = 12}};
    prt_dense_data pair[2];
    CHECK(prt_dense_bake_scene(&ctx, sc, &s, two, 2, true, 0, pair) == BN_OK);
    CHECK(!memcmp(pair[0].rows, gd->rows, 313 * sizeof(float) * gd->coeff_count), "the shared bake's rows differ");
    CHECK(pair[1].coeff_count == 12 && pair[1].mesh.vertex_count == 313 &&
          !memcmp(pair[1].mesh.positions, gd->mesh.positions, 313 * 12) && !memcmp(pair[1].mesh.indices, gd->mesh.indices, gd->mesh.index_count * 4));
    prt_dense_data_free(&pair[0]), prt_dense_data_free(&pair[1]);
    prt_dense_data cd = {.spec = *spec, .cube_size = R};
    CHECK(prt_mesh_build(sc, 0, 0, &cd.mesh) == BN_OK);
    CHECK(prt_dense_cpu_bake(&cd, PRT_SHADOWED) == BN_OK);
    CHECK(gd->mesh.vertex_count == 313 && cd.mesh.vertex_count == 313 && gd->coeff_count == cd.coeff_count);
    basis b;
    CHECK(prt_dense_basis(spec, R, "test", &b) == BN_OK);
    double *phi;
    CHECK(prt_dense_phi(&b, &phi) == BN_OK);
    uint32_t k = b.coeff_count, off = 0;
    double *bound = calloc(k, sizeof *bound);
    for (uint32_t t = 0; t < b.texel_count; t++)
        for (uint32_t i = 0; i < k; i++) bound[i] += 12 * EPS_F * basis_texel_sr(&b, t) * fabs(phi[(size_t)t * k + i]) / M_PI;
    for (uint32_t v = 0; v < 313; v++) {
        bool bad = false;
        for (uint32_t i = 0; i < k; i++) {
            double g = gd->rows[v * k + i], c = cd.rows[v * k + i];
            bad |= fabs(g - c) > bound[i] + EPS_F * (fabs(g) + fabs(c));
        }
        off += bad;
    }
    printf("%s K %u: GPU rows vs C twin: %u of 313 beyond the rounding bound; bake %.2f s, conversion %.3f s\n",
           basis_kind_name(spec->kind), k, off, gd->bake_s, gd->convert_s);
    CHECK(off <= 313 / 50, "%u rows off", off);
    free(phi), free(bound);
    basis_finish(&b);
    prt_dense_data_free(&cd);
}

// The shading pass (prt_shade.comp with TERMS = K) against the CPU dot product of the same float rows and float
// lighting: D per vertex within K float roundings of sum_k |l_k r_k| (sequential float sums) plus an absolute floor.
static void test_shading(const scene *sc, const prt_dense_data *d, const double *f)
{
    basis b;
    CHECK(prt_dense_basis(&d->spec, R, "test", &b) == BN_OK);
    uint32_t k = b.coeff_count;
    double *l = malloc(3 * k * sizeof *l);
    prt_dense_light(&b, f, 1.0, l);
    for (uint32_t i = 0; i < 3 * k; i++) l[i] = (float)l[i]; // what the uniform block holds
    gpu_scene gs;
    gpu_environment env;
    image env_img;
    CHECK(image_alloc(&env_img, 8, 4, "test env") == BN_OK);
    for (uint32_t i = 0; i < 8 * 4 * 4; i++) env_img.px[i] = 1.0f;
    CHECK(gpu_scene_create(&ctx, sc, &gs) == BN_OK);
    CHECK(gpu_environment_create(&ctx, &env_img, 1.0f, &env) == BN_OK);
    render_camera cam;
    camera_look_at(&cam, v3(0, 2, 4), v3(0, 0, 0), 0.8f, 64, 64, 0.05f, 20);
    prt_renderer pr;
    CHECK(prt_renderer_create_terms(&ctx, &d->mesh, k, d->rows, &(prt_render_settings){.width = 64, .height = 64, .timer_slots = 1},
                                    &pr) == BN_OK);
    prt_renderer_set_terms_lighting(&pr, l);
    VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.prt_dense");
    gpu_timer_frame_begin(&ctx, &pr.timer, cmd);
    prt_record(&ctx, cmd, &pr, &gs, &env, &cam);
    CHECK(gpu_cmd_submit_wait(&ctx, cmd, NULL) == BN_OK);
    float *rgb = malloc(d->mesh.vertex_count * 12);
    CHECK(prt_renderer_read_diffuse(&ctx, &pr, rgb) == BN_OK);
    uint32_t bad = 0;
    double worst = 0, lit = 0;
    for (uint32_t v = 0; v < d->mesh.vertex_count; v++) {
        double want[3];
        prt_dense_relight(k, l, d->rows + (size_t)v * k, want);
        for (int c = 0; c < 3; c++) {
            double abs_sum = 0;
            for (uint32_t i = 0; i < k; i++) abs_sum += fabs(l[3 * i + c] * d->rows[(size_t)v * k + i]);
            double tol = (k + 2) * EPS_F * 2 * abs_sum + 1e-30, diff = fabs(rgb[3 * v + c] - want[c]);
            bad += diff > tol;
            worst = fmax(worst, diff / tol);
            lit = fmax(lit, want[c]);
        }
    }
    printf("%s K %u: shading pass vs CPU dot product: %u of %u values beyond the bound (worst %.3f of it), brightest D %.3f\n",
           basis_kind_name(d->spec.kind), k, bad, 3 * d->mesh.vertex_count, worst, lit);
    CHECK(bad == 0 && lit > 0.1);
    free(rgb), free(l);
    prt_renderer_destroy(&ctx, &pr);
    gpu_environment_destroy(&ctx, &env);
    gpu_scene_destroy(&ctx, &gs);
    image_free(&env_img);
    basis_finish(&b);
}

// ZH on a real SH bake (order 3, shadowed): the fit's error falls with N (each fit is the previous plus a lobe) and
// N = 2L - 1 = 5 lobes reproduce the order-3 transport to float storage (the fit is exact there: Sloan's count; on
// this scene the search of 2026-12-25 is exact from 3 lobes, which the check does not require).
static void test_zh(const scene *sc)
{
    prt_settings s;
    prt_settings_default(&s, PRT_SHADOWED);
    s.order = 3, s.rays = 256, s.max_edge_m = 0;
    prt_data base;
    CHECK(prt_bake_scene(&ctx, sc, &s, &(prt_bake_desc){.quiet = true}, &base, NULL) == BN_OK);
    double prev = INFINITY;
    for (uint32_t n = 1; n <= 5; n++) {
        prt_data d;
        CHECK(prt_bake_scene(&ctx, sc, &s, &(prt_bake_desc){.quiet = true}, &d, NULL) == BN_OK);
        double err, secs;
        CHECK(prt_zh_fit_transport(&d, n, &err, &secs) == BN_OK);
        double e2 = 0, t2 = 0;
        for (size_t i = 0; i < (size_t)d.mesh.vertex_count * 9; i++)
            e2 += (d.diffuse[i] - base.diffuse[i]) * (d.diffuse[i] - base.diffuse[i]), t2 += base.diffuse[i] * base.diffuse[i];
        printf("zh: %u lobes at order 3: fit error %.3g (stored %.3g), %llu bytes per vertex, fit %.2f s\n", n, err, sqrt(e2 / t2),
               (unsigned long long)prt_zh_bytes_per_vertex(3, n, 1), secs);
        CHECK(err <= prev * (1 + 1e-9) + 1e-12);
        // The stored expansion matches the fit's own error, up to float rounding (EPS_F relative per value).
        CHECK(fabs(sqrt(e2 / t2) - err) <= 4 * EPS_F + 1e-3 * err);
        if (n == 5) CHECK(err < 1e-6, "5 lobes leave %.3g of order 3", err);
        prev = err;
        prt_data_free(&d);
    }
    prt_data_free(&base);
}

int main(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    gpu_test_init(&ctx, true);
    scene sc;
    prt_test_floor_box(&sc);
    prt_mesh m;
    CHECK(prt_mesh_build(&sc, 0, 0, &m) == BN_OK);
    basis cube;
    CHECK(basis_init(&cube, &(basis_desc){.kind = BASIS_PC, .cube_size = R, .terms = 1, .what = "test"}) == BN_OK);
    double *f = malloc(3 * cube.texel_count * sizeof *f), *fields = dense_fields(&m, &cube);
    light_field(&cube, f);
    basis_approx_spec specs[] = {{.kind = BASIS_PC, .terms = 24}, {.kind = BASIS_PC, .terms = 96},
                                 {.kind = BASIS_SG, .terms = 24, .fit = BASIS_FIT_LS}, {.kind = BASIS_SG, .terms = 48},
                                 {.kind = BASIS_PC, .terms = 0}};
    for (int i = 0; i < 5; i++) test_identity(&m, &specs[i], fields, f);
    for (int i = 0; i < 3; i += 2) {
        prt_dense_data d;
        test_gpu_rows(&sc, &specs[i], &d);
        test_shading(&sc, &d, f);
        prt_dense_data_free(&d);
    }
    test_zh(&sc);
    free(f), free(fields);
    basis_finish(&cube);
    prt_mesh_free(&m);
    scene_free(&sc);
    gpu_test_finish(&ctx);
    return check_report();
}
