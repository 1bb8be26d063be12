// The split-sum environment light of the raster renderer's glTF material (issue 13; image/ibl.h, passes/ibl.h,
// docs/raster.md): the DFG table against a brute-force double quadrature of the BRDF the path tracer uses
// (shaders/brdf_gltf.h compiled as C), its white furnace (A + B <= 1, the single-scattering loss), the GPU prefilter
// against its C double twin, and the prefilter at roughness 0 against the environment itself.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "brdf_gltf.h"
#include "gpu_test.h"
#include "image/envmap.h"
#include "image/ibl.h"
#include "passes/ibl.h"
#include "shared.h"

static gpu_context ctx;

// integral f(l, v) (n.l) dl of material m at n.v = mu: midpoint rule in (theta, phi) over the hemisphere,
// nt x np cells, dl = sin theta dtheta dphi; theta is spaced as pi/2 s^2 so that cells crowd at the normal and
// the narrow lobe at mu ~ 1 is resolved. Accumulated in double.
static double quad(bg_material m, double mu, int nt, int np)
{
    bg_v3 v = BG_V3((float)sqrt(1 - mu * mu), 0, (float)mu);
    double sum = 0;
    for (int i = 0; i < nt; i++) {
        double s = (i + 0.5) / nt, th = M_PI / 2 * s * s, dth = M_PI / 2 * 2 * s / nt;
        for (int j = 0; j < np; j++) {
            double ph = 2 * M_PI * (j + 0.5) / np;
            bg_v3 l = BG_V3((float)(sin(th) * cos(ph)), (float)(sin(th) * sin(ph)), (float)cos(th));
            sum += bg_eval(m, l, v).x * cos(th) * sin(th) * dth * (2 * M_PI / np);
        }
    }
    return sum;
}

// (A, B, C) by quadrature: a white metal gives A + B, a black metal B (F = (1 - c)^5), a white dielectric
// (1 - 0.04) C + 0.04 A + B.
static void dfg_quad(double mu, double roughness, int nt, int np, double out[3])
{
    bg_material m = {.base = BG_V3(1, 1, 1), .metallic = 1, .roughness = (float)roughness, .aniso_cos = 1};
    double ab = quad(m, mu, nt, np);
    m.base = BG_V3(0, 0, 0);
    double b = quad(m, mu, nt, np);
    m.base = BG_V3(1, 1, 1), m.metallic = 0;
    double d = quad(m, mu, nt, np);
    out[0] = ab - b, out[1] = b, out[2] = (d - BG_DIELECTRIC_F0 * (ab - b) - b) / (1 - BG_DIELECTRIC_F0);
}

// The table's nodes (512 Hammersley points) against the quadrature. Tolerance per node, derived here: the table's
// own integration error, estimated as |table(512) - table(8192)| (QMC error falls roughly as 1/N, so the 8192-point
// value is ~16x closer), plus the quadrature's, estimated as |quad(n) - quad(n/2)|, each doubled, plus 2e-4
// (float evaluation of the BRDF, accumulated in double).
static void test_dfg_quadrature(void)
{
    static const double mus[] = {0.1, 0.3, 0.5, 0.75, 1.0}, rs[] = {0.3, 0.5, 0.7, 1.0};
    double worst = 0, wmu = 0, wr = 0, wfine = 0;
    for (size_t a = 0; a < sizeof mus / sizeof *mus; a++)
        for (size_t b = 0; b < sizeof rs / sizeof *rs; b++) {
            double t[3], fine[3], q[3], q2[3];
            ibl_dfg_d(mus[a], rs[b], 512, t);
            ibl_dfg_d(mus[a], rs[b], 8192, fine);
            dfg_quad(mus[a], rs[b], 512, 256, q);
            dfg_quad(mus[a], rs[b], 256, 128, q2);
            for (int c = 0; c < 3; c++) {
                double tol = 2 * fabs(t[c] - fine[c]) + 2 * fabs(q[c] - q2[c]) + 2e-4;
                CHECK(fabs(t[c] - q[c]) <= tol, "mu %.2f roughness %.2f channel %c: table %.5f, quadrature %.5f (tol %.2g)",
                      mus[a], rs[b], "ABC"[c], t[c], q[c], tol);
                if (fabs(t[c] - q[c]) > worst) worst = fabs(t[c] - q[c]), wmu = mus[a], wr = rs[b], wfine = fabs(fine[c] - q[c]);
            }
        }
    printf("  DFG table (512 points) vs quadrature: worst |difference| %.2g over 20 nodes x (A, B, C), at mu %.2f roughness "
           "%.2f (8192 points there: %.2g)\n", worst, wmu, wr, wfine);
}

// White furnace: a white metal reflects A + B of a constant environment; single scattering can only lose energy,
// so A + B <= 1 at every node, + 3e-3: the table's integration error, largest at the grazing node mu = 0.016 (1024
// points; measured against 8192 points: 2.4e-3 with 512, under 2e-3 with 1024). The loss 1 - (A + B) grows with
// roughness (no multiple scattering): at roughness 1, mu = 1 it is 1 - ln 2 exactly (D = 1/pi, V = 1/2 / (n.l + 1):
// E = int_0^1 x / (x + 1) dx), checked against the table and the quadrature. The white dielectric's
// 0.96 C + 0.04 A + B is not bounded by 1 (ibl.h: the glTF mix at grazing angles): printed only.
static void test_dfg_furnace(void)
{
    const uint32_t n = IBL_DFG_SIZE;
    float *t = malloc(sizeof(float) * 4 * n * n);
    ibl_dfg_table(n, 1024, t);
    double worst = -1, worst_d = -1;
    for (uint32_t i = 0; i < n * n; i++) {
        double e = t[4 * i] + t[4 * i + 1], d = (1 - BG_DIELECTRIC_F0) * t[4 * i + 2] + BG_DIELECTRIC_F0 * t[4 * i] + t[4 * i + 1];
        CHECK(e <= 1 + 3e-3, "node (%u, %u): A + B = %.4f", i % n, i / n, e);
        worst = fmax(worst, e), worst_d = fmax(worst_d, d);
        CHECK(t[4 * i] >= 0 && t[4 * i + 1] >= 0 && t[4 * i + 2] >= 0, "node %u: negative entry", i);
    }
    const float *r1 = t + 4 * ((size_t)(n - 1) * n + (n - 1)), *r05 = t + 4 * ((size_t)(n / 2) * n + (n - 1));
    double q[3];
    dfg_quad(1.0, 1.0, 512, 256, q);
    printf("  furnace: max A + B %.4f, max dielectric %.4f; loss 1 - (A + B) at mu 1: roughness 0.5 %.4f, 1.0 %.4f "
           "(quadrature %.4f)\n", worst, worst_d, 1 - (r05[0] + r05[1]), 1 - (r1[0] + r1[1]), 1 - (q[0] + q[1]));
    CHECK(fabs((r1[0] + r1[1]) - (1 - M_LN2)) <= 1e-3 && fabs((q[0] + q[1]) - (1 - M_LN2)) <= 1e-3,
          "albedo at roughness 1, mu 1: table %.5f, quadrature %.5f, exact 1 - ln 2 = %.5f", r1[0] + r1[1], q[0] + q[1], 1 - M_LN2);
    free(t);
}

// A test environment with smooth and sharp features: a sky gradient, a bright disc (a "sun", 40x) and a checker band.
static void make_env(image *env, uint32_t w, uint32_t h)
{
    BN_CHECK(image_alloc(env, w, h, "ibl test env") == BN_OK);
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++) {
            double d[3];
            envmap_dir_d((x + 0.5) / w, (y + 0.5) / h, d);
            float *p = image_at(env, x, y);
            double sun = d[0] * 0.6 + d[1] * 0.8 > 0.97 ? 40 : 0, check = fabs(d[1]) < 0.2 && ((x / 4 + y / 4) & 1) ? 2 : 0;
            p[0] = (float)(0.2 + 0.5 * fmax(d[1], 0) + sun + check), p[1] = (float)(0.3 + 0.4 * fmax(d[1], 0) + sun), p[2] = (float)(0.6 + sun * 0.5 + check);
            p[3] = 1;
        }
}

static bool prefilter_gpu(const image *img, const gpu_ibl_desc *d, float *out)
{
    gpu_environment env;
    if (gpu_environment_create(&ctx, img, 1, &env) != BN_OK) {
        CHECK(false, "gpu_environment_create");
        return false;
    }
    gpu_ibl ibl;
    bn_result r = gpu_ibl_create(&ctx, &env, d, &ibl);
    CHECK(r == BN_OK, "gpu_ibl_create");
    size_t layer = (size_t)d->width * d->height * 4;
    for (uint32_t k = 0; !r && k < d->layers; k++) r = gpu_image_readback(&ctx, &ibl.specular, k, out + k * layer, layer * sizeof(float));
    if (!r) printf("  prefilter: %u layers of %u x %u, %u samples: %.1f ms\n", d->layers, d->width, d->height, d->samples, ibl.prefilter_ms);
    gpu_ibl_destroy(&ctx, &ibl);
    gpu_environment_destroy(&ctx, &env);
    return r == BN_OK;
}

// GPU = C twin at three roughnesses. Tolerance: both read the same texels with the same bilinear weights; they differ
// by float arithmetic: the sum of 128 weighted terms (relative 128 x 2^-24 ~ 1e-5) and directions rounded to float
// (~1e-6 rad, i.e. 2e-5 texel at 64 texels across: a weight change of that much times the largest texel step, 40).
// Bound: 1e-5 relative + 2e-5 x 40 ~ 1e-3 absolute; checked at 2e-3 + 1e-4 relative.
static void test_prefilter_twin(void)
{
    image env;
    make_env(&env, 64, 32);
    const float rough[3] = {0.25f, 0.5f, 1.0f};
    gpu_ibl_desc d = {.name = "test.ibl", .width = 32, .height = 16, .samples = 128, .layers = 3, .roughness = rough};
    size_t layer = (size_t)d.width * d.height * 4;
    float *gpu = malloc(sizeof(float) * layer * 3), *cpu = malloc(sizeof(float) * layer);
    if (prefilter_gpu(&env, &d, gpu))
        for (int k = 0; k < 3; k++) {
            ibl_prefilter_d(&env, d.width, d.height, rough[k], d.samples, 0, d.height, cpu);
            double worst = 0;
            uint32_t bad = 0;
            for (size_t i = 0; i < layer; i++) {
                double e = fabs(gpu[k * layer + i] - cpu[i]);
                worst = fmax(worst, e);
                bad += e > 2e-3 + 1e-4 * fabs(cpu[i]);
            }
            printf("  prefilter roughness %.2f: GPU vs C twin worst |difference| %.2g\n", rough[k], worst);
            CHECK(bad == 0, "roughness %.2f: %u texels differ (worst %.3g)", rough[k], bad, worst);
        }
    free(gpu);
    free(cpu);
    image_free(&env);
}

// Roughness 0 (alpha = 1e-3): each output texel is the environment's texel at the same centre, up to the lobe's
// width. The samples' l lie at angle 2 theta_h from the centre, theta_h ~ alpha sqrt(u / (1 - u)), mean over u
// (pi / 2) alpha: bilinear lookups that far off the centre mix in a neighbour by (pi alpha) / (texel angle). Per
// texel the tolerance is twice that times the largest difference to its 8 neighbours, the texel angle the smaller
// of pi / H and 2 pi sin(theta) / W (rows shrink towards the poles), + 1e-5 (float).
static void test_prefilter_mirror(void)
{
    image env;
    make_env(&env, 64, 32);
    const float rough[1] = {0};
    gpu_ibl_desc d = {.name = "test.ibl0", .width = 64, .height = 32, .samples = 16, .layers = 1, .roughness = rough};
    float *gpu = malloc(sizeof(float) * 64 * 32 * 4);
    if (prefilter_gpu(&env, &d, gpu)) {
        double worst = 0, worst_ratio = 0;
        uint32_t bad = 0;
        for (uint32_t y = 0; y < 32; y++)
            for (uint32_t x = 0; x < 64; x++) {
                double texel = fmin(M_PI / 32, 2 * M_PI * sin(M_PI * (y + 0.5) / 32) / 64), spread = 2 * M_PI * 1e-3 / texel;
                for (int c = 0; c < 4; c++) {
                    double e = image_at(&env, x, y)[c], step = 0;
                    for (int dy = -1; dy <= 1; dy++)
                        for (int dx = -1; dx <= 1; dx++) {
                            int yy = (int)y + dy, xx = ((int)x + dx + 64) % 64;
                            if (yy >= 0 && yy < 32) step = fmax(step, fabs(image_at(&env, (uint32_t)xx, (uint32_t)yy)[c] - e));
                        }
                    double diff = fabs(gpu[4 * (y * 64 + x) + c] - e), tol = spread * step + 1e-5;
                    worst = fmax(worst, diff), worst_ratio = fmax(worst_ratio, diff / tol);
                    bad += diff > tol;
                }
            }
        printf("  prefilter roughness 0 vs the environment: worst |difference| %.2g, worst difference / tolerance %.2f\n", worst, worst_ratio);
        CHECK(bad == 0, "roughness 0: %u texels differ from the map beyond the lobe's spread (worst %.3g)", bad, worst);
    }
    free(gpu);
    image_free(&env);
}

int main(void)
{
    test_dfg_quadrature();
    test_dfg_furnace();
    gpu_test_init(&ctx, true);
    test_prefilter_twin();
    test_prefilter_mirror();
    gpu_test_finish(&ctx);
    return check_report();
}
