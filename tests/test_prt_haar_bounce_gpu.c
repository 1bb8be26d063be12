// The interreflected Haar bake on the GPU (passes/prt_haar_bounce_gpu.h; docs/wavelets.md "Interreflection") against
// its C twin (prt_haar_bounce_bake) on lavapipe with synchronization validation: the floor under a box (313 vertices)
// at R = 8 with 1 and 2 bounces, rows to float rounding; where --bake-on auto puts the bake on this device; the
// memory budget's refusal before anything reaches the device.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "core/log.h"
#include "gpu_test.h"
#include "passes/prt_haar_bake.h"
#include "passes/prt_haar_bounce_gpu.h"
#include "scene/build.h"
#include "test_prt_common.h"

static gpu_context ctx;
static const double EPS_F = 0x1.0p-24; // half an ulp of 1 in float

static prt_haar_settings settings(int bounces, uint32_t r)
{
    prt_haar_settings s;
    prt_haar_settings_default(&s, PRT_INTERREFLECTED);
    s.bounces = bounces, s.cube_size = r, s.energy_drop = 0, s.bits = 0, s.max_edge_m = 0, s.max_vertices = 0;
    return s;
}

// Vertex v's channel c scattered into a dense vector.
static void dense_row(const prt_haar_data *d, uint32_t v, uint32_t c, double *row)
{
    memset(row, 0, d->coeff_count * sizeof *row);
    for (uint64_t e = d->row_start[v]; e < d->row_start[v + 1]; e++) row[d->index[e]] = d->value[e * d->channels + c];
}

// GPU against the C twin. Both fold the hits into G with the same C code in double and form every bounce's sums in
// the same order in float (the shader's `precise` forbids fused multiply-adds; x86-64 C has none by default), so
// where the two traversals return the same hits the rows agree to the rounding of the hit barycentrics. The bound
// per row, with u = EPS_F: a bounce sums at most V + 1 non-negative float terms per texel, each sum within
// (V + 1) u of its exact value relative, B bounces compounding, and g_0 rounded once to float; the orthonormal
// transform keeps the L2 norm: ||dg|| <= (B (V + 1) + 1) u ||g||, times 2 to spare. A ray that grazes an edge may
// hit the other triangle (or miss) on one side only: rows beyond the bound are counted, at most 2 % of them.
static void test_twin(const scene *sc, int bounces)
{
    prt_haar_settings s = settings(bounces, 8);
    prt_haar_data gd, cd;
    prt_haar_bake_stats gs, cs;
    CHECK(prt_haar_bake_scene(&ctx, sc, &s, &(prt_haar_bake_desc){.quiet = true, .path = PRT_BAKE_GPU}, &gd, &gs) == BN_OK);
    CHECK(prt_haar_bake_scene(&ctx, sc, &s, &(prt_haar_bake_desc){.quiet = true, .path = PRT_BAKE_CPU}, &cd, &cs) == BN_OK);
    CHECK(gs.path == PRT_BAKE_GPU && cs.path == PRT_BAKE_CPU);
    CHECK(gd.channels == 3 && cd.channels == 3 && gd.mesh.vertex_count == 313 && cd.mesh.vertex_count == 313);
    CHECK(gs.rays == cs.rays, "rays %llu (GPU) vs %llu (C)", (unsigned long long)gs.rays, (unsigned long long)cs.rays);
    const uint32_t n = gd.coeff_count, nv = gd.mesh.vertex_count;
    double *g = malloc(n * sizeof *g), *c = malloc(n * sizeof *c), worst = 0;
    uint32_t off = 0, exact = 0;
    const double bound = 2 * (bounces * (nv + 1.0) + 1) * EPS_F;
    for (uint32_t v = 0; v < nv; v++) {
        bool row_off = false, row_exact = true;
        for (uint32_t ch = 0; ch < 3; ch++) {
            dense_row(&gd, v, ch, g), dense_row(&cd, v, ch, c);
            double diff = 0, norm = 0;
            for (uint32_t i = 0; i < n; i++) diff += (g[i] - c[i]) * (g[i] - c[i]), norm += c[i] * c[i];
            diff = sqrt(diff), norm = sqrt(norm);
            row_exact &= diff == 0;
            if (diff > bound * norm) row_off = true;
            else if (norm > 0) worst = fmax(worst, diff / (bound * norm));
        }
        off += row_off, exact += row_exact;
    }
    printf("%d bounce%s, R 8: GPU vs C twin: %u of %u rows bit-identical, %u beyond the rounding bound (%.2e relative), the "
           "rest within %.3f of it; gather entries %llu vs %llu; rays+G %.2f s vs %.2f s, bounces %.3f s vs %.3f s\n",
           bounces, bounces > 1 ? "s" : "", exact, nv, off, bound, worst, (unsigned long long)gs.gather_entries,
           (unsigned long long)cs.gather_entries, gs.trace_s, cs.trace_s, gs.gather_s, cs.gather_s);
    CHECK(off <= nv / 50, "%u rows off", off);
    free(g), free(c);
    prt_haar_data_free(&gd), prt_haar_data_free(&cd);
}

// --bake-on auto picks the CPU on a CPU device (lavapipe) and the GPU elsewhere, as the SH bake.
static void test_auto(const scene *sc)
{
    prt_haar_settings s = settings(1, 8);
    prt_haar_data d;
    prt_haar_bake_stats st;
    CHECK(prt_haar_bake_scene(&ctx, sc, &s, &(prt_haar_bake_desc){.quiet = true}, &d, &st) == BN_OK);
    const prt_bake_path want = ctx.props.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU ? PRT_BAKE_CPU : PRT_BAKE_GPU;
    CHECK(st.path == want, "auto ran on the %s", prt_bake_path_name(st.path));
    printf("--bake-on auto on %s: %s\n", ctx.props.deviceName, prt_bake_path_name(st.path));
    prt_haar_data_free(&d);
}

// A cavity of 1225 vertices at R = 128 needs 3.7 GiB of fields: refused with one line on the GPU path too.
static void test_budget(void)
{
    scene_builder bd;
    scene_builder_init(&bd, "cavity");
    scene_material mt = scene_material_diffuse("m", 0.5f, 0.5f, 0.5f);
    prt_test_add_cavity(&bd, scene_builder_add_material(&bd, &mt), 1.0f, (float)(60 * M_PI / 180), 48, 24);
    scene sc;
    scene_builder_finish(&bd, &sc);
    prt_haar_data d;
    int errors = log_error_count();
    prt_haar_settings s = settings(1, 128);
    CHECK(prt_haar_bake_scene(&ctx, &sc, &s, &(prt_haar_bake_desc){.quiet = true, .path = PRT_BAKE_GPU}, &d, NULL) == BN_EINPUT);
    CHECK(log_error_count() == errors + 1, "%d error lines", log_error_count() - errors);
    scene_free(&sc);
}

int main(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    gpu_test_init(&ctx, true);
    scene sc;
    prt_test_floor_box(&sc);
    test_twin(&sc, 1);
    test_twin(&sc, 2);
    test_auto(&sc);
    test_budget();
    scene_free(&sc);
    gpu_test_finish(&ctx);
    return check_report();
}
