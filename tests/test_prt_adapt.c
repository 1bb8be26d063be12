// Adaptive subdivision of the bake mesh (src/prt/prt_adapt.h, src/passes/prt_adapt_bake.h; issue 12): conformity of
// the refined mesh (every edge in two triangles or on the input's boundary, no vertex inside another triangle's
// edge, area kept), the split rule (a constant transport splits nothing, a step splits along itself), the rounds'
// GPU bake of the new vertices against the C twin, the whole adaptive bake, and the mesh-error predictor against
// the error measured against a much finer uniform bake.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gpu_test.h"
#include "passes/prt_adapt_bake.h"
#include "prt/prt_adapt.h"
#include "test_prt_common.h"

static gpu_context ctx;

// A synthetic one-coefficient transport: 1 on the side x > x0 of a step, `low` on the other (constant when low = 1).
static float step_transport(const float *p, double x0, double low) { return p[0] > x0 ? 1.0f : (float)low; }

static void fill_step(const prt_adapt_mesh *a, float **t, double x0, double low)
{
    *t = realloc(*t, (size_t)a->vertex_count * sizeof **t);
    for (uint32_t v = 0; v < a->vertex_count; v++) (*t)[v] = step_transport(a->pos + 3 * (size_t)v, x0, low);
}

static double tri_area3(const float *pos, const uint32_t *t)
{
    vec3 a = v3_load(pos + 3 * (size_t)t[0]), b = v3_load(pos + 3 * (size_t)t[1]), c = v3_load(pos + 3 * (size_t)t[2]);
    return 0.5 * v3_len(v3_cross(v3_sub(b, a), v3_sub(c, a)));
}

static double mesh_area(const float *pos, const uint32_t *idx, uint32_t tris)
{
    double s = 0;
    for (uint32_t t = 0; t < tris; t++) s += tri_area3(pos, idx + 3 * (size_t)t);
    return s;
}

static int cmp_u64(const void *x, const void *y)
{
    uint64_t a = *(const uint64_t *)x, b = *(const uint64_t *)y;
    return a < b ? -1 : a > b;
}

// Boundary length: the summed length of the edges used by one triangle only; also the largest use count of an edge.
static double boundary_length(const float *pos, const uint32_t *idx, uint32_t tris, uint32_t *max_use)
{
    uint32_t n = 3 * tris;
    uint64_t *keys = malloc(n * sizeof *keys);
    for (uint32_t t = 0; t < tris; t++)
        for (int e = 0; e < 3; e++) {
            uint32_t a = idx[3 * t + e], b = idx[3 * t + (e + 1) % 3];
            keys[3 * t + e] = a < b ? (uint64_t)a << 32 | b : (uint64_t)b << 32 | a;
        }
    qsort(keys, n, sizeof *keys, cmp_u64);
    double len = 0;
    *max_use = 0;
    for (uint32_t i = 0; i < n;) {
        uint32_t j = i;
        while (j < n && keys[j] == keys[i]) j++;
        if (j - i > *max_use) *max_use = j - i;
        if (j - i == 1) {
            vec3 a = v3_load(pos + 3 * (keys[i] >> 32)), b = v3_load(pos + 3 * (keys[i] & 0xFFFFFFFFu));
            len += v3_len(v3_sub(a, b));
        }
        i = j;
    }
    free(keys);
    return len;
}

// T-junctions: a vertex strictly inside an edge of a triangle (collinear within 1e-5 of the edge's length, between
// its ends) that is not one of the edge's ends. Brute force over vertices x edges.
static uint32_t t_junctions(const float *pos, uint32_t nv, const uint32_t *idx, uint32_t tris)
{
    uint32_t bad = 0;
    for (uint32_t t = 0; t < tris; t++)
        for (int e = 0; e < 3; e++) {
            uint32_t ia = idx[3 * t + e], ib = idx[3 * t + (e + 1) % 3];
            vec3 a = v3_load(pos + 3 * (size_t)ia), b = v3_load(pos + 3 * (size_t)ib), d = v3_sub(b, a);
            float l2 = v3_dot(d, d);
            for (uint32_t v = 0; v < nv; v++) {
                if (v == ia || v == ib) continue;
                vec3 p = v3_sub(v3_load(pos + 3 * (size_t)v), a);
                float s = v3_dot(p, d) / l2;
                if (s <= 1e-4f || s >= 1 - 1e-4f) continue;
                vec3 off = v3_sub(p, v3_scale(d, s));
                if (v3_dot(off, off) < 1e-10f * l2) bad++;
            }
        }
    return bad;
}

// The smallest angle of any triangle (radians).
static double min_angle(const float *pos, const uint32_t *idx, uint32_t tris)
{
    double m = M_PI;
    for (uint32_t t = 0; t < tris; t++)
        for (int c = 0; c < 3; c++) {
            vec3 p = v3_load(pos + 3 * (size_t)idx[3 * t + c]), q = v3_load(pos + 3 * (size_t)idx[3 * t + (c + 1) % 3]),
                 r = v3_load(pos + 3 * (size_t)idx[3 * t + (c + 2) % 3]);
            vec3 u = v3_sub(q, p), w = v3_sub(r, p);
            double cs = v3_dot(u, w) / (v3_len(u) * v3_len(w));
            m = fmin(m, acos(fmax(-1.0, fmin(1.0, cs))));
        }
    return m;
}

// Rounds of splitting against a step on the sphere-on-plane scene (a closed sphere and an open floor: both kinds of
// edge), then the conformity checks; the step along x = 0.13 m (not on a grid line).
static void test_conformity_and_rule(void)
{
    scene sc;
    prt_test_sphere_on_plane(&sc, 0.6f);
    prt_mesh m;
    CHECK(prt_mesh_build(&sc, 0, 0, &m) == BN_OK);
    prt_adapt_mesh a;
    CHECK(prt_adapt_mesh_init(&a, &m) == BN_OK);
    uint32_t max_use0;
    double area0 = mesh_area(m.positions, m.indices, m.index_count / 3),
           boundary0 = boundary_length(m.positions, m.indices, m.index_count / 3, &max_use0), angle0 = min_angle(m.positions, m.indices, m.index_count / 3);
    float *t = NULL;
    // A constant transport: nothing to split.
    fill_step(&a, &t, 0.13, 1.0);
    uint32_t split = 1;
    CHECK(prt_adapt_split(&a, t, 1, 1, 0.1f, 0.5f, 0, &split) == BN_OK);
    CHECK(split == 0 && a.vertex_count == m.vertex_count, "constant transport split %u edges", split);
    // A step: four rounds.
    for (int round = 0; round < 4; round++) {
        fill_step(&a, &t, 0.13, 0.2);
        CHECK(prt_adapt_split(&a, t, 1, 1, 0.1f, 0.5f, 0, &split) == BN_OK);
        CHECK(split > 0, "round %d split nothing", round);
    }
    // Every new vertex is near the step: split edges cross it, and the closure adds at most the longest edge of a
    // triangle that has one, so a new vertex is within one coarse edge (the floor's 0.5 m cells: diagonal 0.71 m) of x0.
    double far = 0;
    for (uint32_t v = m.vertex_count; v < a.vertex_count; v++) far = fmax(far, fabs(a.pos[3 * v] - 0.13));
    printf("step: %u -> %u vertices in 4 rounds, farthest new vertex %.3f m from the step\n", m.vertex_count, a.vertex_count, far);
    CHECK(far <= 0.71, "a new vertex %.3f m from the step", far);
    // Conformity.
    uint32_t max_use;
    double area = mesh_area(a.pos, a.indices, a.tri_count), boundary = boundary_length(a.pos, a.indices, a.tri_count, &max_use);
    uint32_t tj = t_junctions(a.pos, a.vertex_count, a.indices, a.tri_count);
    double angle = min_angle(a.pos, a.indices, a.tri_count);
    printf("conformity: area %.6f (input %.6f), boundary %.6f m (input %.6f), edge use <= %u (input %u), %u T-junctions, "
           "smallest angle %.1f deg (input %.1f)\n", area, area0, boundary, boundary0, max_use, max_use0, tj, angle * 180 / M_PI,
           angle0 * 180 / M_PI);
    // Float sums of ~2,000 areas of order 0.01-0.1 m^2: relative rounding 1e-6 is ample.
    CHECK_REL(area, area0, 1e-5, 0);
    CHECK_REL(boundary, boundary0, 1e-5, 0); // boundary edges only ever split into halves along the input's boundary
    CHECK(max_use <= max_use0, "an edge used by %u triangles", max_use);
    CHECK(tj == 0, "%u T-junctions", tj);
    // Longest-edge bisection keeps every angle at least half the input's smallest (Rosenberg & Stenger 1975); the
    // second bisections of prt_adapt_split are not all at a child's longest edge, so here it is checked, not given.
    CHECK(angle >= 0.5 * angle0 - 1e-6, "smallest angle %.2f deg", angle * 180 / M_PI);
    // The budget: a round with room for 10 vertices splits at most 10 edges.
    fill_step(&a, &t, 0.13, 0.2);
    uint32_t before = a.vertex_count;
    CHECK(prt_adapt_split(&a, t, 1, 1, 0.1f, 0.5f, before + 10, &split) == BN_OK);
    CHECK(split <= 10 && a.vertex_count == before + split, "budget: %u split", split);
    // The final renumbering: contiguous per surface, the transport permuted with its vertex.
    fill_step(&a, &t, 0.13, 0.2);
    prt_mesh f;
    float *ft;
    CHECK(prt_adapt_finish(&a, &sc, t, 1, &f, &ft) == BN_OK);
    uint32_t wrong = 0;
    for (uint32_t v = 0; v < f.vertex_count; v++) wrong += ft[v] != step_transport(f.positions + 3 * (size_t)v, 0.13, 0.2);
    for (uint32_t i = 0; i < f.surface_count; i++)
        for (uint32_t k = f.surfaces[i].first_index; k < f.surfaces[i].first_index + f.surfaces[i].index_count; k++)
            wrong += f.indices[k] < f.surfaces[i].first_vertex || f.indices[k] >= f.surfaces[i].first_vertex + f.surfaces[i].vertex_count;
    CHECK(wrong == 0 && f.vertex_count == a.vertex_count, "%u misplaced after renumbering", wrong);
    CHECK_REL(mesh_area(f.positions, f.indices, f.index_count / 3), area0, 1e-5, 0);
    prt_mesh_free(&f);
    free(ft);
    free(t);
    prt_adapt_mesh_free(&a);
    prt_mesh_free(&m);
    scene_free(&sc);
}

// The rounds' bake of new vertices on the GPU against the C twin (test_prt_bake.c's compare_twin criterion: values
// within 2e-5, or a grazing-ray visibility flip, on at most 2 % of the vertices).
static void test_gpu_twin(void)
{
    scene sc;
    prt_test_floor_box(&sc);
    prt_settings s;
    prt_settings_default(&s, PRT_SHADOWED);
    s.order = 3, s.rays = 64, s.max_edge_m = 0.5f;
    prt_mesh m;
    CHECK(prt_mesh_build(&sc, s.max_edge_m, 0, &m) == BN_OK);
    prt_adapt_mesh a;
    CHECK(prt_adapt_mesh_init(&a, &m) == BN_OK);
    size_t nk = 9;
    float *t = calloc(a.vertex_count * nk, sizeof *t);
    prt_bake_desc cpu = {.quiet = true, .path = PRT_BAKE_CPU}, gpu = {.quiet = true, .path = PRT_BAKE_GPU};
    CHECK(prt_adapt_bake_range(&ctx, &a, &s, &cpu, 0, a.vertex_count, t, NULL) == BN_OK);
    uint32_t old = a.vertex_count, split = 0;
    CHECK(prt_adapt_split(&a, t, 3, 1, 0.1f, 0.5f, 0, &split) == BN_OK);
    CHECK(split > 0);
    t = realloc(t, a.vertex_count * nk * sizeof *t);
    float *tg = malloc(a.vertex_count * nk * sizeof *tg);
    CHECK(prt_adapt_bake_range(&ctx, &a, &s, &cpu, old, a.vertex_count, t, NULL) == BN_OK);
    CHECK(prt_adapt_bake_range(&ctx, &a, &s, &gpu, old, a.vertex_count, tg, NULL) == BN_OK);
    uint32_t flips = 0;
    double worst = 0;
    for (uint32_t v = old; v < a.vertex_count; v++) {
        double d = 0;
        for (size_t k = 0; k < nk; k++) d = fmax(d, fabs(t[v * nk + k] - tg[v * nk + k]));
        if (d > 2e-5) flips++;
        else worst = fmax(worst, d);
    }
    printf("new vertices %u..%u: GPU vs C twin: %u differ beyond rounding, the rest by <= %.2g\n", old, a.vertex_count, flips, worst);
    CHECK(flips <= 0.02 * (a.vertex_count - old), "%u flips", flips);
    // Baked alone, a new vertex equals the same vertex of a whole bake of the grown mesh (its directions depend only
    // on its index): the range bake re-bakes nothing else and misses nothing.
    prt_data whole = {0};
    prt_adapt_mesh_view(&a, &whole.mesh);
    CHECK(prt_bake_mesh(&ctx, &s, &cpu, &whole, NULL) == BN_OK);
    CHECK(!memcmp(whole.diffuse, t, a.vertex_count * nk * sizeof *t), "range bakes differ from the whole bake");
    free(whole.diffuse);
    free(t), free(tg);
    prt_adapt_mesh_free(&a);
    prt_mesh_free(&m);
    scene_free(&sc);
}

// The lighting of the predictor tests: a constant a plus b max(0, d.w), d up and a little to the side, projected to
// order L: the constant's only coefficient is a sqrt(4 pi); the clamped cosine's are pi x prt_unshadowed_analytic's.
static void test_light(int order, double *l)
{
    double d[3] = {0.3, 1.0, 0.2}, n = sqrt(0.09 + 1 + 0.04);
    for (int i = 0; i < 3; i++) d[i] /= n;
    prt_unshadowed_analytic(order, d, l);
    for (int k = 0; k < order * order; k++) l[k] *= M_PI * 3.0;
    l[0] += 0.5 * sqrt(4 * M_PI);
}

static bn_result bake_with(const scene *sc, prt_subdiv mode, float edge, float error, uint32_t max_vertices, uint32_t rays, prt_data *out)
{
    prt_settings s;
    prt_settings_default(&s, PRT_SHADOWED);
    s.order = 3, s.rays = rays, s.max_edge_m = edge, s.max_vertices = max_vertices, s.subdiv = mode, s.subdiv_error = error;
    return prt_bake_scene(&ctx, sc, &s, &(prt_bake_desc){.quiet = true, .path = PRT_BAKE_CPU}, out, NULL);
}

// A floor of n x n cells, 4 x 4 m.
static void floor_scene(uint32_t n, scene *out)
{
    scene_builder bd;
    scene_builder_init(&bd, "floor");
    scene_material mt = scene_material_diffuse("m", 0.5f, 0.5f, 0.5f);
    int mat = scene_builder_add_material(&bd, &mt);
    scene_builder_add_quad(&bd, "floor", mat, v3(-2, 0, 2), v3(4, 0, 0), v3(0, 0, -4), n, n);
    scene_builder_finish(&bd, out);
}

// A slanted step of shading: 1 where x + 0.37 z > 0.13, 0.2 elsewhere.
static float step_shade(const float *p) { return p[0] + 0.37f * p[2] > 0.13f ? 1.0f : 0.2f; }

// The predictor's derivation on its own model: a step of shading on a 32 x 32-cell floor (the step crosses 64 of
// its triangles), measured against the exact step sampled at the vertices of a 512 x 512-cell floor (the
// sampling of the step's position there moves the measured squared error by about h_ref / h = 1/16 of a cell's
// share, one or two per cent). Tolerance: KAPPA's per-triangle relative spread 0.47 over the N triangles that the
// step crosses gives a relative sd of 0.47 / sqrt(N) on the squared error, half that on the RMS; 3 sd, plus the
// reference's sampling 0.02. (The triangles of a fixed line are not the random ones of KAPPA's Monte Carlo:
// this is what the test checks.)
static void test_predictor_model(void)
{
    scene coarse, fine;
    floor_scene(32, &coarse), floor_scene(512, &fine);
    prt_mesh m, ref;
    CHECK(prt_mesh_build(&coarse, 0, 0, &m) == BN_OK);
    CHECK(prt_mesh_build(&fine, 0, 0, &ref) == BN_OK);
    float *sm = malloc(m.vertex_count * sizeof *sm), *sr = malloc(ref.vertex_count * sizeof *sr);
    for (uint32_t v = 0; v < m.vertex_count; v++) sm[v] = step_shade(m.positions + 3 * (size_t)v);
    for (uint32_t v = 0; v < ref.vertex_count; v++) sr[v] = step_shade(ref.positions + 3 * (size_t)v);
    uint32_t crossed = 0, missed;
    for (uint32_t i = 0; i < m.index_count; i += 3) {
        const uint32_t *t = m.indices + i;
        crossed += !(sm[t[0]] == sm[t[1]] && sm[t[1]] == sm[t[2]]);
    }
    double measured, predicted = prt_adapt_predict(&m, sm);
    CHECK(prt_adapt_measure(&m, sm, &ref, sr, &measured, &missed) == BN_OK);
    double tol = 3 * 0.5 * PRT_ADAPT_KAPPA_REL_SD / sqrt((double)crossed) + 0.02;
    printf("step model: %u triangles crossed, measured %.5f, predicted %.5f (ratio %.3f, tolerance %.3f), %u missed\n", crossed, measured,
           predicted, measured / predicted, tol, missed);
    CHECK(missed == 0, "%u reference vertices not located", missed);
    CHECK(fabs(measured / predicted - 1) <= tol, "measured / predicted = %.3f", measured / predicted);
    // A constant shading: no predicted and no measured error.
    for (uint32_t v = 0; v < m.vertex_count; v++) sm[v] = 0.7f;
    for (uint32_t v = 0; v < ref.vertex_count; v++) sr[v] = 0.7f;
    CHECK(prt_adapt_predict(&m, sm) == 0);
    CHECK(prt_adapt_measure(&m, sm, &ref, sr, &measured, &missed) == BN_OK && measured < 1e-6, "constant: %g", measured);
    free(sm), free(sr);
    prt_mesh_free(&m), prt_mesh_free(&ref);
    scene_free(&coarse), scene_free(&fine);
}

// The predictor against the measured error on real bakes (an adaptive mesh and a uniform one of about as many
// vertices) of the floor-box scene (a box 0.5 m above a floor: a soft shadow under it, an open floor around it).
// Reference: a uniform bake at edges of 1/8 of the test meshes' coarse edge with 4x their rays. (Adaptive against
// uniform at equal vertex count is measured by the benchmark, suite adapt, not asserted here.)
static void test_predictor(void)
{
    scene sc;
    prt_test_floor_box(&sc);
    double l[9];
    test_light(3, l);
    prt_data ref, ad, un;
    CHECK(bake_with(&sc, PRT_SUBDIV_UNIFORM, 0.0625f, 0, 0, 1024, &ref) == BN_OK);
    CHECK(bake_with(&sc, PRT_SUBDIV_ADAPTIVE, 0.5f, 0.1f, 0, 256, &ad) == BN_OK);
    CHECK(bake_with(&sc, PRT_SUBDIV_UNIFORM, 0, 0, ad.mesh.vertex_count, 256, &un) == BN_OK);
    float *sr = malloc(ref.mesh.vertex_count * sizeof *sr), *sa = malloc(ad.mesh.vertex_count * sizeof *sa),
          *su = malloc(un.mesh.vertex_count * sizeof *su);
    prt_adapt_shade(&ref, l, sr), prt_adapt_shade(&ad, l, sa), prt_adapt_shade(&un, l, su);
    double ea, eu;
    uint32_t ma, mu;
    CHECK(prt_adapt_measure(&ad.mesh, sa, &ref.mesh, sr, &ea, &ma) == BN_OK);
    CHECK(prt_adapt_measure(&un.mesh, su, &ref.mesh, sr, &eu, &mu) == BN_OK);
    double pa = prt_adapt_predict(&ad.mesh, sa), pu = prt_adapt_predict(&un.mesh, su);
    // The step model over-predicts a soft shadow (a smooth gradient has no linear-interpolation error but a first
    // difference: prt_adapt.h); on this scene the measured error is a third of the prediction (0.33 - 0.36 measured
    // on both meshes). What is held: the prediction is not below the measurement by more than the step model's own
    // tolerance (test_predictor_model: 0.11), and not above it by more than 5x.
    CHECK(ea <= 1.11 * pa && ea >= 0.2 * pa, "adaptive: measured %.4f, predicted %.4f", ea, pa);
    CHECK(eu <= 1.11 * pu && eu >= 0.2 * pu, "uniform: measured %.4f, predicted %.4f", eu, pu);
    CHECK(ma == 0 && mu == 0);
    printf("reference %u vertices; adaptive %u vertices (%u rounds): measured %.4f predicted %.4f (missed %u); uniform %u vertices: "
           "measured %.4f predicted %.4f (missed %u)\n", ref.mesh.vertex_count, ad.mesh.vertex_count, ad.mesh.passes, ea, pa, ma,
           un.mesh.vertex_count, eu, pu, mu);
    free(sr), free(sa), free(su);
    prt_data_free(&ref), prt_data_free(&ad), prt_data_free(&un);
    scene_free(&sc);
}

// Transports with bounces are refined on their shadowed part and baked whole on the final mesh: the same mesh as the
// shadowed adaptive bake with the same seed and rays (bit for bit: the rounds are the same bakes), three channels.
// The final bake numbers the vertices anew, so its jitter differs from the rounds': per vertex the interreflected
// T_00 = shadowed T_00 + the gathered bounce (>= 0) + noise, so the mean over vertices of (interreflected - shadowed)
// must not be below 0 by more than 3 standard errors of that mean (from the differences' own spread).
static void test_bounces(void)
{
    scene sc;
    prt_test_floor_box(&sc);
    prt_settings s;
    prt_settings_default(&s, PRT_SHADOWED);
    s.order = 2, s.rays = 64, s.max_edge_m = 0.5f, s.subdiv = PRT_SUBDIV_ADAPTIVE;
    prt_data sh, ir;
    CHECK(prt_bake_scene(&ctx, &sc, &s, &(prt_bake_desc){.quiet = true, .path = PRT_BAKE_CPU}, &sh, NULL) == BN_OK);
    prt_settings_default(&s, PRT_INTERREFLECTED);
    s.order = 2, s.rays = 64, s.bounces = 1, s.max_edge_m = 0.5f, s.subdiv = PRT_SUBDIV_ADAPTIVE;
    CHECK(prt_bake_scene(&ctx, &sc, &s, &(prt_bake_desc){.quiet = true, .path = PRT_BAKE_CPU}, &ir, NULL) == BN_OK);
    CHECK(ir.channels == 3 && ir.mesh.vertex_count == sh.mesh.vertex_count && ir.mesh.index_count == sh.mesh.index_count);
    CHECK(!memcmp(ir.mesh.positions, sh.mesh.positions, sh.mesh.vertex_count * 3 * sizeof(float)) &&
          !memcmp(ir.mesh.indices, sh.mesh.indices, sh.mesh.index_count * sizeof(uint32_t)), "the meshes differ");
    double sum = 0, sum2 = 0;
    uint32_t n = sh.mesh.vertex_count;
    for (uint32_t v = 0; v < n; v++) {
        double d = (ir.diffuse[v * 4 * 3] + ir.diffuse[v * 4 * 3 + 1] + ir.diffuse[v * 4 * 3 + 2]) / 3.0 - sh.diffuse[v * 4];
        sum += d, sum2 += d * d;
    }
    double mean = sum / n, se = sqrt(fmax(sum2 / n - mean * mean, 0) / n);
    printf("bounces: %u vertices (%u rounds), interreflected - shadowed T_00: mean %.4g (standard error %.2g)\n", n, ir.mesh.passes, mean, se);
    CHECK(mean >= -3 * se, "mean %.4g, se %.2g", mean, se);
    uint32_t bad = 0;
    for (size_t i = 0; i < (size_t)n * 12; i++) bad += !isfinite(ir.diffuse[i]);
    CHECK(bad == 0, "%u non-finite values", bad);
    prt_data_free(&sh), prt_data_free(&ir);
    scene_free(&sc);
}

int main(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    gpu_test_init(&ctx, true);
    test_conformity_and_rule();
    test_gpu_twin();
    test_predictor_model();
    test_predictor();
    test_bounces();
    gpu_test_finish(&ctx);
    return check_report();
}
