// The transport rows' Haar transform on the GPU (passes/prt_haar_transform.h, shaders/prt_haar_transform.comp) on
// lavapipe under synchronization validation: against its C twin haar_face_forward (double) within the float rounding
// bound of support/haar_bound.h at R = 8 .. 128 (one dispatch, and two: R/32 then the rest), every tile size bit-identical,
// orthonormality (energy preserved, the C inverse of the GPU coefficients gives the field back), and the Haar bake's
// rows with the GPU transform against those with the CPU transform (prt_haar_bake_desc.transform = PRT_BAKE_CPU) on a floor
// under a box at R = 8 (313 vertices), to the same bound plus the threshold's dropped energy.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "gpu_test.h"
#include "image/envmap.h"
#include "passes/prt_haar_bake.h"
#include "passes/prt_haar_transform.h"
#include "support/haar_bound.h"
#include "test_prt_common.h"

#define TEST_RNG_SEED 0x6a09e667f3bcc908ull
#include "test_rng.h"

static gpu_context ctx;
static const double U_FLOAT = 0x1p-24;

// Transport-like fields: each vertex's cube zero on a random half (below its horizon), elsewhere random values of
// the size of texel solid angles times a cosine, with a few bright texels (a lit gap: all frequencies).
static void make_fields(uint32_t r, uint32_t count, float *f)
{
    const size_t n = 6ull * r * r;
    const double omega = 4 * M_PI / (double)n;
    for (uint32_t v = 0; v < count; v++) {
        const uint32_t dark_face = (uint32_t)(urand() * 6);
        for (size_t t = 0; t < n; t++) {
            const bool dark = t / ((size_t)r * r) == dark_face || (t % r) < r / 2 * (v % 2);
            const double spike = urand() < 0.01 ? 50 : 1;
            f[v * n + t] = dark ? 0.0f : (float)(urand() * omega * spike);
        }
    }
}

// Field and GPU coefficients at R for count vertices: the C twin within the bound, the energy and the reconstruction.
static void test_twin(prt_haar_transform_pass *p, uint32_t r, uint32_t count, const float *field, const float *gpu)
{
    const size_t rr = (size_t)r * r, n = 6 * rr;
    const double gamma = haar_bound_gamma(r);
    double *c = malloc(rr * sizeof *c), *bound = malloc(rr * sizeof *bound), *back = malloc(rr * sizeof *back), scratch[HAAR_MAX_SIZE];
    uint32_t bad = 0;
    double worst = 0, worst_energy = 0, worst_back = 0;
    for (uint32_t v = 0; v < count; v++) {
        double e_field = 0, e_gpu = 0, b2 = 0, back2 = 0;
        for (uint32_t f = 0; f < 6; f++) {
            const float *in = field + v * n + f * rr, *g = gpu + v * n + f * rr;
            for (size_t i = 0; i < rr; i++) c[i] = in[i], e_field += (double)in[i] * in[i], e_gpu += (double)g[i] * g[i];
            haar_bound_abs_face(r, c, bound);
            haar_face_forward(c, r, 1, scratch);
            for (size_t i = 0; i < rr; i++) {
                const double d = fabs(g[i] - c[i]), b = gamma * bound[i];
                bad += d > b;
                if (b > 0) worst = fmax(worst, d / b);
                else if (d > 0) worst = INFINITY;
                b2 += b * b;
            }
            // The C inverse (orthogonal) of the GPU coefficients: off the field by ||c_gpu - H f|| <= ||b||.
            for (size_t i = 0; i < rr; i++) back[i] = g[i];
            haar_face_inverse(back, r, 1, scratch);
            for (size_t i = 0; i < rr; i++) back2 += (back[i] - in[i]) * (back[i] - in[i]);
        }
        // Energy: ||H f|| = ||f|| exactly, c_gpu = H f + e with |e| <= b, so | ||c_gpu||^2 - ||f||^2 | <= 2 ||f|| ||b|| + ||b||^2;
        // the double sums of n squares add n 2^-53 relative each (and the inverse's own rounding, 2 L 2^-53 ||f||, ~1e-15).
        const double nb = sqrt(b2), nf = sqrt(e_field), tol_e = 2 * nf * nb + b2 + 2 * n * 0x1p-53 * e_field;
        const double tol_back = nb + 1e-14 * nf;
        CHECK(fabs(e_gpu - e_field) <= tol_e, "R %u vertex %u: energy %.9g vs %.9g (tolerance %.3g)", r, v, e_gpu, e_field, tol_e);
        CHECK(sqrt(back2) <= tol_back, "R %u vertex %u: reconstruction off by %.3g (tolerance %.3g)", r, v, sqrt(back2), tol_back);
        if (tol_e > 0) worst_energy = fmax(worst_energy, fabs(e_gpu - e_field) / tol_e);
        worst_back = fmax(worst_back, sqrt(back2) / tol_back);
    }
    CHECK(bad == 0, "R %u: %u coefficients outside the float rounding bound (worst %.3g of it)", r, bad, worst);
    printf("R %3u, %u vertices (tile %u): GPU vs C twin within %.3f of the bound gamma_%d |H||f|, energy within %.3f of its bound, "
           "reconstruction within %.3f\n", r, count, p->tile, worst, (int)lround(haar_bound_gamma(r) / U_FLOAT), worst_energy, worst_back);
    free(c), free(bound), free(back);
}

static void test_transform(void)
{
    const uint32_t sizes[] = {8, 16, 32, 64, 128}, counts[] = {9, 5, 3, 2, 2}, tiles[] = {2, 4, 8, 16};
    for (size_t k = 0; k < sizeof sizes / sizeof *sizes; k++) {
        const uint32_t r = sizes[k], count = counts[k];
        const size_t n = 6ull * r * r * count;
        float *field = malloc(n * sizeof *field), *gpu = malloc(n * sizeof *gpu), *other = malloc(n * sizeof *other);
        make_fields(r, count, field);
        prt_haar_transform_pass p;
        CHECK(prt_haar_transform_pass_create(&ctx, r, count + 1, 0, &p) == BN_OK);
        CHECK(prt_haar_transform_run(&ctx, &p, field, count, gpu, NULL) == BN_OK);
        test_twin(&p, r, count, field, gpu);
        // Another batch through the same pass gives the same bits; every tile performs the same operations in the same order.
        CHECK(prt_haar_transform_run(&ctx, &p, field, count, other, NULL) == BN_OK);
        CHECK(!memcmp(gpu, other, n * sizeof *gpu), "R %u: a rerun differs", r);
        prt_haar_transform_pass_destroy(&ctx, &p);
        for (size_t t = 0; t < sizeof tiles / sizeof *tiles && r <= 32; t++) {
            CHECK(prt_haar_transform_pass_create(&ctx, r, count, tiles[t], &p) == BN_OK);
            CHECK(prt_haar_transform_run(&ctx, &p, field, count, other, NULL) == BN_OK);
            CHECK(!memcmp(gpu, other, n * sizeof *gpu), "R %u tile %u differs from tile 32", r, tiles[t]);
            prt_haar_transform_pass_destroy(&ctx, &p);
        }
        free(field), free(gpu), free(other);
    }
    printf("every tile (2 .. 16 at R <= 32) and every rerun bit-identical\n");
}

// ---- the bake's rows: GPU transform against CPU transform -------------------------------------------------------

typedef struct sink {
    uint32_t n;
    double *fields; // vertex-major, the Omega-weighted field as read back
} sink;

static void keep_field(void *user, uint32_t v, const double *weighted)
{
    sink *s = user;
    memcpy(s->fields + (size_t)v * s->n, weighted, s->n * sizeof *weighted);
}

static void dense_row(const prt_haar_data *d, uint32_t v, double *row)
{
    memset(row, 0, d->coeff_count * sizeof *row);
    for (uint64_t e = d->row_start[v]; e < d->row_start[v + 1]; e++) row[d->index[e]] = d->value[e];
}

// Both bakes trace the same rays into the same float field (the same GPU kernel, deterministic), then transform it in
// float on the GPU or in double on the CPU. Per vertex, with f its field: the coefficients differ by at most
// ||gamma_{6L} |H||f| || (support/haar_bound.h), each side stores floats (u |c_i|: u ||c|| in L2), and each side's
// threshold drops at most energy_drop of its row's energy E (sqrt(drop E) in L2, E <= E_kept / (1 - drop)). The
// lighting's product differs by at most ||l|| times that (Cauchy-Schwarz); shown for the generated sky.
static void test_rows(const scene *sc, double drop)
{
    prt_haar_settings s;
    prt_haar_settings_default(&s, PRT_SHADOWED);
    s.cube_size = 8, s.energy_drop = drop, s.max_edge_m = 0;
    prt_haar_data gd, cd, fd;
    prt_haar_bake_stats gs, cs;
    CHECK(prt_haar_bake_scene(&ctx, sc, &s, &(prt_haar_bake_desc){.quiet = true, .transform = PRT_BAKE_GPU}, &gd, &gs) == BN_OK);
    CHECK(prt_haar_bake_scene(&ctx, sc, &s, &(prt_haar_bake_desc){.quiet = true, .transform = PRT_BAKE_CPU}, &cd, &cs) == BN_OK);
    CHECK(gs.transform_on_gpu && !cs.transform_on_gpu);
    if (drop == 0) { // the default (AUTO) puts it where prt_bake_path_resolve says: the CPU on a CPU device
        prt_haar_data ad;
        prt_haar_bake_stats as;
        CHECK(prt_haar_bake_scene(&ctx, sc, &s, &(prt_haar_bake_desc){.quiet = true}, &ad, &as) == BN_OK);
        CHECK(as.transform_on_gpu == (ctx.props.deviceType != VK_PHYSICAL_DEVICE_TYPE_CPU));
        prt_haar_data_free(&ad);
    }
    const uint32_t nv = gd.mesh.vertex_count, n = gd.coeff_count, r = s.cube_size, rr = r * r;
    CHECK(nv == 313 && cd.mesh.vertex_count == nv && n == 384);
    sink sk = {.n = n, .fields = malloc((size_t)nv * n * sizeof(double))};
    CHECK(prt_haar_bake_scene(&ctx, sc, &s, &(prt_haar_bake_desc){.quiet = true, .dense_sink = keep_field, .sink_user = &sk}, &fd, NULL) ==
          BN_OK);
    basis b;
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_HAAR, .cube_size = r, .what = "test"}) == BN_OK);
    image ll;
    CHECK(envmap_open("sky", 256, &ll) == BN_OK);
    double *rgb = malloc(3 * (size_t)n * sizeof *rgb), *l = malloc(n * sizeof *l), *lum = malloc(n * sizeof *lum);
    CHECK(basis_field_from_latlong(&b, &ll, "sky", rgb) == BN_OK);
    for (uint32_t t = 0; t < n; t++) lum[t] = 0.2126 * rgb[3 * t] + 0.7152 * rgb[3 * t + 1] + 0.0722 * rgb[3 * t + 2];
    basis_project(&b, BASIS_LIGHT, lum, 1, l);
    double nl = 0;
    for (uint32_t i = 0; i < n; i++) nl += l[i] * l[i];
    nl = sqrt(nl);
    double *g = malloc(n * sizeof *g), *c = malloc(n * sizeof *c), *bound = malloc(rr * sizeof *bound);
    const double gamma = haar_bound_gamma(r);
    uint32_t off = 0, off_dot = 0, same_count = 0;
    double worst = 0, worst_dot = 0;
    for (uint32_t v = 0; v < nv; v++) {
        dense_row(&gd, v, g), dense_row(&cd, v, c);
        double b2 = 0, eg = 0, ec = 0, d2 = 0, dg = 0, dc = 0;
        for (uint32_t f = 0; f < 6; f++) {
            haar_bound_abs_face(r, sk.fields + (size_t)v * n + f * rr, bound);
            for (uint32_t i = 0; i < rr; i++) b2 += gamma * gamma * bound[i] * bound[i];
        }
        for (uint32_t i = 0; i < n; i++) eg += g[i] * g[i], ec += c[i] * c[i], d2 += (g[i] - c[i]) * (g[i] - c[i]);
        for (uint32_t i = 0; i < n; i++) dg += l[i] * g[i], dc += l[i] * c[i];
        const double tol = sqrt(b2) + U_FLOAT * (sqrt(eg) + sqrt(ec)) + sqrt(drop / (1 - drop)) * (sqrt(eg) + sqrt(ec));
        off += sqrt(d2) > tol, off_dot += fabs(dg - dc) > nl * tol;
        if (tol > 0) worst = fmax(worst, sqrt(d2) / tol), worst_dot = fmax(worst_dot, fabs(dg - dc) / (nl * tol));
        same_count += gd.row_start[v + 1] - gd.row_start[v] == cd.row_start[v + 1] - cd.row_start[v];
    }
    printf("bake rows, R 8, threshold %g: GPU transform vs CPU transform within %.3f of the bound (rows), %.3f (sky products); "
           "%u of %u rows keep as many entries; transform %.2f ms GPU, %.2f ms CPU\n", drop, worst, worst_dot, same_count, nv,
           gs.transform_s * 1e3, cs.transform_s * 1e3);
    CHECK(off == 0 && off_dot == 0, "%u rows, %u products beyond the bound", off, off_dot);
    free(g), free(c), free(bound), free(rgb), free(l), free(lum), free(sk.fields);
    image_free(&ll);
    basis_finish(&b);
    prt_haar_data_free(&gd), prt_haar_data_free(&cd), prt_haar_data_free(&fd);
}

// Bad sizes, tiles and counts: one line each.
static void test_refusals(void)
{
    const uint32_t bad[][3] = {{12, 4, 0}, {256, 4, 0}, {8, 0, 0}, {8, 65536, 0}, {8, 4, 3}, {8, 4, 64}};
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        int errors = log_error_count();
        prt_haar_transform_pass p;
        CHECK(prt_haar_transform_pass_create(&ctx, bad[i][0], bad[i][1], bad[i][2], &p) == BN_EINPUT);
        CHECK(log_error_count() == errors + 1);
    }
}

int main(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    gpu_test_init(&ctx, true);
    test_transform();
    scene sc;
    prt_test_floor_box(&sc);
    test_rows(&sc, 0);
    test_rows(&sc, PRT_HAAR_DEFAULT_ENERGY_DROP);
    test_refusals();
    scene_free(&sc);
    gpu_test_finish(&ctx);
    return check_report();
}
