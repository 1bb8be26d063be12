// The GPU lighting pass of the SG and PC bases (src/passes/basis_light.h) against its C twin, basis_moments in
// double on the very cube the GPU made (so the lat-long -> cube conversion, tested in test_sh_gpu, is not part of
// the comparison), on the default device with validation on:
//  - the refactor identity: basis_project(f) = basis_from_moments(basis_moments(f)) bit for bit (SG, PC);
//  - GPU moments = twin moments per lobe and channel within a relative bound derived below;
//  - SG least-squares coefficients from the GPU moments = the twin's within the Gram matrix's condition number
//    times that bound; NNLS coefficients non-negative;
//  - a basis without moments (SH) and a map with a NaN texel are refused (BN_EINPUT).
//
// Tolerance. Every term Omega_t L_t B_i(w_t) is >= 0 (radiance and lobes are non-negative), so the float sum's
// error is relative to the moment itself. Per term: the product rgb * Omega rounds once (u = 2^-24), the lobe's
// exponent x = lambda (mu . w - 1) carries the float rounding of mu, w (one u per component) and the dot product (3
// operations), |dx| <= 6 lambda u, so exp's value is off by 6 lambda u relative plus exp's own error, at most
// (3 + 2|x|) ulp by the GLSL specification with |x| <= 2 lambda; summing a chunk of C = 256 terms adds at most
// C u (Higham's gamma_C). Total relative bound (C + 5 + 10 lambda) u per moment. PC (indicator lobes): one float
// sum over the coarse texel's s^2 = (R/n)^2 fine texels, (s^2 + 2) u.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "gpu_test.h"
#include "image/envmap.h"
#include "passes/basis_light.h"
#include "passes/environment.h"
#include "shared.h"

static gpu_context ctx;
static const double U = 5.9604644775390625e-8; // 2^-24

static void check_basis(basis_light_pass *pass, const gpu_environment *env, basis_kind kind, uint32_t r, uint32_t terms, basis_fit fit,
                        const char *map)
{
    basis b;
    CHECK(basis_init(&b, &(basis_desc){.kind = kind, .cube_size = r, .terms = terms, .fit = fit, .what = "test"}) == BN_OK);
    const uint32_t k = b.coeff_count;
    double *mg = calloc(3 * (size_t)k, sizeof *mg), *mc = calloc(3 * (size_t)k, sizeof *mc);
    double *cg = calloc(3 * (size_t)k, sizeof *cg), *cc = calloc(3 * (size_t)k, sizeof *cc), *cm = calloc(3 * (size_t)k, sizeof *cm);
    double *field = calloc(3 * (size_t)b.texel_count, sizeof *field);
    cubemap cube = {0};
    basis_light_out out = {.moments = mg, .cube = &cube};
    CHECK(basis_light_project(&ctx, pass, &b, &env->latlong, 1.0, "test", cg, &out) == BN_OK);
    CHECK(basis_field_from_cubemap(&b, &cube, "test cube", field) == BN_OK);
    basis_moments(&b, field, 3, mc);
    basis_project(&b, BASIS_LIGHT, field, 3, cc);
    basis_from_moments(&b, mc, 3, cm);
    CHECK(memcmp(cc, cm, sizeof *cc * 3 * k) == 0, "%s: project != from_moments(moments)", basis_kind_name(kind));

    double lambda = kind == BASIS_SG ? k * log(2.0) / 2 : 0;
    double s = kind == BASIS_PC ? (double)r / terms : 0;
    double tol = (kind == BASIS_SG ? BASIS_MOM_CHUNK + 5 + 10 * lambda : s * s + 2) * U, worst = 0;
    for (size_t i = 0; i < 3 * (size_t)k; i++) {
        double rel = fabs(mg[i] - mc[i]) / fmax(fabs(mc[i]), 1e-300);
        if (mc[i] == 0) rel = mg[i] == 0 ? 0 : INFINITY;
        worst = fmax(worst, rel);
    }
    CHECK(worst <= tol, "%s %u: GPU moments off the twin by %.3g relative (bound %.3g)", basis_kind_name(kind), terms, worst, tol);

    double dc = 0, nc = 0, minc = INFINITY;
    for (size_t i = 0; i < 3 * (size_t)k; i++) dc += (cg[i] - cc[i]) * (cg[i] - cc[i]), nc += cc[i] * cc[i], minc = fmin(minc, cg[i]);
    double coef_rel = sqrt(dc / nc), cond = kind == BASIS_SG ? b.gram_condition : 1.0;
    printf("  %-3s %-4s %3u terms, R %2u, %-6s: moments max rel %.2e (bound %.2e), coefficients rel L2 %.2e (bound %.2e)\n",
           basis_kind_name(kind), kind == BASIS_SG ? (fit == BASIS_FIT_NNLS ? "nnls" : "ls") : "", terms, r, map, worst, tol,
           coef_rel, 2 * cond * tol);
    if (kind == BASIS_PC || fit == BASIS_FIT_LS)
        CHECK(coef_rel <= 2 * cond * tol, "%s %u: coefficients off by %.3g", basis_kind_name(kind), terms, coef_rel);
    else
        CHECK(minc >= 0, "NNLS coefficient %.3g < 0", minc);
    cubemap_free(&cube);
    free(mg), free(mc), free(cg), free(cc), free(cm), free(field);
    basis_finish(&b);
}

static void test_twin(basis_light_pass *pass)
{
    static const char *maps[] = {"sky", "studio"};
    for (int m = 0; m < 2; m++) {
        image img;
        gpu_environment env;
        CHECK(envmap_open(maps[m], 256, &img) == BN_OK);
        CHECK(gpu_environment_create(&ctx, &img, 1.0f, &env) == BN_OK);
        check_basis(pass, &env, BASIS_SG, 16, 12, BASIS_FIT_LS, maps[m]);
        check_basis(pass, &env, BASIS_SG, 32, 48, BASIS_FIT_LS, maps[m]);
        check_basis(pass, &env, BASIS_SG, 32, 48, BASIS_FIT_NNLS, maps[m]);
        check_basis(pass, &env, BASIS_SG, 16, 130, BASIS_FIT_LS, maps[m]); // K > one workgroup of lobes
        for (uint32_t n = 1; n <= 8; n *= 2) check_basis(pass, &env, BASIS_PC, 32, n, BASIS_FIT_NNLS, maps[m]);
        gpu_environment_destroy(&ctx, &env);
        image_free(&img);
    }
}

static void test_refusals(basis_light_pass *pass)
{
    image img;
    gpu_environment env;
    CHECK(envmap_open("sky", 64, &img) == BN_OK);
    CHECK(gpu_environment_create(&ctx, &img, 1.0f, &env) == BN_OK);
    basis b;
    double c[9 * 3];
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_SH, .cube_size = 8, .sh_order = 3, .what = "test"}) == BN_OK);
    CHECK(basis_light_project(&ctx, pass, &b, &env.latlong, 1.0, "test: expected error", c, NULL) == BN_EINPUT);
    basis_finish(&b);
    gpu_environment_destroy(&ctx, &env);
    // gpu_environment_create refuses a NaN map itself; the pass checks its own sums for whatever image it is given.
    img.px[4 * 100 + 1] = NAN;
    gpu_image raw;
    CHECK(gpu_image_create(&ctx, &(gpu_image_desc){.name = "test.nan_map", .format = VK_FORMAT_R32G32B32A32_SFLOAT, .width = img.width,
                                                   .height = img.height, .usage = VK_IMAGE_USAGE_SAMPLED_BIT}, &raw) == BN_OK);
    CHECK(gpu_image_upload(&ctx, &raw, 0, img.px, (size_t)img.width * img.height * 16) == BN_OK);
    double pc[6 * 3];
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_PC, .cube_size = 8, .terms = 1, .what = "test"}) == BN_OK);
    CHECK(basis_light_project(&ctx, pass, &b, &raw, 1.0, "test: expected error", pc, NULL) == BN_EINPUT);
    basis_finish(&b);
    gpu_image_destroy(&ctx, &raw);
    image_free(&img);
}

int main(void)
{
    gpu_test_init(&ctx, false);
    basis_light_pass pass;
    CHECK(basis_light_pass_create(&ctx, &pass) == BN_OK);
    test_twin(&pass);
    test_refusals(&pass);
    basis_light_pass_destroy(&ctx, &pass);
    gpu_test_finish(&ctx);
    return check_report();
}
