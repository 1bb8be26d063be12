// GPU SH projection (passes/sh_project.h) and lat-long -> cube conversion (passes/cube_convert.h) against the CPU
// double reference (sh/sh.h) and closed forms, with the validation layer on. Shared maps (../shared/data/env) are
// used when present (a message says so when they are not); the generated maps always run.
//
// Tolerances (docs/sh.md "GPU projection" derives and reports them):
//  * double path (devices with shaderFloat64) against the CPU double reference: every coefficient within 1e-5 of
//    itself, plus 1e-12 of the channel's largest coefficient (a floor of about 4000 double ulps of the sums: a
//    coefficient that is zero by the map's symmetry is rounding noise in both implementations);
//  * float path: 1e-5 relative on coefficients >= 1/10 of the channel's largest, 2e-6 of the largest on all (the
//    texel directions alone are 1e-7 off in float; docs/sh.md "The precision limit of any float projection");
//  * quadrature closed forms (one basis function, constant map, furnace): the bounds of docs/sh.md.
#include <dirent.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "core/util.h"
#include "gpu_test.h"
#include "image/envmap.h"
#include "passes/cube_convert.h"
#include "passes/sh_project.h"
#include "shared.h"

typedef struct agreement {
    double rel;      // max |g - c| / |c| over coefficients with |c| >= 1e-9 of the channel's largest
    double rel_big;  // the same over |c| >= 1/10 of the largest
    double of_max;   // max |g - c| / (the channel's largest |c|), all coefficients
    bool within;     // |g - c| <= rel_tol |c| + floor_of_max * largest, every coefficient
} agreement;

static agreement agree(const sh_coeffs *g, const sh_coeffs *c, double rel_tol, double floor_of_max)
{
    agreement a = {0, 0, 0, true};
    for (int ch = 0; ch < 3; ch++) {
        double mx = 0;
        for (int k = 0; k < sh_count(c->order); k++) mx = fmax(mx, fabs(c->c[k][ch]));
        for (int k = 0; k < sh_count(c->order); k++) {
            double d = fabs(g->c[k][ch] - c->c[k][ch]), v = fabs(c->c[k][ch]);
            if (!(d <= rel_tol * v + floor_of_max * mx)) a.within = false;
            if (mx > 0) a.of_max = fmax(a.of_max, d / mx);
            if (v >= 1e-9 * mx && v > 0) a.rel = fmax(a.rel, d / v);
            if (v >= 0.1 * mx && v > 0) a.rel_big = fmax(a.rel_big, d / v);
        }
    }
    return a;
}

// max |g - c| over bands l >= 1 relative to the largest |c| there: the part of a map that has a direction.
static double agree_directional(const sh_coeffs *g, const sh_coeffs *c)
{
    double worst = 0;
    for (int ch = 0; ch < 3; ch++) {
        double mx = 0, d = 0;
        for (int k = 1; k < sh_count(c->order); k++) mx = fmax(mx, fabs(c->c[k][ch])), d = fmax(d, fabs(g->c[k][ch] - c->c[k][ch]));
        if (mx > 0) worst = fmax(worst, d / mx);
    }
    return worst;
}

static bool float_path_ok(const agreement *a) { return a->rel_big <= 1e-5 && a->of_max <= 2e-6; }

static gpu_context ctx;
static sh_gpu_projector proj_d, proj_f; // double (if the device has it) and float
static bool have_double;
static double worst_double_rel, worst_double_of_max, worst_float_rel_big, worst_float_of_max;

static bool coeffs_equal_bits(const sh_coeffs *a, const sh_coeffs *b)
{
    return a->order == b->order && memcmp(a->c, b->c, sizeof(double) * 3 * (size_t)sh_count(a->order)) == 0;
}

static bool gpu_project(sh_gpu_projector *p, sh_gpu_source src, const gpu_image *img, int order, sh_coeffs *out)
{
    bn_result r = sh_gpu_project(&ctx, p, src, img, order, "test map", out, NULL);
    CHECK(r == BN_OK, "projection failed");
    return r == BN_OK;
}

// GPU (double and float paths) against the CPU double reference of one map; returns the double result.
static void check_map(const char *name, const sh_gpu_map *m, int order, sh_coeffs *gpu_out)
{
    sh_coeffs ref, g, f;
    agreement ad = {0}, af = {0};
    CHECK(sh_gpu_map_project_d(order, m, name, &ref) == BN_OK);
    gpu_image img;
    if (sh_gpu_map_upload(&ctx, m, name, &img)) {
        CHECK(false, "%s: upload failed", name);
        return;
    }
    if (have_double && gpu_project(&proj_d, m->source, &img, order, &g)) {
        agreement a = ad = agree(&g, &ref, 1e-5, 1e-12);
        CHECK(a.within, "%s (%s, order %d): double path rel %.3g, of max %.3g", name, m->source == SH_GPU_CUBE ? "cube" : "lat-long",
              order, a.rel, a.of_max);
        worst_double_rel = fmax(worst_double_rel, a.rel), worst_double_of_max = fmax(worst_double_of_max, a.of_max);
        if (gpu_out) *gpu_out = g;
    }
    if (gpu_project(&proj_f, m->source, &img, order, &f)) {
        agreement a = af = agree(&f, &ref, 0, 0);
        CHECK(float_path_ok(&a), "%s (%s, order %d): float path rel (>= max/10) %.3g, of max %.3g", name,
              m->source == SH_GPU_CUBE ? "cube" : "lat-long", order, a.rel_big, a.of_max);
        worst_float_rel_big = fmax(worst_float_rel_big, a.rel_big), worst_float_of_max = fmax(worst_float_of_max, a.of_max);
        if (gpu_out && !have_double) *gpu_out = f;
    }
    gpu_image_destroy(&ctx, &img);
    printf("  %-30s %-8s %5ux%-5u L=%-2d double: rel %.2g, %.2g of max; float: rel (>= max/10) %.2g, %.2g of max\n", name,
           m->source == SH_GPU_CUBE ? "cube" : "lat-long", m->source == SH_GPU_CUBE ? m->cube.size : m->latlong.width,
           m->source == SH_GPU_CUBE ? m->cube.size : m->latlong.height, order, ad.rel, ad.of_max, af.rel_big, af.of_max);
}

static void check_spec(const char *spec, uint32_t width, int order)
{
    sh_gpu_map m;
    if (sh_gpu_map_open(spec, width, &m)) {
        CHECK(false, "%s does not open", spec);
        return;
    }
    check_map(spec, &m, order, NULL);
    sh_gpu_map_free(&m);
}

// ---- generated maps, odd sizes, the CPU twin ----------------------------------------------------------------------
static void test_generated(void)
{
    check_spec("sky", 256, 10);
    check_spec("sky:elev=85,azim=-170,sun=2", 128, 10); // sun near the pole, on the u seam
    check_spec("studio", 256, 10);
    check_spec("white:1", 64, 10);
    check_spec("constant:0.2,0.5,1", 64, 7);
    for (int order = 1; order <= SH_MAX_ORDER; order++) check_spec("sky:sun=5", 64, order); // every order's pipelines

    // Odd and awkward shapes: W odd, H not a multiple of the workgroup, H > 512 (several rows per invocation).
    image sky;
    BN_CHECK(envmap_open("sky:sun=3,elev=20", 64, &sky) == BN_OK);
    const uint32_t shapes[4][2] = {{37, 19}, {1, 1}, {5, 1030}, {64, 9}};
    for (int s = 0; s < 4; s++) {
        sh_gpu_map m = {.source = SH_GPU_LATLONG};
        BN_CHECK(image_alloc(&m.latlong, shapes[s][0], shapes[s][1], "shape") == BN_OK);
        for (uint32_t y = 0; y < m.latlong.height; y++)
            for (uint32_t x = 0; x < m.latlong.width; x++)
                memcpy(image_at(&m.latlong, x, y), image_at(&sky, x * sky.width / m.latlong.width, y * sky.height / m.latlong.height), 16);
        char name[64];
        snprintf(name, sizeof name, "%ux%u lat-long", shapes[s][0], shapes[s][1]);
        check_map(name, &m, 10, NULL);
        sh_gpu_map_free(&m);
    }
    // Cube faces of odd and tiny sizes (the solid-angle table holds one quadrant).
    const uint32_t sizes[4] = {1, 2, 7, 33};
    for (int s = 0; s < 4; s++) {
        sh_gpu_map m = {.source = SH_GPU_CUBE};
        BN_CHECK(cubemap_from_latlong(&sky, sizes[s], &m.cube) == BN_OK);
        char name[64];
        snprintf(name, sizeof name, "cube N=%u", sizes[s]);
        check_map(name, &m, 10, NULL);
        // The CPU twin of the cube shader (octets) against the texel-by-texel reference: the same sum in another
        // order, with the mirrored texels' directions equal to +-d up to one rounding of sc or tc, so both agree to
        // a few hundred double ulps of the coefficient (1e-12 relative; 1e-14 of the largest for the coefficients
        // that vanish by symmetry, whose computed values are rounding noise in both).
        sh_coeffs cref, cmodel;
        BN_CHECK(sh_gpu_map_project_d(10, &m, name, &cref) == BN_OK && sh_gpu_cube_model_d(10, &m.cube, name, &cmodel) == BN_OK);
        agreement ca = agree(&cmodel, &cref, 1e-12, 1e-14);
        CHECK(ca.within, "%s: octet model vs reference: rel %.3g, of max %.3g", name, ca.rel, ca.of_max);
        sh_gpu_map_free(&m);
    }
    // The CPU twin of the lat-long shader equals the reference to rounding.
    sh_coeffs ref, model;
    BN_CHECK(sh_project_latlong_d(10, &sky, "sky", &ref) == BN_OK);
    BN_CHECK(sh_gpu_latlong_model_d(10, &sky, "sky", &model) == BN_OK);
    agreement a = agree(&model, &ref, 1e-12, 1e-14);
    CHECK(a.within, "row-moment model vs reference: rel %.3g, of max %.3g", a.rel, a.of_max);
    image_free(&sky);
}

// ---- determinism ---------------------------------------------------------------------------------------------------
static void test_bit_identical(void)
{
    sh_gpu_map m;
    BN_CHECK(sh_gpu_map_open("studio", 128, &m) == BN_OK);
    gpu_image ll, cube;
    BN_CHECK(sh_gpu_map_upload(&ctx, &m, "studio", &ll) == BN_OK);
    cube_converter cc;
    BN_CHECK(cube_convert_create(&ctx, &cc) == BN_OK);
    BN_CHECK(cube_convert_image_create(&ctx, 32, "studio.cube", &cube) == BN_OK);
    BN_CHECK(cube_convert_run(&ctx, &cc, &ll, &cube, 0, NULL) == BN_OK);
    for (int path = 0; path < 2; path++) {
        sh_gpu_projector *p = path ? &proj_f : &proj_d;
        if (!path && !have_double) continue;
        for (int src = 0; src < 2; src++) {
            sh_coeffs a, b, c;
            const gpu_image *img = src ? &cube : &ll;
            gpu_project(p, (sh_gpu_source)src, img, 10, &a);
            gpu_project(p, (sh_gpu_source)src, img, 10, &b);
            gpu_project(p, (sh_gpu_source)src, img, 10, &c);
            CHECK(coeffs_equal_bits(&a, &b) && coeffs_equal_bits(&a, &c), "%s path, %s: reruns differ", path ? "float" : "double",
                  src ? "cube" : "lat-long");
        }
    }
    gpu_image_destroy(&ctx, &cube);
    gpu_image_destroy(&ctx, &ll);
    cube_convert_destroy(&ctx, &cc);
    sh_gpu_map_free(&m);
}

// ---- closed forms --------------------------------------------------------------------------------------------------
// Quadrature error of texel-centre sampling (docs/sh.md): |Q - I| <= (Delta^2 / 24) 2L for products of basis
// functions of order L, Delta = pi / H; the tests allow 1.5x that plus 1e-6 for the float storage of the map.
static double quadrature_bound(uint32_t height, int order)
{
    double delta = M_PI / height;
    return 1.5 * delta * delta / 24.0 * 2.0 * order + 1e-6;
}

static void test_closed_forms(void)
{
    sh_gpu_projector *p = have_double ? &proj_d : &proj_f;
    // A map made of one basis function projects to the unit vector (every one of the 100 at order 10).
    const uint32_t w = 128, h = 64;
    sh_gpu_map m = {.source = SH_GPU_LATLONG};
    BN_CHECK(image_alloc(&m.latlong, w, h, "basis map") == BN_OK);
    double (*y)[SH_MAX_COEFFS] = bn_xmalloc(sizeof *y * w * h);
    for (uint32_t j = 0; j < h; j++)
        for (uint32_t i = 0; i < w; i++) {
            double d[3];
            envmap_dir_d((i + 0.5) / w, (j + 0.5) / h, d);
            sh_eval_d(10, d, y[j * w + i]);
        }
    gpu_image img;
    BN_CHECK(sh_gpu_upload_latlong(&ctx, &m.latlong, "basis map", &img) == BN_OK);
    double worst = 0;
    for (int k = 0; k < SH_MAX_COEFFS; k++) {
        for (uint32_t t = 0; t < w * h; t++) {
            float *px = m.latlong.px + 4 * t;
            px[0] = (float)y[t][k], px[1] = (float)(-2.0 * y[t][k]), px[2] = 0.0f, px[3] = 1.0f; // r = Y_k, g = -2 Y_k
        }
        BN_CHECK(gpu_image_upload(&ctx, &img, 0, m.latlong.px, (size_t)w * h * 16) == BN_OK);
        sh_coeffs c;
        if (!gpu_project(p, SH_GPU_LATLONG, &img, 10, &c)) break;
        for (int q = 0; q < SH_MAX_COEFFS; q++) {
            double want = q == k;
            worst = fmax(worst, fmax(fabs(c.c[q][0] - want), fabs(c.c[q][1] + 2.0 * want) / 2.0));
            worst = fmax(worst, fabs(c.c[q][2]));
        }
    }
    CHECK(worst <= quadrature_bound(h, 10), "one-basis-function maps: max error %.3g > bound %.3g", worst, quadrature_bound(h, 10));
    printf("one basis function (all 100, %ux%u): max error %.3g (bound %.3g)\n", w, h, worst, quadrature_bound(h, 10));
    free(y);
    gpu_image_destroy(&ctx, &img);
    sh_gpu_map_free(&m);

    // A constant map has only L00 = sqrt(4pi) v (exact: the texel solid angles sum to 4pi), the rest within the
    // quadrature bound.
    const float v[3] = {0.25f, 1.0f, 3.0f};
    BN_CHECK(image_alloc(&m.latlong, 256, 128, "constant map") == BN_OK);
    for (uint32_t t = 0; t < 256 * 128; t++) memcpy(m.latlong.px + 4 * t, (float[4]){v[0], v[1], v[2], 1}, 16);
    BN_CHECK(sh_gpu_upload_latlong(&ctx, &m.latlong, "constant map", &img) == BN_OK);
    sh_coeffs c;
    if (gpu_project(p, SH_GPU_LATLONG, &img, 10, &c)) {
        double rest = 0;
        for (int ch = 0; ch < 3; ch++) {
            CHECK_REL(c.c[0][ch], sqrt(4 * M_PI) * v[ch], 1e-12, 0);
            for (int k = 1; k < SH_MAX_COEFFS; k++) rest = fmax(rest, fabs(c.c[k][ch]) / v[ch]);
        }
        CHECK(rest <= quadrature_bound(128, 10), "constant map: max |c_k| / v = %.3g for k > 0", rest);
        printf("constant map: L00 = sqrt(4pi) v to %.2g, max |c_k|/v (k > 0) %.3g (bound %.3g)\n",
               fabs(c.c[0][1] / (sqrt(4 * M_PI) * v[1]) - 1), rest, quadrature_bound(128, 10));
    }
    gpu_image_destroy(&ctx, &img);
    sh_gpu_map_free(&m);

    // White furnace: constant 1 gives irradiance pi in every direction. L00 = sqrt(4pi) exactly; the rest is the
    // quadrature error of the Y-zonal band 2 (docs/sh.md: Q - I = (Delta^2/24) 2pi (g(N) + g(S)) for g = Y'_20,
    // |Y'_20(pole)|^2 = 5/(4pi)), so |E - pi| <= A_2 (Delta^2/24) 5 = (pi/4)(5/24) Delta^2 + O(Delta^4); 10% margin.
    BN_CHECK(envmap_open("white:1", 256, &m.latlong) == BN_OK);
    BN_CHECK(sh_gpu_upload_latlong(&ctx, &m.latlong, "white", &img) == BN_OK);
    if (gpu_project(p, SH_GPU_LATLONG, &img, 3, &c)) {
        sh_irradiance(&c, &c);
        CHECK_REL(c.c[0][0], M_PI * sqrt(4 * M_PI), 1e-12, 0);
        double worst_e = 0;
        for (int i = 0; i < 200; i++) {
            double z = 1 - 2 * (i + 0.5) / 200, r = sqrt(1 - z * z), phi = 2.399963 * i, n[3] = {r * cos(phi), r * sin(phi), z}, e[3];
            sh_eval_sum_d(&c, n, e);
            for (int ch = 0; ch < 3; ch++) worst_e = fmax(worst_e, fabs(e[ch] - M_PI));
        }
        const double delta = M_PI / 128, bound = 1.1 * (M_PI / 4) * (5.0 / 24.0) * delta * delta;
        CHECK(worst_e <= bound, "furnace: |E - pi| = %.3g > %.3g", worst_e, bound);
        printf("furnace: max |E - pi| over 200 normals %.3g (bound %.3g)\n", worst_e, bound);
    }
    gpu_image_destroy(&ctx, &img);
    sh_gpu_map_free(&m);

    // Non-finite texels: one error line, BN_EINPUT.
    BN_CHECK(envmap_open("white:1", 16, &m.latlong) == BN_OK);
    image_at(&m.latlong, 3, 5)[1] = NAN;
    BN_CHECK(sh_gpu_upload_latlong(&ctx, &m.latlong, "nan map", &img) == BN_OK);
    for (int path = 0; path < 2; path++) {
        if (!path && !have_double) continue;
        int errors = log_error_count();
        CHECK(sh_gpu_project(&ctx, path ? &proj_f : &proj_d, SH_GPU_LATLONG, &img, 3, "nan map", &c, NULL) == BN_EINPUT);
        CHECK(log_error_count() == errors + 1, "a NaN texel gives one error line");
    }
    gpu_image_destroy(&ctx, &img);
    sh_gpu_map_free(&m);
}

// ---- cube conversion -----------------------------------------------------------------------------------------------
// The GPU conversion against cubemap_from_latlong (the same filter in double) with the same number of samples: the
// float texel coordinate (up to W) resolves about 2^-24 W texels, and atan adds about as much, so bilinear weights
// move by ~1e-7 W and a texel by that times the largest jump between neighbours (<= the largest texel): the test
// allows 1e-6 W of the largest texel.
// Projecting the converted cube against projecting the lat-long map: both filters blur (bilinear on the lat-long
// grid, the box over the cube texel), which to second order scales band l by 1 - l(l+1)(h_ll^2 + h_cube^2)/24 with
// the texel sizes h_ll = pi/H and h_cube = 2/N at a face centre; the test allows twice that for l = L-1, relative to
// the largest coefficient.
static double cube_vs_latlong(const char *spec, uint32_t width, uint32_t size, int order, double *texel_diff)
{
    image ll;
    BN_CHECK(envmap_open(spec, width, &ll) == BN_OK);
    gpu_image gll, gcube;
    cube_converter cc;
    BN_CHECK(sh_gpu_upload_latlong(&ctx, &ll, spec, &gll) == BN_OK);
    BN_CHECK(cube_convert_create(&ctx, &cc) == BN_OK);
    BN_CHECK(cube_convert_image_create(&ctx, size, "cube", &gcube) == BN_OK);
    // Same k as the CPU: ceil((2/N) / (pi/H)).
    int k_cpu = (int)ceil((2.0 / size) / (M_PI / ll.height) - 1e-9);
    k_cpu = k_cpu < 1 ? 1 : k_cpu > 8 ? 8 : k_cpu;
    BN_CHECK(cube_convert_run(&ctx, &cc, &gll, &gcube, (uint32_t)k_cpu, NULL) == BN_OK);
    cubemap gpu_cube, cpu_cube;
    BN_CHECK(cube_convert_readback(&ctx, &gcube, &gpu_cube) == BN_OK);
    BN_CHECK(cubemap_from_latlong(&ll, size, &cpu_cube) == BN_OK);
    double dmax = 0, vmax = 0;
    uint32_t bad = 0;
    for (size_t t = 0; t < (size_t)size * size * 6 * 4; t++) {
        bad += !isfinite(gpu_cube.faces.px[t]);
        dmax = fmax(dmax, fabs(gpu_cube.faces.px[t] - cpu_cube.faces.px[t]));
        vmax = fmax(vmax, fabs(cpu_cube.faces.px[t]));
    }
    CHECK(bad == 0, "%s: %u non-finite cube texels", spec, bad);
    *texel_diff = dmax / vmax;
    CHECK(*texel_diff <= 1e-6 * ll.width, "%s -> cube %u: GPU and CPU conversion differ by %.3g of the largest texel", spec, size,
          *texel_diff);
    // The tent kernel against its twin, the same bound (each lookup is rounded as the box's are).
    {
        VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.cube_tent");
        cube_convert_record_kernel(&ctx, cmd, &cc, &gll, &gcube, (uint32_t)k_cpu, NULL, CUBE_KERNEL_TENT);
        BN_CHECK(gpu_cmd_submit_wait(&ctx, cmd, NULL) == BN_OK);
        cubemap gt, ct;
        BN_CHECK(cube_convert_readback(&ctx, &gcube, &gt) == BN_OK);
        BN_CHECK(cubemap_from_latlong_kernel(&ll, size, k_cpu, true, &ct) == BN_OK);
        double tmax = 0, tv = 0;
        for (size_t t = 0; t < (size_t)size * size * 6 * 4; t++)
            tmax = fmax(tmax, fabs(gt.faces.px[t] - ct.faces.px[t])), tv = fmax(tv, fabs(ct.faces.px[t]));
        CHECK(isfinite(tmax) && tmax / tv <= 1e-6 * ll.width, "%s -> cube %u, tent: GPU and CPU differ by %.3g of the largest texel",
              spec, size, tmax / tv);
        cubemap_free(&gt), cubemap_free(&ct);
    }
    // Now with the default (more) samples, projected on the GPU, against the lat-long projection.
    BN_CHECK(cube_convert_run(&ctx, &cc, &gll, &gcube, 0, NULL) == BN_OK);
    sh_gpu_projector *p = have_double ? &proj_d : &proj_f;
    sh_coeffs a, b;
    gpu_project(p, SH_GPU_LATLONG, &gll, order, &a);
    gpu_project(p, SH_GPU_CUBE, &gcube, order, &b);
    agreement ag = agree(&b, &a, 0, 0);
    gpu_image_destroy(&ctx, &gcube);
    gpu_image_destroy(&ctx, &gll);
    cube_convert_destroy(&ctx, &cc);
    cubemap_free(&gpu_cube);
    cubemap_free(&cpu_cube);
    image_free(&ll);
    return ag.of_max;
}

static void test_cube_conversion(void)
{
    static const struct { const char *spec; uint32_t width, size; int order; } cases[] = {
        {"sky:sun=3", 512, 128, 10}, {"sky:sun=3", 512, 64, 5}, {"studio", 512, 128, 10}, {"studio", 256, 256, 6}};
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        double texel, e = cube_vs_latlong(cases[i].spec, cases[i].width, cases[i].size, cases[i].order, &texel);
        double hl = M_PI / (cases[i].width / 2), hc = 2.0 / cases[i].size, l = cases[i].order - 1;
        double tol = 2 * l * (l + 1) * (hl * hl + hc * hc) / 24;
        CHECK(e <= tol, "%s %u -> cube %u, order %d: coefficients differ by %.3g of the largest (> %.3g)", cases[i].spec,
              cases[i].width, cases[i].size, cases[i].order, e, tol);
        printf("cube vs lat-long: %s %ux%u -> %u^2 x 6, order %d: %.3g of the largest coefficient (bound %.3g); texels vs "
               "CPU conversion %.2g of the largest\n",
               cases[i].spec, cases[i].width, cases[i].width / 2, cases[i].size, cases[i].order, e, tol, texel);
    }
}

// ---- shared maps ---------------------------------------------------------------------------------------------------
static int cmp_name(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

// A lat-long file and a cube file of the same scene (openexr-images): projected in their own forms (lat-long, and
// cube from cubemap_load), bands l >= 1 must agree within `tol` of their largest coefficient at orders 6 and 10.
// These maps are nearly uniform (L00 is 300 times any other coefficient of OrientationLatLong), so the comparison
// leaves L00 out, where it would hide a wrong reading; the cube read mirrored (every face flipped left-right, as a
// left-handed reading would) must miss by more than 3 tol (check_mirror; WavyLines is mirror-symmetric).
static void orientation_pair(const char *ll_name, const char *cube_name, double tol, bool check_mirror)
{
    char a_rel[64], b_rel[64];
    snprintf(a_rel, sizeof a_rel, "env/%s", ll_name);
    snprintf(b_rel, sizeof b_rel, "env/%s", cube_name);
    const char *llp = test_shared_or_skip(a_rel), *cbp = test_shared_or_skip(b_rel);
    image ll;
    cubemap cube;
    BN_CHECK(envmap_open(llp, 0, &ll) == BN_OK);
    BN_CHECK(cubemap_load(cbp, &cube) == BN_OK);
    gpu_image gll, gcube;
    BN_CHECK(sh_gpu_upload_latlong(&ctx, &ll, ll_name, &gll) == BN_OK);
    BN_CHECK(sh_gpu_upload_cube(&ctx, &cube, cube_name, &gcube) == BN_OK);
    sh_gpu_projector *p = have_double ? &proj_d : &proj_f;
    const int orders[2] = {6, 10};
    for (int k = 0; k < 2; k++) {
        sh_coeffs a, b;
        gpu_project(p, SH_GPU_LATLONG, &gll, orders[k], &a);
        gpu_project(p, SH_GPU_CUBE, &gcube, orders[k], &b);
        double e = agree_directional(&b, &a);
        CHECK(e <= tol, "%s vs %s, order %d: bands >= 1 differ by %.3g of their largest coefficient", ll_name, cube_name, orders[k], e);
        printf("%s %ux%u vs %s %u^2 x 6, order %d: bands >= 1 differ by %.3g of their largest (bound %.3g); all bands %.3g of "
               "the largest\n", ll_name, ll.width, ll.height, cube_name, cube.size, orders[k], e, tol, agree(&b, &a, 0, 0).of_max);
    }
    for (int f = 0; f < 6 && check_mirror; f++)
        for (uint32_t y = 0; y < cube.size; y++)
            for (uint32_t x = 0; x < cube.size / 2; x++) {
                float tmp[4], *u = cubemap_at(&cube, f, x, y), *v = cubemap_at(&cube, f, cube.size - 1 - x, y);
                memcpy(tmp, u, 16), memcpy(u, v, 16), memcpy(v, tmp, 16);
            }
    if (check_mirror) {
        gpu_image_destroy(&ctx, &gcube);
        BN_CHECK(sh_gpu_upload_cube(&ctx, &cube, "mirrored cube", &gcube) == BN_OK);
        sh_coeffs a, b;
        gpu_project(p, SH_GPU_LATLONG, &gll, 6, &a);
        gpu_project(p, SH_GPU_CUBE, &gcube, 6, &b);
        double mirrored = agree_directional(&b, &a);
        CHECK(mirrored > 3 * tol, "%s read mirrored differs by only %.3g", cube_name, mirrored);
        printf("%s read mirrored: bands >= 1 differ by %.3g of their largest at order 6\n", cube_name, mirrored);
    }
    gpu_image_destroy(&ctx, &gll);
    gpu_image_destroy(&ctx, &gcube);
    image_free(&ll);
    cubemap_free(&cube);
}

static void test_shared_maps(void)
{
    const char *dir = test_shared_or_skip("env");
    DIR *d = opendir(dir);
    BN_CHECK(d);
    struct dirent *e;
    char *names[64];
    int n = 0;
    while ((e = readdir(d)) && n < 64) {
        const char *s = e->d_name;
        if (s[0] == '.' || !(path_has_extension(s, ".exr") || path_has_extension(s, ".hdr") || !strchr(s, '.'))) continue;
        if (!strcmp(s, "openexr_images_LICENSE")) continue;
        names[n++] = bn_xstrdup(s);
    }
    closedir(d);
    qsort(names, (size_t)n, sizeof *names, cmp_name);
    int projected = 0;
    double t0 = time_now_s();
    for (int i = 0; i < n; i++) {
        char path[4200];
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        sh_gpu_map m;
        if (sh_gpu_map_open(path, 0, &m) != BN_OK) {
            CHECK(false, "%s does not open", names[i]);
            free(names[i]);
            continue;
        }
        check_map(names[i], &m, 10, NULL);
        projected++;
        sh_gpu_map_free(&m);
        free(names[i]);
    }
    printf("shared maps: %d projected at order 10 in their own form (lat-long or cube) in %.1f s\n", projected, time_now_s() - t0);
    CHECK(projected >= 1);

    // The orientation maps: the same directions from the lat-long file and the cube file.
    orientation_pair("OrientationLatLong.exr", "OrientationCube.exr", 0.12, true);
    orientation_pair("WavyLinesLatLong.exr", "WavyLinesCube.exr", 0.01, false);
}

// Two ctest entries (tests/CMakeLists.txt): without arguments the parts that need nothing but the device; with
// "shared" the maps of ../shared/data/env, which exits 77 (ctest's skip) when they are absent.
int main(int argc, char **argv)
{
    bool shared = test_shared_part(argc, argv);
    if (shared) test_shared_or_skip("env");
    gpu_test_init(&ctx, false);
    have_double = ctx.shader_float64;
    if (have_double) BN_CHECK(sh_gpu_projector_create(&ctx, SH_GPU_DOUBLE, &proj_d) == BN_OK);
    else printf("the device has no shaderFloat64: only the float path runs\n");
    BN_CHECK(sh_gpu_projector_create(&ctx, SH_GPU_FLOAT, &proj_f) == BN_OK);
    double t0 = time_now_s(), t = t0;
    void (*const parts[])(void) = {test_generated, test_bit_identical, test_closed_forms, test_cube_conversion};
    const char *part_names[] = {"generated maps", "bit-identical reruns", "closed forms", "cube conversion"};
    for (int i = 0; i < (shared ? 1 : 4); i++) {
        if (shared) test_shared_maps();
        else parts[i]();
        printf("  (%s: %.1f s)\n", shared ? "shared maps" : part_names[i], time_now_s() - t);
        t = time_now_s();
    }
    printf("GPU vs CPU double reference: double path worst relative %.3g (coefficients >= 1e-9 of the largest), %.3g of the "
           "largest; float path worst relative %.3g (>= 1/10 of the largest), %.3g of the largest (%.1f s)\n",
           worst_double_rel, worst_double_of_max, worst_float_rel_big, worst_float_of_max, time_now_s() - t0);
    if (have_double) sh_gpu_projector_destroy(&ctx, &proj_d);
    sh_gpu_projector_destroy(&ctx, &proj_f);
    gpu_test_finish(&ctx);
    return check_report();
}
