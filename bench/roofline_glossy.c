// Suite roofline's glossy bake kernels (roofline.h; docs/benchmarks.md "Roofline"), on the bake mesh of
// roofline_bake.c, their rays counted by the C twin (roofline_traced.h):
//  - prt_bake_glossy.comp, the pass of prt_gpu_bake that makes the glossy transport matrices of the Phong lobe,
//    through prt_bake_kernel (the product's buffers and pipeline);
//  - prt_bake_gltf.comp, the glTF BRDF's glossy bake (prt_gltf_gpu_bake), through prt_gltf_kernel (the same).
// tests/test_prt_bake_kernel.c checks both kernels' outputs against the product bakes' bit for bit.
//
// Phong, counted from the shader (per vertex, one workgroup of PRT_BAKE_LOCAL = 64 invocations; L the order, NK = L^2, ND =
// NK x channels, NM = ND NK matrix entries, NE = NM + ND, S rays in ceil(S / 64) batches):
//   per invocation  the origin (F_OFFSET), the lobe's ZH coefficients phi_l (brdf_phong_zh in float: l = 0, 1: an
//                   add and a division, 2 each; l >= 2: e - l + 2 and e + l + 1 (4), a mul and a division: 6; then
//                   phi_l = (e + 2) i_l: 2 per l), and at the end 1 / S and pi / S (2)
//   per ray         the direction (F_DIRECTION) and the any-hit walk
//   per visible ray the basis at w for R (prt_sh_eval), and the BRDF per direction: the reflected direction
//                   r = 2 (n.w) n - w (dot 5, 1, 3 mul, 3 sub: 12), the basis at r (prt_sh_eval) and P_j = phi_l Y_j(r)
//                   (NK mul)
//   per batch       every entry's sum over the batch's directions (matrix entries a mul and an add per direction,
//                   diffuse entries an add) and its add into the lane's accumulator (1)
//   per vertex      each entry scaled (NE mul)
// A lower bound, as every count of roofline.h: the shared-memory stores and loads of the products (each lane stores
// NK + ND floats per direction, every entry's sum loads 2 per direction) are neither FLOP nor memory traffic under
// the rule, and where a blocked ray's lane stores zeros nothing is counted.
// Bytes: the vertex records (48 B each), the SH table (840 B), the transport vector and the matrices written (4 B per
// float), the BVH touched.
#include "rt/ray.h" // first: switches FMA contraction off for this file (rt_offset_ray as the bake computes it)

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "core/util.h"
#include "passes/prt_gltf_bake.h"
#include "roofline_traced.h"
#include "shared.h"

static double phong_zh_flop(int order)
{
    double f = 0;
    for (int l = 0; l < order; l++) f += (l < 2 ? 2 : 6) + 2;
    return f;
}

static double glossy_flop(const prt_settings *s, uint32_t count, const roofline_traced_work *w)
{
    const double nk = (double)s->order * s->order, nd = nk * prt_channels(s), nm = nd * nk, ne = nm + nd, sh = roofline_sh_eval_flop(s->order);
    const double batches = (double)((s->rays + PRT_BAKE_LOCAL - 1) / PRT_BAKE_LOCAL);
    double f = (F_OFFSET + phong_zh_flop(s->order) + 2) * PRT_BAKE_LOCAL * (double)count;
    f += F_DIRECTION * (double)(w->escaped + w->blocked) + roofline_traversal_flop(&w->c);
    f += (double)w->escaped * (sh + 12 + sh + nk);
    f += ((2 * nm + nd) * (double)s->rays + ne * batches + ne) * (double)count;
    return f;
}

static void measure_phong(bench *b, const roofline_probes *p, roofline_span *sp, const char *scene_name, const prt_mesh *m,
                          const rt_bvh *bvh, uint32_t count)
{
    const char *kernel = "prt_bake_glossy";
    prt_settings s;
    prt_settings_default(&s, PRT_GLOSSY);
    s.order = b->smoke ? 3 : 5, s.rays = b->smoke ? 64 : 1024, s.max_edge_m = 0, s.bounces = 0;
    bench_begin(b, "roofline.kernel");
    bench_param_str(b, "scene", scene_name);
    bench_param_str(b, "brdf", "Phong lobe (brdf_phong_zh), shadowed, no bounce");
    bench_param_num(b, "mesh_vertices", m->vertex_count);
    bench_param_num(b, "vertices", count);
    bench_param_num(b, "order", s.order);
    bench_param_num(b, "rays_per_vertex", s.rays);
    bench_param_num(b, "channels", prt_channels(&s));
    prt_bake_kernel k;
    if (prt_bake_kernel_create(b->ctx, m, &s, PRT_TRACE_ANY, NULL, &k) || k.node_count != bvh->node_count || k.tri_count != bvh->tri_count ||
        !k.glossy) {
        bench_param_str(b, "kernel", kernel);
        bench_failed(b, k.pipeline.pipeline ? "the kernel's BVH is not the counted one" : "the glossy bake kernel could not be made");
        bench_end(b);
        prt_bake_kernel_destroy(b->ctx, &k);
        return;
    }
    bench_param_num(b, "workgroup_invocations", PRT_BAKE_LOCAL);
    roofline_traced_work w;
    roofline_work_begin(&w, bvh);
    roofline_bake_count(m, bvh, &s, PRT_TRACE_ANY, count, &w);
    roofline_work_end(&w, bvh);
    const double nk = (double)s.order * s.order, nd = nk * prt_channels(&s);
    const double io = 48.0 * count + 840.0 + 4.0 * (nd + nd * nk) * count;
    roofline_bake_run run = {&k, count};
    roofline_traced_row(b, kernel, p, &(roofline_kernel){roofline_bake_record, roofline_bake_collect, &run}, &w, glossy_flop(&s, count, &w),
                        io + roofline_bvh_bytes(&w), io, sp);
    prt_bake_kernel_destroy(b->ctx, &k);
}

// ---- the glTF BRDF (prt_bake_gltf.comp) ------------------------------------------------------------------------

// Counted from the shader (per vertex one workgroup of 64 invocations; NK = L^2, NM = NK^2, NE = 2 NM entries):
//   per invocation  the origin (F_OFFSET) and the frame (gltf_frame: a.xy.n.xy 3, times n 3, the difference 3,
//                   normalize 9, the cross product 9: 27)
//   per ray         the direction (F_DIRECTION) and mu = w.n (5); where mu > 0 the any-hit walk
//   per visible ray the basis at w (prt_sh_eval), and the BRDF per direction: x, y, r = sqrt(x^2 + y^2), x / r,
//                   y / r (16), then lobe_at: u and fr (3), the azimuth's rotation per m >= 1 (6), per coefficient
//                   (l, m >= 0) the node interpolation (1 - fr) G(k0) + fr G(k0 + 1) of the vec2 (P, Q) (7) with
//                   each node's P, Q from four corners (each (1 - w) a + w b: 4) mixed by the metallic (4 + 6): 26
//                   per node, so 59 per coefficient, and the two z-rotated pairs of m >= 1 (4)
//   per batch       every entry's sum over the batch's directions (a mul and an add each) and its accumulation (1)
// No scaling in the shader: the host finishes in double (prt_gltf_vertex_finish, not timed). A lower bound as the
// Phong count (the shared-memory traffic of the products is not counted), and the lobe tables' reads, 8 floats per
// coefficient and visible direction, are cached reads of tables counted once.
// Bytes: the vertex records (48 B), the SH table (840 B), of the lobe tables the two roughness-grid tables around
// each vertex's roughness (4 corners x PRT_GLTF_MU nodes x NK floats each read), the sums written (4 NE per vertex),
// the BVH touched.
static double gltf_lobe_flop(int order)
{
    return 3 + 6.0 * (order - 1) + 59.0 * order * (order + 1) / 2 + 4.0 * order * (order - 1) / 2;
}

// The rays of vertices [0, count) as prt_bake_gltf.comp traces them (only where mu = w.n > 0), through the C twin.
static void gltf_count(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, uint32_t count, roofline_traced_work *w,
                       uint64_t *facing)
{
    uint32_t sx, sy;
    prt_strata(s->rays, &sx, &sy);
    *facing = 0;
    for (uint32_t v = 0; v < count; v++) {
        const float *pp = m->positions + 3 * (size_t)v, *pn = m->normals + 3 * (size_t)v;
        vec3 n = v3(pn[0], pn[1], pn[2]), org = rt_offset_ray(v3(pp[0], pp[1], pp[2]), n);
        for (uint32_t si = 0; si < s->rays; si++) {
            vec3 dir = prt_direction(s->seed, v, si, sx, sy, n);
            if (!(v3_dot(dir, n) > 0)) continue;
            ++*facing;
            if (rt_trace_count(bvh, org, dir, 0, INFINITY, true, NULL, &w->c)) w->blocked++;
            else w->escaped++;
        }
    }
}

// The lobe tables vertices [0, count) read: per vertex its roughness cell's two grid tables.
static double gltf_table_bytes(const scene *sc, const prt_mesh *m, int order, uint32_t count)
{
    float *mat = bn_xcalloc(5 * (size_t)(m->vertex_count ? m->vertex_count : 1), sizeof *mat);
    bool used[PRT_GLTF_ROUGH_STEPS + 2] = {false};
    double tables = 0;
    if (!prt_gltf_vertex_materials(sc, m, mat))
        for (uint32_t v = 0; v < count; v++) {
            double w;
            int k = prt_gltf_rough_cell(mat[5 * (size_t)v + 4], &w);
            used[k] = used[k + 1] = true;
        }
    free(mat);
    for (int k = 0; k <= PRT_GLTF_ROUGH_STEPS + 1; k++) tables += used[k];
    return tables * 4.0 * PRT_GLTF_MU * order * order * 4;
}

typedef struct gltf_run {
    prt_gltf_kernel *k;
    uint32_t count;
} gltf_run;

static void gltf_record(gpu_context *ctx, VkCommandBuffer cmd, void *user)
{
    gltf_run *r = user;
    prt_gltf_kernel_record(ctx, cmd, r->k, r->count);
}

static double gltf_collect(gpu_context *ctx, void *user)
{
    gltf_run *r = user;
    gpu_timer_collect(ctx, &r->k->timer);
    return gpu_timer_ms(&r->k->timer, PRT_GLTF_KERNEL_DISPATCH);
}

static void measure_gltf(bench *b, const roofline_probes *p, roofline_span *sp, const char *scene_name, const scene *sc, const prt_mesh *m,
                         const rt_bvh *bvh, uint32_t count)
{
    const char *kernel = "prt_bake_gltf";
    prt_settings s;
    prt_settings_default(&s, PRT_GLOSSY);
    s.order = b->smoke ? 3 : 5, s.rays = b->smoke ? 64 : 1024, s.max_edge_m = 0, s.bounces = 0;
    if (count > 512) count = 512; // the bake's batch
    bench_begin(b, "roofline.kernel");
    bench_param_str(b, "scene", scene_name);
    bench_param_str(b, "brdf", "glTF metallic-roughness (prt_glossy_gltf.h tables), shadowed");
    bench_param_num(b, "mesh_vertices", m->vertex_count);
    bench_param_num(b, "vertices", count);
    bench_param_num(b, "order", s.order);
    bench_param_num(b, "rays_per_vertex", s.rays);
    prt_gltf_kernel k;
    if (prt_gltf_kernel_create(b->ctx, sc, m, &s, 0, &k) || k.node_count != bvh->node_count || k.tri_count != bvh->tri_count) {
        bench_param_str(b, "kernel", kernel);
        bench_failed(b, k.gpu ? "the kernel's BVH is not the counted one" : "the glTF bake kernel could not be made");
        bench_end(b);
        prt_gltf_kernel_destroy(b->ctx, &k);
        return;
    }
    bench_param_num(b, "lobe_tables", k.tables);
    roofline_traced_work w;
    roofline_work_begin(&w, bvh);
    uint64_t facing = 0;
    gltf_count(m, bvh, &s, count, &w, &facing);
    roofline_work_end(&w, bvh);
    const double nk = (double)s.order * s.order, nm = nk * nk, ne = 2 * nm, sh = roofline_sh_eval_flop(s.order);
    const double batches = (double)((s.rays + PRT_BAKE_LOCAL - 1) / PRT_BAKE_LOCAL);
    double flop = (F_OFFSET + 27) * PRT_BAKE_LOCAL * (double)count + (F_DIRECTION + 5) * (double)s.rays * count + roofline_traversal_flop(&w.c);
    flop += (double)w.escaped * (sh + 16 + gltf_lobe_flop(s.order)) + (ne * 2 * (double)s.rays + ne * batches) * count;
    const double io = 48.0 * count + 840.0 + gltf_table_bytes(sc, m, s.order, count) + 4.0 * ne * count;
    gltf_run run = {&k, count};
    roofline_traced_row(b, kernel, p, &(roofline_kernel){gltf_record, gltf_collect, &run}, &w, flop, io + roofline_bvh_bytes(&w), io, sp);
    prt_gltf_kernel_destroy(b->ctx, &k);
}

void roofline_measure_glossy(bench *b, const roofline_probes *p, roofline_span *sp, const char *scene_name, const scene *sc,
                             const prt_mesh *m, const rt_bvh *bvh, uint32_t count)
{
    if (b->smoke && count > 16) count = 16; // a glossy vertex costs 10-20 diffuse ones (the L^4 sums): the smoke run stays short
    measure_phong(b, p, sp, scene_name, m, bvh, count);
    measure_gltf(b, p, sp, scene_name, sc, m, bvh, count);
}
