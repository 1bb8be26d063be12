// The interreflected Haar bake on the GPU (passes/prt_haar_bounce_gpu.h; docs/wavelets.md "Interreflection") against
// its C twin (prt_haar_bounce_bake) on lavapipe with synchronization validation: the floor under a box (313 vertices)
// at R = 8 with 1 and 2 bounces, rows to float rounding; where --bake-on auto puts the bake on this device; the
// memory budget's refusal before anything reaches the device; the progress of the rays and bounces on both twins
// (prt_haar_bounce_report): the lines appear and reach 100 %, the fraction rises from 0 to 1 batch by batch, and
// forced small batches and chunks give the same rows.
#include <math.h>
#include <stdio.h>
#include <unistd.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "core/log.h"
#include "gpu_test.h"
#include "passes/prt_haar_bake.h"
#include "passes/prt_haar_bounce_gpu.h"
#include "scene/build.h"
#include "support/haar_bound.h"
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
// transform keeps the L2 norm: ||dg|| <= (B (V + 1) + 1) u ||g||, times 2 to spare. The GPU path's rows are then
// transformed on the GPU in float (passes/prt_haar_transform.h) from g Omega rounded to float (u ||g Omega||): the
// transform's rounding is at most gamma_{6L} || |H| f || <= gamma_{6L} sqrt(3 L + 1) ||f|| for f >= 0
// (test_prt_haar_bake's transform_bound; L = 3 at R = 8), relative to the row's norm. A ray that grazes an edge may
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
    const double bound = 2 * (bounces * (nv + 1.0) + 1) * EPS_F + EPS_F + haar_bound_gamma(8) * sqrt(3 * 3 + 1);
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

// The progress hook's record: each update's step and fraction, in order.
#define MAX_UPDATES 2048
static struct {
    char step[MAX_UPDATES][64];
    double f[MAX_UPDATES];
    int n;
} rec;
static void record(void *user, const char *step, double fraction)
{
    (void)user;
    if (rec.n == MAX_UPDATES) return;
    snprintf(rec.step[rec.n], sizeof rec.step[0], "%s", step);
    rec.f[rec.n++] = fraction;
}
// A clock 10 s on at every reading: each update is past the 5 s a progress line waits when stderr is not a terminal.
static double fake_now;
static double fake_clock(void *user)
{
    (void)user;
    return fake_now += 10;
}

// Checks the record of one step from update *at on: named `name`, fraction 0 first, then `updates` fractions rising
// (at most 1), then 1; *at moves past it.
static void check_step(int *at, const char *name, int updates)
{
    int i = *at, n = 0;
    CHECK(i < rec.n && strcmp(rec.step[i], name) == 0, "update %d: step '%s', want '%s'", i, i < rec.n ? rec.step[i] : "(none)", name);
    CHECK(i < rec.n && rec.f[i] == 0, "%s starts at %g", name, i < rec.n ? rec.f[i] : -1);
    double last = 0;
    for (i++; i < rec.n && strcmp(rec.step[i], name) == 0; i++, n++) {
        CHECK(rec.f[i] >= last && rec.f[i] <= 1, "%s: fraction %g after %g", name, rec.f[i], last);
        last = rec.f[i];
    }
    CHECK(last == 1, "%s ends at %g", name, last);
    CHECK(n == updates + 1, "%s: %d updates after the start, want %d and the end's", name, n, updates);
    *at = i;
}

// The interreflected bake's progress on the GPU: 313 vertices in forced batches of 64 (5 rays updates) and 384
// texels in chunks of 100, each of the 2 passes of a chunk in 16 slices of 20 vertices (PRT_HAAR_GATHER_SLICES; 4 x 2
// x 16 = 128 bounce updates), the lines captured from stderr (verbose, a clock stepping 10 s: every
// update prints), then the C twin's steps from the hook. The forced batches and chunks must not change a row: each
// vertex's rays and each texel's bounces are independent, so the rows equal the default bake's bit for bit.
static void test_progress(const scene *sc)
{
    prt_haar_settings s = settings(2, 8);
    prt_haar_data d, ref;
    CHECK(prt_haar_bake_scene(&ctx, sc, &s, &(prt_haar_bake_desc){.quiet = true, .path = PRT_BAKE_GPU}, &ref, NULL) == BN_OK);
    FILE *cap = tmpfile();
    CHECK(cap != NULL);
    if (!cap) return;
    const bool verbose = log_is_verbose();
    fflush(stderr);
    const int saved = dup(2);
    dup2(fileno(cap), 2);
    log_set_verbose(true);
    rec.n = 0;
    bn_result r = prt_haar_bake_scene(&ctx, sc, &s, &(prt_haar_bake_desc){.path = PRT_BAKE_GPU, .batch_vertices = 64, .chunk_texels = 100,
                                                                             .on_progress = record, .clock = fake_clock}, &d, NULL);
    fflush(stderr);
    dup2(saved, 2);
    close(saved);
    log_set_verbose(verbose);
    CHECK(r == BN_OK);
    if (r) return;
    int at = 0;
    check_step(&at, "haar interreflection rays (GPU)", 5);
    check_step(&at, "haar interreflection bounces 2 (GPU)", 4 * 2 * PRT_HAAR_GATHER_SLICES);
    CHECK(at == rec.n, "%d updates after the steps", rec.n - at);
    // The lines: every update of each step printed, the last at 100 % with nothing left.
    char line[512];
    int lines[2] = {0}, full[2] = {0};
    const char *names[2] = {"haar interreflection rays (GPU): ", "haar interreflection bounces 2 (GPU): "};
    rewind(cap);
    while (fgets(line, sizeof line, cap)) {
        for (int k = 0; k < 2; k++) {
            if (strncmp(line, names[k], strlen(names[k]))) continue;
            lines[k]++;
            full[k] += strstr(line, "100.0%") && strstr(line, "ETA 0.0s");
        }
    }
    fclose(cap);
    printf("GPU bounce progress: %d rays lines, %d bounce lines, %d / %d at 100 %%\n", lines[0], lines[1], full[0], full[1]);
    const int want_bounce = 4 * 2 * PRT_HAAR_GATHER_SLICES + 2; // the start's, every slice's, the end's
    CHECK(lines[0] == 7 && lines[1] == want_bounce, "%d rays lines (want 7), %d bounce lines (want %d)", lines[0], lines[1], want_bounce);
    CHECK(full[0] >= 1 && full[1] >= 1, "lines at 100 %%: %d rays, %d bounces", full[0], full[1]);
    CHECK(d.coeff_count == ref.coeff_count && d.row_start[d.mesh.vertex_count] == ref.row_start[ref.mesh.vertex_count]);
    const uint64_t entries = ref.row_start[ref.mesh.vertex_count];
    CHECK(memcmp(d.index, ref.index, entries * sizeof *d.index) == 0 && memcmp(d.value, ref.value, entries * 3 * sizeof *d.value) == 0,
          "forced batches and chunks changed the rows");
    prt_haar_data_free(&d), prt_haar_data_free(&ref);
    // The C twin: the rays (job 0's half per vertex: 156 updates), then one step per bounce pass.
    rec.n = 0;
    CHECK(prt_haar_bake_scene(&ctx, sc, &s, &(prt_haar_bake_desc){.quiet = true, .path = PRT_BAKE_CPU, .on_progress = record}, &d, NULL) == BN_OK);
    at = 0;
    check_step(&at, "haar interreflection rays", 156);
    check_step(&at, "haar interreflection bounce 1/2", 156);
    check_step(&at, "haar interreflection bounce 2/2", 156);
    CHECK(at == rec.n, "%d updates after the steps", rec.n - at);
    prt_haar_data_free(&d);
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
    test_progress(&sc);
    test_budget();
    scene_free(&sc);
    gpu_test_finish(&ctx);
    return check_report();
}
