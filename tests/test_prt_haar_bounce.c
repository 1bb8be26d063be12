// Interreflected Haar transport (prt_haar_bounce_bake, CPU; docs/wavelets.md "Interreflection"): a coloured spherical
// cavity against its closed form with a tolerance propagated from the bake's own quadrature error, bounces = 0 bit for
// bit against the shadowed bake, the SH interreflected bake (prt_cpu_bake) under a constant map, the cache (RGB rows,
// transport and bounces in the key), and the memory budget's refusal.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "basis/basis.h"
#include "check.h"
#include "core/log.h"
#include "prt/prt_haar.h"
#include "test_prt_common.h"

static const double RHO[3] = {0.8, 0.5, 0.2};

static prt_haar_settings settings(prt_transport t, int bounces, uint32_t r, double energy_drop, int bits)
{
    prt_haar_settings s;
    prt_haar_settings_default(&s, t);
    s.bounces = bounces, s.cube_size = r, s.energy_drop = energy_drop, s.bits = bits, s.max_edge_m = 0, s.max_vertices = 0;
    return s;
}

static void cavity(scene *out)
{
    scene_builder bd;
    scene_builder_init(&bd, "cavity-rgb");
    scene_material mt = scene_material_diffuse("m", (float)RHO[0], (float)RHO[1], (float)RHO[2]);
    prt_test_add_cavity(&bd, scene_builder_add_material(&bd, &mt), 1.0f, (float)(60 * M_PI / 180), 48, 24);
    scene_builder_finish(&bd, out);
}

// Bakes d (mesh already built, borrowed from m: the caller frees m) with s on the CPU.
static bn_result bake(const prt_mesh *m, const prt_haar_settings *s, prt_haar_data *d)
{
    memset(d, 0, sizeof *d);
    d->mesh = *m;
    return prt_haar_cpu_bake(d, s);
}

static void release(prt_haar_data *d) // frees the rows, not the borrowed mesh
{
    free(d->row_start), free(d->index), free(d->value), free(d->code), free(d->scale);
    memset(d, 0, sizeof *d);
}

// (1/pi) sum_t g(v, t, c) Omega_t, the transport under a constant map of radiance 1 (SH: T_00 Y_00^-1 / ... = the
// same integral, prt.h), from vertex v's row: Parseval against the constant map's coefficients l.
static double constant_response(const prt_haar_data *d, const double *l, uint32_t v, uint32_t c)
{
    double s = 0;
    for (uint64_t e = d->row_start[v]; e < d->row_start[v + 1]; e++) s += l[d->index[e]] * d->value[e * d->channels + (c % d->channels)];
    return s / M_PI;
}

// Cavity (test_prt_common.h): every point of the sphere sees the opening with f = (1 - cos theta_c) / 2, the walls with
// 1 - f, so under a constant map E_B = f sum_{b <= B} (rho (1 - f))^b per colour. Tolerance, derived per vertex from
// the bake's own numbers, not fitted: with e_0(v) = E_0(v) - f (the direct term's quadrature and tessellation error,
// measured from the B = 0 bake) and C(v) = (1/pi) sum_{n.w_t > 0} n.w_t Omega_t (the hemisphere's quadrature), the
// gather's weight is W(v) = C(v) - E_0(v) (every ray that does not escape hits a front face inside), and since a hit
// interpolates E_{B-1} convexly, E_B(v) - want_B = e_0(v) + rho [(W(v) - (1 - f)) want_{B-1} + W(v) ebar] with
// |ebar| <= err_{B-1}, the worst error of the previous bounce: err_B = max_v |e_0| + rho (|W - (1 - f)| want_{B-1} +
// W err_{B-1}), plus float rounding (1e-5 relative: the gather sums in float).
static void test_cavity(void)
{
    scene sc;
    cavity(&sc);
    prt_mesh m;
    CHECK(prt_mesh_build(&sc, 0, 0, &m) == BN_OK);
    const uint32_t R = 8, nv = m.vertex_count;
    const double f = (1 - cos(60 * M_PI / 180)) / 2;
    basis b;
    CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_HAAR, .cube_size = R, .what = "test"}) == BN_OK);
    double *one = malloc(b.texel_count * sizeof *one), *l = malloc(b.texel_count * sizeof *l), *C = calloc(nv, sizeof *C);
    double *e0 = calloc(nv, sizeof *e0);
    for (uint32_t t = 0; t < b.texel_count; t++) one[t] = 1;
    basis_project(&b, BASIS_LIGHT, one, 1, l);
    for (uint32_t v = 0; v < nv; v++)
        for (uint32_t t = 0; t < b.texel_count; t++) {
            double w[3];
            basis_texel_dir(&b, t, w);
            double c = m.normals[3 * v] * w[0] + m.normals[3 * v + 1] * w[1] + m.normals[3 * v + 2] * w[2];
            if (c > 0) C[v] += c * basis_texel_sr(&b, t) / M_PI;
        }
    int bounces[3] = {0, 1, 3};
    double err_prev[3] = {0}, delta0 = 0, dw = 0, wmax = 0;
    for (int bi = 0; bi < 3; bi++) {
        const int B = bounces[bi];
        prt_haar_data d;
        prt_haar_settings s = settings(PRT_INTERREFLECTED, B, R, 0, 0);
        CHECK(bake(&m, &s, &d) == BN_OK);
        CHECK(d.channels == (B ? 3u : 1u));
        for (uint32_t c = 0; c < 3; c++) {
            double want = 0, want_prev = 0, g = 1;
            for (int k = 0; k <= B; k++) want_prev = want, want += f * g, g *= RHO[c] * (1 - f);
            double worst = 0, sum = 0;
            for (uint32_t v = 0; v < nv; v++) {
                double e = constant_response(&d, l, v, c);
                if (B == 0 && c == 0) {
                    e0[v] = e - f;
                    delta0 = fmax(delta0, fabs(e0[v]));
                    dw = fmax(dw, fabs(C[v] - e - (1 - f)));
                    wmax = fmax(wmax, C[v] - e);
                }
                worst = fmax(worst, fabs(e - want)), sum += e;
            }
            double bound = B == 0 ? delta0 : delta0 + RHO[c] * (dw * want_prev + wmax * err_prev[c]);
            bound += 1e-5 * want;
            printf("cavity R %u, %d bounce%s, rho %.1f: mean %.5f, closed form %.5f (%+.2f%%), worst vertex %.4f, derived bound %.4f\n", R,
                   B, B == 1 ? "" : "s", RHO[c], sum / nv, want, 100 * (sum / nv / want - 1), worst, bound);
            CHECK(worst <= bound, "cavity B %d channel %u: worst %g over the bound %g", B, c, worst, bound);
            CHECK(fabs(sum / nv - want) < 0.5 * (want - f) || B == 0, "the bounces add light: mean %g, direct %g, want %g", sum / nv, f, want);
            err_prev[c] = bound;
        }
        release(&d);
    }
    free(one), free(l), free(C), free(e0);
    basis_finish(&b);
    prt_mesh_free(&m);
    scene_free(&sc);
}

static bool same_rows(const prt_haar_data *a, const prt_haar_data *b)
{
    uint32_t nv = a->mesh.vertex_count, ch = a->channels;
    if (ch != b->channels || a->entry_count != b->entry_count || a->coeff_count != b->coeff_count) return false;
    uint64_t n = a->entry_count;
    bool q = a->settings.bits != 0;
    return !memcmp(a->row_start, b->row_start, (nv + 1ull) * 8) && !memcmp(a->index, b->index, n * 4) &&
           !memcmp(a->value, b->value, n * ch * 4) && (!q || (!memcmp(a->code, b->code, n * ch * 2) && !memcmp(a->scale, b->scale, nv * ch * 4ull)));
}

// Bounces = 0 runs the bounce bake's own closest-hit rays and row assembly; it must equal the shadowed CPU bake (any-hit
// rays, prt_haar_cpu_field) bit for bit: an escaped closest-hit ray is exactly a missed any-hit ray.
static void test_zero_bounces(const prt_mesh *m)
{
    int bits[2] = {0, 8};
    for (int i = 0; i < 2; i++) {
        prt_haar_data a, z;
        CHECK(bake(m, &(prt_haar_settings){.transport = PRT_SHADOWED, .cube_size = 8, .energy_drop = 1e-3, .bits = bits[i]}, &a) == BN_OK);
        CHECK(bake(m, &(prt_haar_settings){.transport = PRT_INTERREFLECTED, .cube_size = 8, .energy_drop = 1e-3, .bits = bits[i]}, &z) ==
              BN_OK);
        CHECK(z.channels == 1 && same_rows(&a, &z), "bounces 0 (%d bits) differs from the shadowed bake", bits[i]);
        release(&a), release(&z);
    }
    printf("bounces 0: bit-identical to the shadowed bake (f32 and 8 bits)\n");
}

// Against the SH interreflected bake (prt_cpu_bake, order 1, the C twin of the GPU bake) under a constant map, where
// both estimate the same integral (1/pi) int R(w) max(0, n.w) dw with R gathered from the hits (SH: T_00 l_00 with
// l_00 = 2 sqrt(pi); Haar: the constant map's dot product / pi): the bounce increment E_1 - E_0 of every vertex of the
// floor under a box (313 vertices). Tolerance, from the two estimators' own errors, as means over the vertices: the
// SH bake's is Monte Carlo noise, E|e_SH| = mean |SH(seed 1) - SH(seed 2)| / sqrt 2 (two independent estimates); the
// Haar bake's is the cube quadrature's, E|e_H16| <= mean |H(R = 8) - H(R = 16)| when doubling R at least halves it
// (first order: the visibility edges cut texels); so mean |H16 - SH| <= E|e_H16| + E|e_SH|, times 1.5 for the
// spread of a mean over 313 correlated vertices.
// The SH CPU bake of m (borrowed) with `bounces` (0: shadowed); 0 on success.
static int sh_bake(const prt_mesh *m, uint64_t seed, int bounces, prt_data *d)
{
    prt_settings st;
    prt_settings_default(&st, bounces ? PRT_INTERREFLECTED : PRT_SHADOWED);
    st.order = 1, st.rays = 1024, st.bounces = bounces, st.seed = seed;
    memset(d, 0, sizeof *d);
    d->mesh = *m;
    return prt_cpu_bake(m, &st, d) == BN_OK ? 0 : -1;
}

static void test_against_sh(const prt_mesh *m)
{
    const uint32_t nv = m->vertex_count;
    double *inc[4]; // SH seed 1, SH seed 2, Haar R 8, Haar R 16
    for (int i = 0; i < 4; i++) inc[i] = calloc(nv, sizeof(double));
    for (int k = 0; k < 2; k++) {
        prt_data d0, d1;
        CHECK(sh_bake(m, 1 + 6 * (uint64_t)k, 0, &d0) == 0 && sh_bake(m, 1 + 6 * (uint64_t)k, 1, &d1) == 0);
        for (uint32_t v = 0; v < nv; v++) inc[k][v] = 2 * sqrt(M_PI) * (d1.diffuse[(size_t)v * 3] - d0.diffuse[v]); // red channel
        free(d0.diffuse), free(d1.diffuse);
    }
    for (int k = 0; k < 2; k++) {
        uint32_t r = k ? 16 : 8;
        basis b;
        CHECK(basis_init(&b, &(basis_desc){.kind = BASIS_HAAR, .cube_size = r, .what = "test"}) == BN_OK);
        double *one = malloc(b.texel_count * sizeof *one), *l = malloc(b.texel_count * sizeof *l);
        for (uint32_t t = 0; t < b.texel_count; t++) one[t] = 1;
        basis_project(&b, BASIS_LIGHT, one, 1, l);
        prt_haar_data h0, h1;
        CHECK(bake(m, &(prt_haar_settings){.transport = PRT_SHADOWED, .cube_size = r}, &h0) == BN_OK);
        CHECK(bake(m, &(prt_haar_settings){.transport = PRT_INTERREFLECTED, .bounces = 1, .cube_size = r}, &h1) == BN_OK);
        for (uint32_t v = 0; v < nv; v++) inc[2 + k][v] = constant_response(&h1, l, v, 0) - constant_response(&h0, l, v, 0);
        release(&h0), release(&h1);
        free(one), free(l);
        basis_finish(&b);
    }
    double noise = 0, quad = 0, diff = 0, mean = 0;
    for (uint32_t v = 0; v < nv; v++) {
        noise += fabs(inc[0][v] - inc[1][v]) / sqrt(2.0) / nv, quad += fabs(inc[2][v] - inc[3][v]) / nv;
        diff += fabs(inc[3][v] - 0.5 * (inc[0][v] + inc[1][v])) / nv, mean += inc[3][v] / nv;
    }
    // Against the mean of the two SH bakes, whose noise is 1/sqrt 2 of one's.
    double tol = 1.5 * (quad + noise / sqrt(2.0));
    printf("against SH (order 1, 1024 rays), bounce increment under a constant map: mean %.5f, mean |Haar R 16 - SH| %.5f, "
           "tolerance %.5f (SH noise %.5f, Haar R 8 - R 16 %.5f)\n", mean, diff, tol, noise, quad);
    CHECK(mean > 0.01, "the bounce adds light under the box");
    CHECK(diff <= tol, "Haar and SH bounces differ by %g > %g", diff, tol);
    for (int i = 0; i < 4; i++) free(inc[i]);
}

// The cache: RGB rows round-trip bit for bit (f32, 8- and 16-bit codes, a scale per channel), the key and the reader tell
// transport and bounces apart (a shadowed cache never serves an interreflected render, nor 1 bounce a 2-bounce one),
// and a damaged RGB file is caught.
static void test_cache(const scene *sc, const prt_mesh *m)
{
    mkdir(BOUNCE_TEST_TMP, 0755);
    const char *path = BOUNCE_TEST_TMP "/haar_bounce.prth", *shadowed = BOUNCE_TEST_TMP "/haar_bounce_sh.prth";
    prt_haar_settings s1 = settings(PRT_INTERREFLECTED, 1, 8, 1e-4, 0), s2 = settings(PRT_INTERREFLECTED, 2, 8, 1e-4, 0),
                      sh = settings(PRT_SHADOWED, 0, 8, 1e-4, 0);
    char p1[1024], p2[1024], p0[1024], why[256];
    CHECK(prt_haar_cache_default_path(sc, &s1, p1, sizeof p1) && prt_haar_cache_default_path(sc, &s2, p2, sizeof p2) &&
          prt_haar_cache_default_path(sc, &sh, p0, sizeof p0));
    CHECK(strcmp(p1, p2) && strcmp(p1, p0) && strstr(p1, "-haar-interreflected-"), "cache names %s %s %s", p0, p1, p2);
    int bits[3] = {0, 8, 16};
    for (int i = 0; i < 3; i++) {
        prt_haar_settings s = s1;
        s.bits = bits[i];
        prt_haar_data d, back;
        CHECK(bake(m, &s, &d) == BN_OK);
        d.scene_hash = sc->content_hash;
        CHECK(prt_haar_cache_write(path, &d, true) == BN_OK);
        CHECK(prt_haar_cache_read(path, sc, &s, &back, why, sizeof why) == PRT_CACHE_OK, "%s", why);
        CHECK(back.channels == 3 && same_rows(&d, &back), "RGB rows (%d bits) round trip", bits[i]);
        prt_haar_data_free(&back);
        prt_haar_settings other = s2;
        other.bits = bits[i];
        CHECK(prt_haar_cache_read(path, sc, &other, &back, why, sizeof why) == PRT_CACHE_STALE, "2 bounces from a 1-bounce cache");
        other = sh, other.bits = bits[i];
        CHECK(prt_haar_cache_read(path, sc, &other, &back, why, sizeof why) == PRT_CACHE_STALE, "shadowed from an interreflected cache");
        release(&d);
    }
    // A shadowed cache is not used for interreflected transport.
    prt_haar_data d, back;
    CHECK(bake(m, &sh, &d) == BN_OK);
    d.scene_hash = sc->content_hash;
    CHECK(prt_haar_cache_write(shadowed, &d, true) == BN_OK);
    CHECK(prt_haar_cache_read(shadowed, sc, &s1, &back, why, sizeof why) == PRT_CACHE_STALE);
    CHECK(strstr(why, "shadowed") != NULL, "the reason names the transport: %s", why);
    release(&d);
    // Damage: one byte of the RGB values.
    FILE *fp = fopen(path, "r+b");
    CHECK(fp != NULL);
    if (fp) {
        fseek(fp, -8, SEEK_END);
        int ch = fgetc(fp);
        fseek(fp, -8, SEEK_END);
        fputc(ch ^ 0x40, fp);
        fclose(fp);
    }
    prt_haar_settings s16 = s1;
    s16.bits = 16;
    CHECK(prt_haar_cache_read(path, sc, &s16, &back, why, sizeof why) == PRT_CACHE_CORRUPT, "damaged RGB cache");
    printf("cache: RGB rows round trip (f32, 8, 16 bits); transport and bounces in the key; damage detected\n");
}

// The memory budget: the fields take 32 bytes per vertex and texel, so the largest cube for V vertices is the largest R
// with 32 V 6 R^2 <= 2 GiB; a bake over it is refused with one line before anything is allocated.
static void test_budget(const prt_mesh *cavity_mesh)
{
    CHECK(prt_haar_bounce_max_size(313) == 128 && prt_haar_bounce_max_size(5297) == 32 && prt_haar_bounce_max_size(23000) == 16);
    CHECK(prt_haar_bounce_max_size(cavity_mesh->vertex_count) == 64, "%u vertices: R %u", cavity_mesh->vertex_count,
          prt_haar_bounce_max_size(cavity_mesh->vertex_count));
    int errors = log_error_count();
    prt_haar_data d;
    CHECK(bake(cavity_mesh, &(prt_haar_settings){.transport = PRT_INTERREFLECTED, .bounces = 1, .cube_size = 128}, &d) == BN_EINPUT);
    CHECK(log_error_count() == errors + 1);
    release(&d);
    CHECK(bake(cavity_mesh, &(prt_haar_settings){.transport = PRT_INTERREFLECTED, .bounces = 9, .cube_size = 8}, &d) == BN_EINPUT);
    CHECK(log_error_count() == errors + 2);
    release(&d);
}

int main(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    test_cavity();
    scene sc;
    prt_test_floor_box(&sc);
    prt_mesh m;
    CHECK(prt_mesh_build(&sc, 0, 0, &m) == BN_OK);
    test_zero_bounces(&m);
    test_against_sh(&m);
    test_cache(&sc, &m);
    prt_mesh_free(&m);
    scene_free(&sc);
    scene cs;
    cavity(&cs);
    CHECK(prt_mesh_build(&cs, 0, 0, &m) == BN_OK);
    test_budget(&m);
    prt_mesh_free(&m);
    scene_free(&cs);
    return check_report();
}
