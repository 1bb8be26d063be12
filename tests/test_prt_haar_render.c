// Haar relighting on the GPU (src/passes/prt_haar_render.h, docs/wavelets.md "Relighting") against its C twin,
// under validation incl. synchronization validation. The transport rows are built on the CPU (support/haar_rows.h:
// the unshadowed max(0, n.w) Omega_t of a sphere's vertices, Haar-transformed, every non-zero coefficient kept), so
// the test checks the relighting alone: the GPU lighting + selection + sparse products per vertex against
// basis_select and basis_row_dot in double on the same cube; a constant map with every term kept against the
// direct texel sum (about pi for an upward vertex, so D = 1 per unit albedo); one bright texel against
// V max(0, n.w) Omega of its direction; the error against all terms falling with K; frame reuse (test_reuse);
// refusals; finite images.
//
// Tolerance (derived). The GPU forms D = fl(s_f fl(sum_e v_e l_e)) in float, v_e the rows' float values (the
// twin reads the same floats), l_e the float lighting vector, s_f = float(s), s = scale / pi. A sum of n products
// in float (fused or not) is within gamma_n sum_e |v_e| |l_e| of the exact one (Higham, "Accuracy and stability",
// 3.1; gamma_n = n u / (1 - n u), u = 2^-24), and s_f and the product add two roundings of |D|: gamma_(n+3) covers
// all three. The twin's lighting lc differs from the GPU's lg by the transform's float rounding (test_haar_gpu
// bounds it), which changes the product by at most sum_e |v_e| |lg_e - lc_e|: that sum, computed from the two
// vectors read back, is the second term. So per vertex and channel
//     |D_gpu - s sum_e v_e lc_e|  <=  s (gamma_(n+3) sum_e |v_e| |lg_e| + sum_e |v_e| |lg_e - lc_e|)  (+ slack)
// where the slack, for the closed forms (references built from the exact double transport instead of the float
// values), is s u sum_e |v_e| |lc_e|: each stored value is the double coefficient rounded to float.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "gpu_test.h"
#include "image/envmap.h"
#include "passes/cube_convert.h"
#include "passes/prt_haar_render.h"
#include "passes/sh_project.h"
#include "scene/build.h"
#include "sh/sh.h"
#include "shared.h"
#include "support/haar_rows.h"

#define U_FLOAT (1.0 / 16777216.0)
#define R_TEST 16u                    // 1536 coefficients: every rule and K in seconds on lavapipe under ASan
#define SIZE 64u
// Haar K = 1 %'s excess frame-to-frame change measured on 2026-12-24 (test_stability; lavapipe; resampled with the
// tent, the default), per rule: the magnitude rule's 16 % per degree is the instability docs/wavelets.md "Stability"
// reports, not a target.
#define STAB_LINEAR 0.0300
#define STAB_MAGNITUDE 0.1577
#define STAB_AREA 0.0387
#define STAB_TRANSPORT 0.0327

static gpu_context ctx;

static double gamma_n(double n) { return n * U_FLOAT / (1 - n * U_FLOAT); }

typedef struct bed {
    scene sc;
    prt_haar_data hd;
    gpu_scene gs;
    gpu_environment env;
    render_camera cam;
    prt_haar_renderer r;
    uint32_t n;          // coefficients
} bed;

typedef struct frame {
    float *d;            // per-vertex D (3 per vertex)
    double *light;       // the GPU's dense lighting vector, 3 per coefficient
    uint32_t *kept, k;
} frame;

static void bed_init(bed *b, const image *env_img)
{
    scene_builder bd;
    scene_builder_init(&bd, "ball");
    scene_material mt = scene_material_diffuse("m", 0.8f, 0.7f, 0.6f);
    scene_builder_add_uv_sphere(&bd, "ball", scene_builder_add_material(&bd, &mt), m4_identity(), 1, 24, 12);
    scene_builder_finish(&bd, &b->sc);
    BN_CHECK(haar_rows_unshadowed(&b->sc, R_TEST, 0, &b->hd) == BN_OK);
    b->n = b->hd.coeff_count;
    CHECK(gpu_scene_create(&ctx, &b->sc, &b->gs) == BN_OK);
    CHECK(gpu_environment_create(&ctx, env_img, 1.0f, &b->env) == BN_OK);
    camera_look_at(&b->cam, v3(0, 0.3f, 3.2f), v3(0, 0, 0), 0.6f, SIZE, SIZE, 0.05f, 20);
    prt_haar_render_settings s = {.base = {.width = SIZE, .height = SIZE, .timer_slots = 1}, .rule = BASIS_SELECT_MAGNITUDE};
    BN_CHECK(prt_haar_renderer_create(&ctx, &b->hd, &s, &b->r) == BN_OK);
}

static void bed_finish(bed *b)
{
    prt_haar_renderer_destroy(&ctx, &b->r);
    gpu_environment_destroy(&ctx, &b->env);
    gpu_scene_destroy(&ctx, &b->gs);
    haar_rows_free(&b->hd);
    scene_free(&b->sc);
}

// One frame with `rule` and k terms, of the environment (cube NULL) or of `cube`; the image must be finite.
static void render(bed *b, basis_select_rule rule, uint32_t k, const gpu_image *cube, frame *out)
{
    CHECK(prt_haar_renderer_select(&b->r, rule, k, "test") == BN_OK);
    VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.prt_haar");
    gpu_timer_frame_begin(&ctx, &b->r.light_pass.timer, cmd);
    gpu_timer_frame_begin(&ctx, &b->r.base.timer, cmd);
    prt_haar_record(&ctx, cmd, &b->r, &b->gs, &b->env, &b->cam, cube);
    CHECK(gpu_cmd_submit_wait(&ctx, cmd, NULL) == BN_OK);
    image img;
    CHECK(image_alloc(&img, SIZE, SIZE, "test") == BN_OK);
    CHECK(gpu_image_readback(&ctx, &b->r.base.hdr, 0, img.px, SIZE * SIZE * 16) == BN_OK);
    uint32_t bad = 0;
    for (size_t i = 0; i < SIZE * SIZE * 4; i++) bad += !isfinite(img.px[i]);
    CHECK(bad == 0, "%u non-finite values in the image", bad);
    image_free(&img);
    const uint32_t nv = b->hd.mesh.vertex_count;
    out->d = malloc(nv * 12);
    out->light = malloc(3 * b->n * sizeof *out->light);
    out->kept = malloc(b->n * sizeof *out->kept);
    CHECK(prt_renderer_read_diffuse(&ctx, &b->r.base, out->d) == BN_OK);
    CHECK(haar_light_read_selection(&ctx, &b->r.lighting, out->light, out->kept, NULL, &out->k) == BN_OK);
    CHECK(out->k == k, "kept %u of %u", out->k, k);
}

static void frame_free(frame *f) { free(f->d), free(f->light), free(f->kept); }

// The GPU's D against s * basis_row_dot(row, lc) for every vertex within the bound at the top of the file (slack:
// whether to add the float rounding of the stored values). Returns the worst error / bound.
static double check_twin(const bed *b, const frame *f, const double *lc, bool slack, const char *label)
{
    const double s = 1.0 / M_PI;
    double *scratch = malloc(b->n * sizeof *scratch), worst = 0, largest = 0;
    uint32_t fails = 0;
    for (uint32_t v = 0; v < b->hd.mesh.vertex_count; v++) {
        basis_sparse_row row;
        haar_rows_view(&b->hd, v, scratch, &row);
        double dot[3];
        basis_row_dot(&row, lc, 3, dot);
        for (int c = 0; c < 3; c++) {
            double a = 0, dl = 0, al = 0;
            for (uint32_t e = 0; e < row.count; e++) {
                const size_t i = 3 * (size_t)row.index[e] + c;
                a += fabs(row.value[e] * f->light[i]), dl += fabs(row.value[e]) * fabs(f->light[i] - lc[i]);
                al += fabs(row.value[e] * lc[i]);
            }
            const double bound = s * (gamma_n(row.count + 3.0) * a + dl + (slack ? U_FLOAT * al : 0)) + 1e-300;
            const double err = fabs(f->d[3 * v + c] - s * dot[c]);
            worst = fmax(worst, err / bound), largest = fmax(largest, fabs(s * dot[c]));
            fails += err > bound;
        }
    }
    free(scratch);
    printf("%s: worst |D_gpu - D_twin| = %.3g of the bound (largest D %.3g)\n", label, worst, largest);
    CHECK(fails == 0, "%s: %u vertex channels outside the bound", label, fails);
    return worst;
}

// The twin's lighting: the cube the GPU resampled (read back), basis_project(BASIS_LIGHT), basis_select(rule, k).
static void twin_lighting_coherent(bed *b, basis_select_rule rule, uint32_t k, const gpu_image *cube, const unsigned char *prev,
                                   double h, double *lc, uint32_t *kept);

static void twin_lighting(bed *b, basis_select_rule rule, uint32_t k, const gpu_image *cube, double *lc, uint32_t *kept)
{
    twin_lighting_coherent(b, rule, k, cube, NULL, 0, lc, kept);
}

// The same with the hysteresis: prev = the previous frame's kept flags, h its factor (basis_select_coherent).
static void twin_lighting_coherent(bed *b, basis_select_rule rule, uint32_t k, const gpu_image *cube, const unsigned char *prev,
                                   double h, double *lc, uint32_t *kept)
{
    cubemap cm;
    CHECK(cube_convert_readback(&ctx, cube ? (gpu_image *)cube : &b->r.lighting.cube, &cm) == BN_OK);
    double *field = malloc(3 * b->n * sizeof *field), *w = malloc(b->n * sizeof *w);
    CHECK(basis_field_from_cubemap(&b->r.lighting.basis, &cm, "test", field) == BN_OK);
    basis_project(&b->r.lighting.basis, BASIS_LIGHT, field, 3, lc);
    prt_haar_transport_summary(&b->hd, w);
    CHECK(basis_select_coherent(&b->r.lighting.basis, rule, k, w, lc, 3, prev, (float)h, kept, "test") == BN_OK);
    free(field), free(w);
    cubemap_free(&cm);
}

// A constant map of radiance 1, every term kept: pi D_v = sum_t max(0, n.w_t) Omega_t, the cube quadrature of
// the cosine (pi exactly in the limit); D = 1 for the top vertex to the quadrature's error. R is even, so no texel
// straddles the horizon of n = +Y (the side faces' middle line is a texel edge): the midpoint rule on a smooth
// integrand, whose error shrinks as 1/R^2; 1 % at R = 16 is a loose bound on it (printed).
static void test_constant(void)
{
    image env;
    BN_CHECK(image_alloc(&env, 64, 32, "constant") == BN_OK);
    for (size_t i = 0; i < 64 * 32; i++) env.px[4 * i] = env.px[4 * i + 1] = env.px[4 * i + 2] = env.px[4 * i + 3] = 1;
    bed b;
    bed_init(&b, &env);
    frame f;
    render(&b, BASIS_SELECT_MAGNITUDE, b.n, NULL, &f);
    // Exact lighting: each face's scaling coefficient is R times its mean (1), every wavelet 0 (basis/haar.h).
    double *le = calloc(3 * b.n, sizeof *le);
    for (int face = 0; face < 6; face++)
        for (int c = 0; c < 3; c++) le[3 * (size_t)face * R_TEST * R_TEST + c] = R_TEST;
    check_twin(&b, &f, le, true, "constant map, all terms");
    // The twin's product with the exact lighting is the texel sum (Parseval), to the float rounding of the values.
    double worst_parseval = 0, top_d = 0, top_y = -2;
    for (uint32_t v = 0; v < b.hd.mesh.vertex_count; v++) {
        const float *nr = b.hd.mesh.normals + 3 * v;
        double sum = 0, dir[3];
        for (uint32_t t = 0; t < b.n; t++) {
            basis_texel_dir(&b.r.lighting.basis, t, dir);
            sum += fmax(0, nr[0] * dir[0] + nr[1] * dir[1] + nr[2] * dir[2]) * basis_texel_sr(&b.r.lighting.basis, t);
        }
        worst_parseval = fmax(worst_parseval, fabs(f.d[3 * v] * M_PI - sum) / sum);
        if (nr[1] > top_y) top_y = nr[1], top_d = f.d[3 * v + 1];
    }
    printf("constant map: pi D against the texel sum within %.3g relative; top vertex (n.y = %.4f) D = %.5f\n", worst_parseval,
           top_y, top_d);
    CHECK(worst_parseval < 1e-5, "pi D = sum max(0, n.w) Omega: %g", worst_parseval);
    CHECK(top_y > 0.999 && fabs(top_d - 1) < 0.01, "upward vertex: D = %g, expected 1 (pi / pi)", top_d);
    free(le);
    frame_free(&f);
    bed_finish(&b);
    image_free(&env);
}

// One bright texel t of radiance E (a cube given directly, not resampled), every term kept: pi D_v = E max(0,
// n.w_t) Omega_t. The twin's lighting is the double transform of the same cube.
static void test_bright_texel(void)
{
    image env;
    BN_CHECK(image_alloc(&env, 8, 4, "black") == BN_OK); // the background only; the cube is the light
    bed b;
    bed_init(&b, &env);
    cubemap cm;
    BN_CHECK(cubemap_alloc(&cm, R_TEST, "bright texel") == BN_OK);
    const int face = CUBE_POS_Y;
    const uint32_t x = 5, y = 9, t = ((uint32_t)face * R_TEST + y) * R_TEST + x;
    const float E = 1000;
    for (int c = 0; c < 3; c++) cubemap_at(&cm, face, x, y)[c] = E;
    gpu_image cube;
    CHECK(sh_gpu_upload_cube(&ctx, &cm, "test.bright", &cube) == BN_OK);
    frame f;
    render(&b, BASIS_SELECT_MAGNITUDE, b.n, &cube, &f);
    double *field = malloc(3 * b.n * sizeof *field), *lc = malloc(3 * b.n * sizeof *lc);
    CHECK(basis_field_from_cubemap(&b.r.lighting.basis, &cm, "test", field) == BN_OK);
    basis_project(&b.r.lighting.basis, BASIS_LIGHT, field, 3, lc);
    check_twin(&b, &f, lc, true, "one bright texel, all terms");
    double dir[3], lit = 0;
    basis_texel_dir(&b.r.lighting.basis, t, dir);
    const double sr = basis_texel_sr(&b.r.lighting.basis, t);
    // Against the closed form: the bound of check_twin (slack included) holds for it as well; here the float error
    // of the product is what is left, relative to E Omega / pi.
    double worst = 0;
    for (uint32_t v = 0; v < b.hd.mesh.vertex_count; v++) {
        const float *nr = b.hd.mesh.normals + 3 * v;
        const double want = E * fmax(0, nr[0] * dir[0] + nr[1] * dir[1] + nr[2] * dir[2]) * sr / M_PI;
        worst = fmax(worst, fabs(f.d[3 * v] - want) / (E * sr / M_PI));
        lit += want > 0;
    }
    printf("one bright texel: %g of the vertices lit, |D - E cos Omega / pi| <= %.3g of E Omega / pi\n",
           lit / b.hd.mesh.vertex_count, worst);
    CHECK(lit > 0 && worst < 1e-4, "bright texel: %g", worst);
    free(field), free(lc);
    frame_free(&f);
    gpu_image_destroy(&ctx, &cube);
    cubemap_free(&cm);
    bed_finish(&b);
    image_free(&env);
}

// A sky with a sun (all frequencies): every rule at K = 1 % (the default) and 10 %, the GPU's kept set equal to
// basis_select's on the resampled cube, and D equal to the twin's within the bound, by either walk of the product.
static void test_sky_rules(bed *b)
{
    const basis_select_rule rules[] = {BASIS_SELECT_LINEAR, BASIS_SELECT_MAGNITUDE, BASIS_SELECT_AREA, BASIS_SELECT_TRANSPORT};
    const uint32_t ks[] = {prt_haar_default_terms(R_TEST), b->n / 10};
    double *lc = malloc(3 * b->n * sizeof *lc);
    uint32_t *kept = malloc(b->n * sizeof *kept);
    uint32_t same_bits = 0, pairs = 0;
    for (size_t ri = 0; ri < 4; ri++)
        for (size_t ki = 0; ki < 2; ki++) {
            frame f[2];
            for (int w = 0; w < 2; w++) { // both walks of the product: the row's entries, the kept terms
                b->r.walk = w ? PRT_HAAR_WALK_KEPT : PRT_HAAR_WALK_ROWS;
                render(b, rules[ri], ks[ki], NULL, &f[w]);
                twin_lighting(b, rules[ri], ks[ki], NULL, lc, kept);
                uint32_t diff = 0;
                for (uint32_t q = 0; q < f[w].k; q++) diff += f[w].kept[q] != kept[q];
                char label[96];
                snprintf(label, sizeof label, "sky, %s, K = %u, %s walk", basis_select_name(rules[ri]), ks[ki], w ? "kept" : "row");
                CHECK(diff == 0, "%s: %u kept terms differ from basis_select's", label, diff);
                check_twin(b, &f[w], lc, false, label);
            }
            pairs++;
            same_bits += !memcmp(f[0].d, f[1].d, b->hd.mesh.vertex_count * 12);
            frame_free(&f[0]), frame_free(&f[1]);
        }
    b->r.walk = PRT_HAAR_WALK_AUTO;
    // The same terms in the same order: the walks may differ only where the compiler contracts differently.
    printf("the two walks gave the same bits in %u of %u frames\n", same_bits, pairs);
    free(lc), free(kept);
}

// The error against all terms, RMS over vertices of D_K - D_all, falls as K grows (magnitude rule: each K keeps
// the K largest, a superset of the smaller K's, so the lighting's L2 error falls, checked too), and is 0 at all.
// Per vertex it is within Cauchy-Schwarz, |D_K - D_all| <= s ||T_v|| ||l_all - l_K|| plus both frames' rounding.
static void test_monotone(bed *b)
{
    const uint32_t ks[] = {6, 15, 61, 154, 614, b->n};
    const size_t nk = sizeof ks / sizeof *ks;
    const uint32_t nv = b->hd.mesh.vertex_count;
    frame all;
    render(b, BASIS_SELECT_MAGNITUDE, b->n, NULL, &all);
    double prev_rms = INFINITY, prev_l2 = INFINITY, *scratch = malloc(b->n * sizeof *scratch);
    for (size_t q = 0; q < nk; q++) {
        frame f;
        render(b, BASIS_SELECT_MAGNITUDE, ks[q], NULL, &f);
        double l2[3] = {0}, sq = 0;
        for (uint32_t i = 0; i < b->n; i++)
            for (int c = 0; c < 3; c++) l2[c] += pow(all.light[3 * i + c] - f.light[3 * i + c], 2);
        uint32_t cs_fails = 0;
        for (uint32_t v = 0; v < nv; v++) {
            basis_sparse_row row;
            haar_rows_view(&b->hd, v, scratch, &row);
            double tn = 0;
            for (uint32_t e = 0; e < row.count; e++) tn += row.value[e] * row.value[e];
            for (int c = 0; c < 3; c++) {
                double a = 0;
                for (uint32_t e = 0; e < row.count; e++)
                    a += fabs(row.value[e]) * (fabs(all.light[3 * row.index[e] + c]) + fabs(f.light[3 * row.index[e] + c]));
                const double dd = f.d[3 * v + c] - all.d[3 * v + c];
                sq += dd * dd;
                cs_fails += fabs(dd) > (sqrt(tn * l2[c]) + gamma_n(row.count + 3.0) * a) / M_PI;
            }
        }
        const double rms = sqrt(sq / (3.0 * nv)), l2sum = sqrt(l2[0] + l2[1] + l2[2]);
        printf("K = %4u: RMS |D_K - D_all| = %.4g, lighting L2 error %.4g\n", ks[q], rms, l2sum);
        CHECK(cs_fails == 0, "K = %u: %u vertex channels beyond Cauchy-Schwarz", ks[q], cs_fails);
        CHECK(rms <= prev_rms && l2sum <= prev_l2, "K = %u: error grew (%g after %g)", ks[q], rms, prev_rms);
        if (ks[q] == b->n) CHECK(rms == 0, "all terms: D_K = D_all bit for bit");
        prev_rms = rms, prev_l2 = l2sum;
        frame_free(&f);
    }
    free(scratch);
    frame_free(&all);
}

// Wavelets do not rotate: --rotate resamples the rotated map (cube_convert_record_rotated). Yaw +90 degrees shifts
// the lat-long image left by W/4 (sh.h), so the cube resampled from the map rotated by yaw 90 must equal the cube
// resampled from the unrotated map shifted by W/4 columns. Both look up the same texels at directions that differ
// by float rounding only, mostly in atan: Vulkan allows atan 4096 ulp, so u and v may differ by
// delta = 4096 u pi / (2 pi) = 2048 u of a turn (at most 2048 u W, 2048 u H texels), and a bilinear lookup moves by
// at most delta times the largest step between neighbouring texels per axis; plus 1e-5 of the largest texel for the
// rounding of the k x k weighted sums. D follows from the lighting read back as in check_twin.
static void test_rotation(bed *b, const image *sky)
{
    const uint32_t K = prt_haar_default_terms(R_TEST), W = sky->width, H = sky->height;
    frame f0, f1, f2;
    cubemap c0, c1, c2;
    render(b, BASIS_SELECT_MAGNITUDE, K, NULL, &f0);
    CHECK(cube_convert_readback(&ctx, &b->r.lighting.cube, &c0) == BN_OK);
    double rot[3][3], id[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    sh_rotation_matrix_euler_deg(90, 0, 0, rot);
    gpu_environment_rotate(&b->env, rot);
    render(b, BASIS_SELECT_MAGNITUDE, K, NULL, &f1);
    CHECK(cube_convert_readback(&ctx, &b->r.lighting.cube, &c1) == BN_OK);
    gpu_environment_rotate(&b->env, id);
    image shifted;
    BN_CHECK(image_alloc(&shifted, W, H, "shifted") == BN_OK);
    for (uint32_t y = 0; y < H; y++)
        for (uint32_t x = 0; x < W; x++) memcpy(&shifted.px[4 * ((size_t)y * W + x)], &sky->px[4 * ((size_t)y * W + (x + W / 4) % W)], 16);
    gpu_environment keep = b->env;
    CHECK(gpu_environment_create(&ctx, &shifted, 1.0f, &b->env) == BN_OK);
    render(b, BASIS_SELECT_MAGNITUDE, K, NULL, &f2);
    CHECK(cube_convert_readback(&ctx, &b->r.lighting.cube, &c2) == BN_OK);
    gpu_environment_destroy(&ctx, &b->env);
    b->env = keep;
    double step = 0, top = 0;
    for (uint32_t y = 0; y < H; y++)
        for (uint32_t x = 0; x < W; x++)
            for (int c = 0; c < 3; c++) {
                const float *p = &sky->px[4 * ((size_t)y * W + x) + c];
                top = fmax(top, *p);
                step = fmax(step, fabs(sky->px[4 * ((size_t)y * W + (x + 1) % W) + c] - *p));
                if (y + 1 < H) step = fmax(step, fabs(p[4 * W] - *p));
            }
    const double tol = 2048 * U_FLOAT * (W + H) * step + 1e-5 * top;
    double worst = 0, moved = 0;
    for (uint32_t t = 0; t < b->n; t++)
        for (int c = 0; c < 3; c++) {
            const float *p0 = c0.faces.px + 4 * (size_t)t + c, *p1 = c1.faces.px + 4 * (size_t)t + c,
                        *p2 = c2.faces.px + 4 * (size_t)t + c;
            worst = fmax(worst, fabs(*p1 - *p2)), moved = fmax(moved, fabs(*p1 - *p0));
        }
    printf("yaw 90: rotated resampling against the shifted map within %.3g (bound %.3g); it moved texels by up to %.3g\n", worst,
           tol, moved);
    CHECK(worst <= tol, "rotated cube: %g > %g", worst, tol);
    CHECK(moved > tol, "the rotation must change the cube by more than the bound");
    // The same lighting (to the cubes' difference) gives the same D: the bound of check_twin with l2 as the twin.
    check_twin(b, &f1, f2.light, false, "yaw 90 against the shifted map");
    image_free(&shifted);
    cubemap_free(&c0), cubemap_free(&c1), cubemap_free(&c2);
    frame_free(&f0), frame_free(&f1), frame_free(&f2);
}

// Frame reuse (prt_haar_record): with the same key (map generation, rotation, K, rule, R) the second frame records
// no lighting work (lighting_runs unchanged, no haar.* timestamp written) and its D is bit-identical (the same
// buffers, the same shading dispatch). Changing rotation, K, the rule or the map's generation re-runs; the new D
// is checked against the C twin of the new lighting (check_twin), and the lighting is deterministic (no float
// atomics, haar_light.h), so a re-run of the same lighting gives the first D bit for bit. The scale is applied in
// the shading: 2x the scale reuses the buffers and gives exactly 2 D (float(2/pi) = 2 float(1/pi), a power of 2).
static uint64_t runs_of(const bed *b, frame *f, basis_select_rule rule, uint32_t k, bool *timed)
{
    const uint64_t before = b->r.lighting_runs;
    render((bed *)b, rule, k, NULL, f);
    const gpu_timer *t = &b->r.light_pass.timer;
    *timed = false;
    for (int i = 0; t->enabled && i < HAAR_GPU_SCOPE_COUNT; i++) *timed = *timed || t->written[t->slot][i];
    return b->r.lighting_runs - before;
}

static bool same_d(const bed *b, const frame *x, const frame *y, float factor)
{
    for (uint32_t i = 0; i < 3 * b->hd.mesh.vertex_count; i++)
        if (x->d[i] != factor * y->d[i]) return false;
    return true;
}

static void test_reuse(bed *b)
{
    const uint32_t K = prt_haar_default_terms(R_TEST), nv = b->hd.mesh.vertex_count;
    const bool stamps = b->r.light_pass.timer.enabled;
    double *lc = malloc(3 * b->n * sizeof *lc), rot[3][3], id[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    uint32_t *kept = malloc(b->n * sizeof *kept);
    frame f0, f1, f2;
    bool timed;
    prt_haar_renderer_invalidate(&b->r);
    CHECK(runs_of(b, &f0, BASIS_SELECT_MAGNITUDE, K, &timed) == 1 && timed == stamps, "first frame: lighting recorded");
    CHECK(runs_of(b, &f1, BASIS_SELECT_MAGNITUDE, K, &timed) == 0 && !timed, "same key: no lighting work");
    CHECK(same_d(b, &f0, &f1, 1) && !memcmp(f0.light, f1.light, 3 * b->n * sizeof *f0.light), "reused frame: D bit-identical");
    frame_free(&f1);
    b->env.scale = 2;
    CHECK(runs_of(b, &f1, BASIS_SELECT_MAGNITUDE, K, &timed) == 0 && !timed, "scale: no lighting work");
    CHECK(same_d(b, &f1, &f0, 2), "scale 2: D doubled exactly");
    b->env.scale = 1;
    frame_free(&f1);
    const struct { const char *what; basis_select_rule rule; uint32_t k; double yaw; } step[] = {
        {"yaw 1 degree", BASIS_SELECT_MAGNITUDE, K, 1},
        {"K = 10 %", BASIS_SELECT_MAGNITUDE, (uint32_t)lround(0.1 * b->n), 0},
        {"area rule", BASIS_SELECT_AREA, K, 0}};
    for (size_t i = 0; i < sizeof step / sizeof *step; i++) {
        sh_rotation_matrix_euler_deg(step[i].yaw, 0, 0, rot);
        gpu_environment_rotate(&b->env, rot);
        CHECK(runs_of(b, &f1, step[i].rule, step[i].k, &timed) == 1 && timed == stamps, "%s: lighting re-run", step[i].what);
        twin_lighting(b, step[i].rule, step[i].k, NULL, lc, kept);
        check_twin(b, &f1, lc, false, step[i].what);
        uint32_t moved = 0;
        for (uint32_t v = 0; v < 3 * nv; v++) moved += f1.d[v] != f0.d[v];
        printf("%s: %u of %u vertex channels changed\n", step[i].what, moved, 3 * nv);
        CHECK(moved > 0, "%s: D must change", step[i].what);
        gpu_environment_rotate(&b->env, id);
        frame_free(&f1);
    }
    // Back to the first key's content: a re-run with a new generation (the same texels) gives f0 bit for bit.
    gpu_environment_touch(&b->env);
    CHECK(runs_of(b, &f2, BASIS_SELECT_MAGNITUDE, K, &timed) == 1, "new generation: lighting re-run");
    CHECK(same_d(b, &f2, &f0, 1), "the same lighting re-run: D bit-identical");
    frame_free(&f2), frame_free(&f0);
    free(lc), free(kept);
}

// Stability when the map turns (issue 10, "Stability where the method fails"): the sky with a sun turned in 1 degree
// yaw steps over STAB_FRAMES frames. Per frame, per vertex: D of the reference, (1/pi) sum_texels L max(0, n.(R d))
// Omega over the lat-long map itself (the exact unshadowed D of the convex sphere, which a path tracer at bounces 0
// converges to, without its noise); of Haar at K = 1 % by each rule and with every term (the cube quadrature); of SH
// order 10 (irradiance of the rotated order-10 projection / pi). Change of a method = the relative RMS change of D
// between consecutive frames (rsm_flicker's metric on vertices: sqrt(mean (X_f+1 - X_f)^2) / mean X_f), averaged
// over the steps; its excess = the same of (X_f+1 - X_f) - (ref_f+1 - ref_f), the change the lighting did not cause.
// The assertion on K = 1 % is a CHANGE DETECTOR, not a derived bound: Haar K = 1 %'s excess (each rule) within 1.5x
// what was measured on 2026-12-24 (STAB_EXCESS_MAX, docs/wavelets.md "Stability"); the derived part is that the
// reference must change (the sun moves), that every term follows the reference closer than K = 1 % does, and that
// the tent resample (the default) changes less than the box with every term at no more than 5 % more error.
#define STAB_FRAMES 10
static const double STAB_EXCESS_MAX[4] = {STAB_LINEAR, STAB_MAGNITUDE, STAB_AREA, STAB_TRANSPORT};

typedef struct stab_series { double change, excess, error; } stab_series;

static stab_series stab_of(const double *x, const double *ref, size_t n)
{
    stab_series s = {0};
    for (int f = 0; f < STAB_FRAMES; f++) {
        double e2 = 0, m = 0;
        for (size_t i = 0; i < n; i++) e2 += pow(x[f * n + i] - ref[f * n + i], 2), m += ref[f * n + i];
        s.error += sqrt(e2 / n) / (m / n) / STAB_FRAMES;
        if (f + 1 == STAB_FRAMES) break;
        double c2 = 0, x2 = 0, mx = 0;
        for (size_t i = 0; i < n; i++) {
            const double dx = x[(f + 1) * n + i] - x[f * n + i], dr = ref[(f + 1) * n + i] - ref[f * n + i];
            c2 += dx * dx, x2 += (dx - dr) * (dx - dr), mx += x[f * n + i];
        }
        s.change += sqrt(c2 / n) / (mx / n) / (STAB_FRAMES - 1), s.excess += sqrt(x2 / n) / (mx / n) / (STAB_FRAMES - 1);
    }
    return s;
}

// Hysteresis (temporal coherence of the selection): the turning sun at K = 1 % by `rule` with factor h, every
// frame's GPU kept set equal to basis_select_coherent's given the previous frame's (the C twin), the kept set's
// turnover per step (terms replaced) into *turnover. Returns the series against ref.
static stab_series hysteresis_series(bed *b, basis_select_rule rule, uint32_t k, double h, double rot[][3][3], const double *ref,
                                     double *hx, size_t n, double *turnover)
{
    unsigned char *prev = calloc(b->n, 1);
    double *lc = malloc(3 * b->n * sizeof *lc);
    uint32_t *kept = malloc(b->n * sizeof *kept), diff = 0, replaced = 0;
    b->r.lighting.hysteresis = (float)h;
    b->r.lighting.have_prev = false;
    for (int f = 0; f < STAB_FRAMES; f++) {
        gpu_environment_rotate(&b->env, rot[f]);
        frame fr;
        render(b, rule, k, NULL, &fr);
        twin_lighting_coherent(b, rule, k, NULL, f ? prev : NULL, h, lc, kept);
        for (uint32_t q = 0; q < k; q++) diff += fr.kept[q] != kept[q];
        for (uint32_t q = 0; q < k; q++) replaced += f && !prev[fr.kept[q]];
        memset(prev, 0, b->n);
        for (uint32_t q = 0; q < k; q++) prev[fr.kept[q]] = 1;
        for (size_t i = 0; i < n; i++) hx[f * n + i] = fr.d[i];
        frame_free(&fr);
    }
    CHECK(diff == 0, "%s, h = %g: %u kept terms differ from basis_select_coherent's", basis_select_name(rule), h, diff);
    b->r.lighting.hysteresis = 0;
    *turnover = (double)replaced / (STAB_FRAMES - 1);
    free(prev), free(lc), free(kept);
    return stab_of(hx, ref, n);
}

static void test_stability(bed *b, const image *sky)
{
    const uint32_t nv = b->hd.mesh.vertex_count, K = prt_haar_default_terms(R_TEST), W = sky->width, H = sky->height;
    const size_t n = 3 * (size_t)nv;
    double *ref = calloc(STAB_FRAMES * n, sizeof *ref), *sh = calloc(STAB_FRAMES * n, sizeof *sh);
    double *hx = malloc(STAB_FRAMES * n * sizeof *hx);
    sh_image_mapping map;
    sh_latlong_mapping(sky, &map);
    sh_coeffs c10;
    CHECK(sh_project_latlong_d(10, sky, "sky", &c10) == BN_OK);
    double rot[STAB_FRAMES][3][3], id[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int f = 0; f < STAB_FRAMES; f++) {
        sh_rotation_matrix_euler_deg(f, 0, 0, rot[f]);
        sh_coeffs e;
        sh_rotation r10;
        sh_rotation_init(&r10, 10, rot[f]);
        sh_rotation_apply(&r10, &c10, &e);
        sh_irradiance(&e, &e);
        for (uint32_t v = 0; v < nv; v++) {
            const float *nf = &b->hd.mesh.normals[3 * v];
            double nw[3] = {nf[0], nf[1], nf[2]}, nm[3], rgb[3]; // n.(R d) = (R^T n).d
            for (int i = 0; i < 3; i++) nm[i] = rot[f][0][i] * nw[0] + rot[f][1][i] * nw[1] + rot[f][2][i] * nw[2];
            sh_eval_sum_d(&e, nw, rgb);
            for (int c = 0; c < 3; c++) sh[f * n + 3 * v + c] = rgb[c] / M_PI;
            for (uint32_t y = 0; y < H; y++)
                for (uint32_t x = 0; x < W; x++) {
                    double d[3];
                    map.dir(map.user, x, y, d);
                    const double cosine = nm[0] * d[0] + nm[1] * d[1] + nm[2] * d[2];
                    if (cosine <= 0) continue;
                    const double w = cosine * map.solid_angle_sr(map.user, x, y) / M_PI;
                    for (int c = 0; c < 3; c++) ref[f * n + 3 * v + c] += w * sky->px[4 * ((size_t)y * W + x) + c];
                }
        }
    }
    const stab_series rs = stab_of(ref, ref, n), ss = stab_of(sh, ref, n);
    printf("stability, 1 degree yaw steps: reference change %.4f\n", rs.change);
    printf("  SH order 10: change %.4f, excess %.4f, error %.4f\n", ss.change, ss.excess, ss.error);
    CHECK(rs.change > 0, "the turning sun must change the reference");
    stab_series all = {0}, box = {0}, lin = {0};
    const basis_select_rule rules[6] = {BASIS_SELECT_MAGNITUDE, BASIS_SELECT_MAGNITUDE, BASIS_SELECT_LINEAR, BASIS_SELECT_MAGNITUDE,
                                        BASIS_SELECT_AREA, BASIS_SELECT_TRANSPORT};
    for (int q = 0; q < 6; q++) {
        // q 0: every term (any rule keeps them all) resampled with the box; q 1: every term with the tent (the
        // default); then K = 1 % by each rule with the tent.
        const uint32_t k = q > 1 ? K : b->n;
        b->r.lighting.kernel = q ? CUBE_KERNEL_TENT : CUBE_KERNEL_BOX;
        for (int f = 0; f < STAB_FRAMES; f++) {
            gpu_environment_rotate(&b->env, rot[f]);
            frame fr;
            render(b, rules[q], k, NULL, &fr);
            for (size_t i = 0; i < n; i++) hx[f * n + i] = fr.d[i];
            frame_free(&fr);
        }
        const stab_series hs = stab_of(hx, ref, n);
        printf("  Haar K = %4u %-9s: change %.4f, excess %.4f, error %.4f\n", k,
               q == 0 ? "(all,box)" : q == 1 ? "(all)" : basis_select_name(rules[q]), hs.change, hs.excess, hs.error);
        if (q == 0) box = hs;
        else if (q == 1) {
            all = hs;
            // The tent shares a sun smaller than a texel between neighbouring texels as it moves, where the box
            // hops it from one texel to the next: with every term (the cube quadrature alone) the excess must drop,
            // and the wider kernel must not cost more than 5 % in error (it blurs by about a texel, far below the
            // cosine lobe D integrates over; measured: it lowers the error, docs/wavelets.md).
            CHECK(all.excess < box.excess, "tent excess %.4f not below the box's %.4f", all.excess, box.excess);
            CHECK(all.error <= 1.05 * box.error, "tent error %.4f past 1.05x the box's %.4f", all.error, box.error);
        } else {
            if (rules[q] == BASIS_SELECT_LINEAR) lin = hs;
            CHECK(hs.excess <= 1.5 * STAB_EXCESS_MAX[q - 2], "%s: excess change %.4f past 1.5x the measured %.4f (change detector)",
                  basis_select_name(rules[q]), hs.excess, STAB_EXCESS_MAX[q - 2]);
            CHECK(all.error < hs.error, "%s: every term must follow the reference closer than K = %u", basis_select_name(rules[q]), K);
        }
    }
    b->r.lighting.kernel = CUBE_KERNEL_TENT;
    // Hysteresis h = 0.25 and 1 per rule (off by default: docs/wavelets.md "Stability" measured it mixed). The
    // linear rule's scores are all 0, so (1 + h) changes nothing: its series must be the plain one exactly (derived).
    // The others: each rule's excess within 1.5x what was measured on 2026-12-24 at h = 1 (a CHANGE DETECTOR).
    const double hs_[] = {0.25, 1.0}, excess_h1[4] = {STAB_LINEAR, 0.1443, 0.0295, 0.0309};
    for (int q = 2; q < 6; q++)
        for (size_t j = 0; j < sizeof hs_ / sizeof *hs_; j++) {
            double turnover;
            const stab_series hs = hysteresis_series(b, rules[q], K, hs_[j], rot, ref, hx, n, &turnover);
            printf("  Haar K = %4u %-9s h = %.2f: change %.4f, excess %.4f, error %.4f, %.1f terms replaced per step\n", K,
                   basis_select_name(rules[q]), hs_[j], hs.change, hs.excess, hs.error, turnover);
            if (rules[q] == BASIS_SELECT_LINEAR)
                CHECK(hs.excess == lin.excess && hs.error == lin.error && turnover == 0, "linear: the hysteresis changed the series");
            else if (hs_[j] == 1.0)
                CHECK(hs.excess <= 1.5 * excess_h1[q - 2], "%s, h = 1: excess change %.4f past 1.5x the measured %.4f (change detector)",
                      basis_select_name(rules[q]), hs.excess, excess_h1[q - 2]);
        }
    gpu_environment_rotate(&b->env, id);
    free(ref), free(sh), free(hx);
}

static void test_refusals(bed *b)
{
    uint32_t before = log_error_count();
    CHECK(prt_haar_renderer_select(&b->r, BASIS_SELECT_MAGNITUDE, 5, "--terms") == BN_EINPUT, "K below the six averages");
    CHECK(prt_haar_renderer_select(&b->r, BASIS_SELECT_MAGNITUDE, b->n + 1, "--terms") == BN_EINPUT, "K above 6 R^2");
    CHECK(log_error_count() - before == 2, "one line each");
    prt_haar_renderer r2;
    before = log_error_count();
    prt_haar_render_settings s = {.base = {.width = 8, .height = 8, .shading = PRT_SHADING_PIXEL, .timer_slots = 1}};
    CHECK(prt_haar_renderer_create(&ctx, &b->hd, &s, &r2) == BN_EINPUT && log_error_count() - before == 1,
          "per-pixel shading refused with one line");
    CHECK(prt_haar_default_terms(32) == 61 && prt_haar_default_terms(8) == 6 && prt_haar_default_terms(128) == 983,
          "default K = 1 %% of 6 R^2, rounded");
}

int main(void)
{
    gpu_test_init(&ctx, true);
    test_constant();
    test_bright_texel();
    image sky;
    BN_CHECK(envmap_open("sky:sun=2", 128, &sky) == BN_OK);
    bed b;
    bed_init(&b, &sky);
    printf("sphere: %u vertices, %llu row entries (%.0f per vertex of %u)\n", b.hd.mesh.vertex_count,
           (unsigned long long)b.hd.entry_count, (double)b.hd.entry_count / b.hd.mesh.vertex_count, b.n);
    test_sky_rules(&b);
    test_monotone(&b);
    test_rotation(&b, &sky);
    test_reuse(&b);
    test_stability(&b, &sky);
    test_refusals(&b);
    bed_finish(&b);
    image_free(&sky);
    gpu_test_finish(&ctx);
    return check_report();
}
