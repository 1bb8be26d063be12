// The roofline's standalone bake kernel (src/passes/prt_bake_kernel.h, timed by bench/roofline_bake.c and
// bench/roofline_glossy.c) against the product path prt_gpu_bake, on lavapipe with validation: every pass the
// roofline times (shadowed, unshadowed, a gather pass of interreflection, the glossy pass with its matrices) gives
// the same floats as the bake, compared with memcmp; likewise the glTF BRDF's kernel (prt_gltf_kernel) against
// prt_gltf_gpu_bake, its float sums finished on the host as that bake finishes them.
//
// Bit for bit, not to rounding: both run the same SPIR-V with the same specialization constants (order, channels,
// trace kind, the subgroup size) and push constants (rays, strata, seed, chunk), on buffers made by the same
// functions (bake_upload) from the same mesh, and a vertex's workgroup reads only its own vertex record, the BVH and
// (gather) the previous pass: the batches the bake cuts the vertices into (64, then adaptive, in 8 slices) and the
// kernel's one dispatch over every vertex cannot change a value. A difference here means the roofline is timing
// another kernel than the product's.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "gpu_test.h"
#include "passes/prt_bake.h"
#include "passes/prt_bake_kernel.h"
#include "passes/prt_gltf_bake.h"
#include "test_prt_common.h"

static gpu_context ctx;

// Runs the kernel of pass `trace` once over every vertex of m and reads its outputs.
static bn_result kernel_run(const prt_mesh *m, const prt_settings *s, prt_trace trace, const float *previous, float *diffuse,
                            float *glossy, bool *made_glossy)
{
    prt_bake_kernel k;
    bn_result r = prt_bake_kernel_create(&ctx, m, s, trace, previous, &k);
    if (!r) {
        VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.bake_kernel");
        prt_bake_kernel_record(&ctx, cmd, &k, 0, m->vertex_count);
        r = gpu_cmd_submit_wait(&ctx, cmd, NULL);
        if (!r) gpu_timer_collect(&ctx, &k.timer);
        if (!r) r = prt_bake_kernel_read(&ctx, &k, 0, m->vertex_count, diffuse, glossy);
        *made_glossy = k.glossy;
    }
    prt_bake_kernel_destroy(&ctx, &k);
    return r;
}

static uint32_t count_differing(const float *a, const float *b, size_t n)
{
    uint32_t d = 0;
    for (size_t i = 0; i < n; i++) d += memcmp(&a[i], &b[i], sizeof *a) != 0;
    return d;
}

// One case: the product bake of settings s, then the kernel of its last pass (a gather reads the product's own
// direct pass, baked on its own with single_pass), compared with the product's result.
static void check_case(const char *what, const prt_mesh *mesh, const prt_settings *s)
{
    prt_data full = {.mesh = *mesh}, direct = {.mesh = *mesh};
    const prt_bake_desc gpu = {.quiet = true, .path = PRT_BAKE_GPU};
    bn_result r = prt_gpu_bake(&ctx, s, &gpu, &full, NULL);
    CHECK(!r, "%s: the product bake failed", what);
    const prt_trace last = s->bounces > 0 ? PRT_TRACE_GATHER : s->transport == PRT_UNSHADOWED ? PRT_TRACE_NONE : PRT_TRACE_ANY;
    if (!r && last == PRT_TRACE_GATHER) {
        const prt_bake_desc first = {.quiet = true, .path = PRT_BAKE_GPU, .single_pass = true, .pass = 0};
        prt_settings one = *s;
        one.bounces = 1; // the direct pass of a 1-bounce bake: the kernel's gather is that bake's last pass
        r = prt_gpu_bake(&ctx, &one, &first, &direct, NULL);
        CHECK(!r, "%s: the product's direct pass failed", what);
    }
    const uint32_t nv = mesh->vertex_count;
    const size_t nd = prt_diffuse_floats(s->order, prt_channels(s));
    const size_t ng = s->transport == PRT_GLOSSY ? prt_glossy_floats(s->order, prt_channels(s)) : 0;
    float *kd = bn_xcalloc((size_t)nv * nd, sizeof *kd), *kg = bn_xcalloc((size_t)nv * ng + 1, sizeof *kg);
    bool made_glossy = false;
    if (!r) {
        prt_settings ks = *s;
        if (last == PRT_TRACE_GATHER) ks.bounces = 1;
        r = kernel_run(mesh, &ks, last, last == PRT_TRACE_GATHER ? direct.diffuse : NULL, kd, ng ? kg : NULL, &made_glossy);
        CHECK(!r, "%s: the standalone kernel failed", what);
    }
    if (!r) {
        const uint32_t dd = count_differing(kd, full.diffuse, (size_t)nv * nd);
        const uint32_t dg = ng ? count_differing(kg, full.glossy, (size_t)nv * ng) : 0;
        printf("%s: %u vertices, %zu transport floats each%s: %u and %u floats differ from prt_gpu_bake's\n", what, nv, nd,
               ng ? " + the glossy matrix" : "", dd, dg);
        CHECK(dd == 0, "%s: %u of %zu transport floats differ", what, dd, (size_t)nv * nd);
        CHECK(made_glossy == (ng > 0), "%s: the kernel %s the glossy matrices", what, made_glossy ? "made" : "did not make");
        CHECK(dg == 0, "%s: %u of %zu glossy floats differ", what, dg, (size_t)nv * ng);
    }
    free(kd), free(kg);
    // The meshes are the caller's: only the transport arrays are freed here.
    free(full.diffuse), free(full.glossy), free(direct.diffuse), free(direct.glossy);
}

// The glTF kernel over vertices [0, min(V, 512)) (its one dispatch), finished per vertex as prt_gltf_gpu_bake's
// finish_all does (the float sums to double, prt_gltf_vertex_finish, the result to float), against that bake.
static void check_gltf(const scene *sc, const prt_mesh *mesh)
{
    prt_settings s;
    prt_settings_default(&s, PRT_GLOSSY);
    s.order = 3, s.rays = 64, s.max_edge_m = 0, s.bounces = 0;
    prt_mesh copy = {0};
    prt_data out = {0};
    CHECK(!prt_mesh_build(sc, 0, 0, &copy) && copy.vertex_count == mesh->vertex_count, "glTF: the mesh again");
    bn_result r = prt_gltf_gpu_bake(&ctx, sc, &copy, &s, 0, &out);
    CHECK(!r, "glTF: the product bake failed");
    prt_gltf_kernel k;
    const uint32_t count = mesh->vertex_count < 512 ? mesh->vertex_count : 512;
    if (!r) {
        r = prt_gltf_kernel_create(&ctx, sc, mesh, &s, 0, &k);
        CHECK(!r, "glTF: the standalone kernel failed");
    }
    if (r) {
        prt_mesh_free(&copy);
        prt_data_free(&out);
        return;
    }
    const size_t nk = (size_t)s.order * s.order, nm = nk * nk, ng = prt_glossy_floats(s.order, 3);
    float *sums = bn_xcalloc(count * 2 * nm, sizeof *sums), *mat = bn_xcalloc(5 * (size_t)mesh->vertex_count, sizeof *mat);
    double *ap = bn_xcalloc(2 * nm, sizeof *ap), *acc = bn_xcalloc(ng, sizeof *acc);
    VkCommandBuffer cmd = gpu_cmd_begin(&ctx, "test.gltf_kernel");
    prt_gltf_kernel_record(&ctx, cmd, &k, count);
    r = gpu_cmd_submit_wait(&ctx, cmd, NULL);
    if (!r) gpu_timer_collect(&ctx, &k.timer);
    if (!r) r = prt_gltf_kernel_read(&ctx, &k, count, sums);
    if (!r) r = prt_gltf_vertex_materials(sc, mesh, mat);
    CHECK(!r, "glTF: the kernel's run or the materials");
    uint32_t differ = 0;
    for (uint32_t v = 0; !r && v < count; v++) {
        for (size_t e = 0; e < 2 * nm; e++) ap[e] = sums[(size_t)v * 2 * nm + e];
        const float *nf = mesh->normals + 3 * (size_t)v;
        const double n[3] = {nf[0], nf[1], nf[2]};
        prt_gltf_vertex_finish(n, mat + 5 * (size_t)v, s.rays, s.order, ap, ap + nm, acc);
        for (size_t e = 0; e < ng; e++) {
            const float f = (float)acc[e];
            differ += memcmp(&f, &out.glossy[(size_t)v * ng + e], sizeof f) != 0;
        }
    }
    printf("glTF glossy order 3: %u vertices, %zu matrix floats each: %u floats differ from prt_gltf_gpu_bake's\n", count, ng, differ);
    CHECK(!r && differ == 0, "glTF: %u of %zu matrix floats differ", differ, (size_t)count * ng);
    free(sums), free(mat), free(ap), free(acc);
    prt_gltf_kernel_destroy(&ctx, &k);
    prt_data_free(&out);
    prt_mesh_free(&copy);
}

int main(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    gpu_test_init(&ctx, true);
    scene sc;
    prt_test_sphere_on_plane(&sc, 0.6f);
    // The mesh's vertex count is not a multiple of 64, so the bake's last batch is a partial one.
    prt_mesh m = {0};
    CHECK(!prt_mesh_build(&sc, 0, 0, &m), "the bake mesh");
    printf("mesh: %u vertices, %u triangles\n", m.vertex_count, m.index_count / 3);
    struct { const char *what; prt_transport t; int order, bounces; uint32_t rays; } cases[] = {
        {"shadowed order 4", PRT_SHADOWED, 4, 0, 64},
        {"unshadowed order 5", PRT_UNSHADOWED, 5, 0, 64},
        {"gather (interreflected, 1 bounce) order 3", PRT_INTERREFLECTED, 3, 1, 64},
        {"glossy order 3", PRT_GLOSSY, 3, 0, 100},
        {"glossy with a bounce: the gather pass with the matrices, order 2", PRT_GLOSSY, 2, 1, 64}};
    for (size_t c = 0; m.vertex_count && c < sizeof cases / sizeof *cases; c++) {
        prt_settings s;
        prt_settings_default(&s, cases[c].t);
        s.order = cases[c].order, s.bounces = cases[c].bounces, s.rays = cases[c].rays, s.max_edge_m = 0;
        check_case(cases[c].what, &m, &s);
    }
    if (m.vertex_count) check_gltf(&sc, &m);
    // A gather kernel without its previous pass is refused with one line.
    prt_settings s;
    prt_settings_default(&s, PRT_INTERREFLECTED);
    s.bounces = 1;
    prt_bake_kernel k;
    CHECK(prt_bake_kernel_create(&ctx, &m, &s, PRT_TRACE_GATHER, NULL, &k) == BN_EINPUT, "a gather kernel without the previous pass is refused");
    prt_mesh_free(&m);
    scene_free(&sc);
    gpu_test_finish(&ctx);
    return check_report();
}
