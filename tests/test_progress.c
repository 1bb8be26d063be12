// The progress line's ETA (core/util.h progress_eta_s; issue 15: within 25 % of the final time once 10 % of the work
// is done), replayed deterministically: a fake clock (the progress module's clock hook) steps through recorded
// sequences of batch times, built from the cost model of the bakes that report progress (src/passes/prt_bake.c:
// pilot, batches, passes weighed by the pilot; the Haar bake's equal batches), with seeded noise. No device, no timing.
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "check.h"
#include "core/util.h"
#include "passes/prt_bake.h"

// The fixed cost per submit, seconds of process CPU time: measured 0.15-0.8 ms (2026-12-25, ASan build, validation,
// lavapipe, test_prt_bake's 5,208-vertex scene, from the pilot's fit); every model runs at 0.35 and at 2 ms.
static double FIXED;
static double fake_now;
static double fake_clock(void *user)
{
    (void)user;
    return fake_now;
}

// A recorded bake: the (time, fraction) of every progress update, time from the progress line's start.
#define MAX_UPDATES 4096
typedef struct run {
    double t[MAX_UPDATES], f[MAX_UPDATES];
    int n;
} run;

static void add(run *r, double t, double f)
{
    if (r->n < MAX_UPDATES) r->t[r->n] = t, r->f[r->n++] = f;
}

// Replays r through a progress whose clock is fake_now; returns the worst |predicted total / final total - 1| over the
// updates with fraction >= 0.1, the prediction being elapsed + progress_eta_s. *naive: the same for elapsed / f (the
// estimator before 2026-12-25), to show what the replayed sequence does to it.
static double replay(const run *r, double *naive)
{
    progress p;
    fake_now = 0;
    progress_begin_clock(&p, "test", 1, fake_clock, NULL);
    double total = r->t[r->n - 1], worst = 0, worst_naive = 0;
    for (int i = 0; i < r->n; i++) {
        fake_now = r->t[i];
        progress_update_fraction(&p, r->f[i]);
        if (r->f[i] < 0.1 || r->f[i] >= 1) continue;
        double eta = progress_eta_s(&p);
        CHECK(eta >= 0, "update %d: ETA unknown at fraction %.3f", i, r->f[i]);
        worst = fmax(worst, fabs((r->t[i] + eta) / total - 1));
        worst_naive = fmax(worst_naive, fabs(r->t[i] / r->f[i] / total - 1));
    }
    progress_end(&p);
    if (naive) *naive = worst_naive;
    return worst;
}

// Seeded multiplicative noise in [1 - amp, 1 + amp] (a 64-bit LCG), for the batch times of a loaded machine.
static double noise(uint64_t *state, double amp)
{
    *state = *state * 6364136223846793005ull + 1442695040888963407ull;
    return 1 + amp * (2.0 * (double)(*state >> 11) / 9007199254740992.0 - 1);
}

// The GPU bake's schedule (prt_bake.c gpu_pilot, bake_pass): per kind of pass, a pilot of an untimed 64-vertex block
// plus 8 timed blocks of `block` vertices and 4 single vertices, weighed by the product's own model of the pass
// (prt_bake_pilot_fit, prt_bake_pass_model_s); the passes in batches, the first of 64 vertices, the next ones whole slices
// of nv / 8 (the batch size a 0.25 s submit target gives exceeds a slice at these sizes). A batch of n vertices costs
// fixed + n * per_vertex[kind] (the fixed cost: submit, validation layer, fence wait), the first dispatch of a kind
// `compile` more. The fraction is the product's: the pilot's time first, each pass by its piloted cost per vertex.
typedef struct gpu_model {
    int passes;
    int kind[4];               // kind of pass i (0 direct, 1 gather, ...)
    double per_vertex[4];      // seconds per vertex, by kind
    double fixed, compile, amp; // seconds per submit, first-dispatch compile, noise amplitude
    uint32_t nv, block;
    bool old_pilot;            // the pilot before 2026-12-25: cost per vertex = the blocks' mean, no fixed cost
} gpu_model;

static void gpu_sequence(const gpu_model *m, uint64_t seed, run *r)
{
    memset(r, 0, sizeof *r);
    double t = 0, cost[4] = {0}, total = 0;
    bool piloted[4] = {false};
    add(r, 0, 0);
    for (int i = 0; i < m->passes; i++) {
        int k = m->kind[i];
        if (!piloted[k]) {
            t += m->compile + m->fixed + 64 * m->per_vertex[k] * noise(&seed, m->amp);
            double blocks_s = 0, singles_s = 0, fixed_s, vertex_s;
            for (int b = 0; b < 8; b++) blocks_s += (m->fixed + m->block * m->per_vertex[k]) * noise(&seed, m->amp);
            for (int b = 0; b < 4; b++) singles_s += (m->fixed + m->per_vertex[k]) * noise(&seed, m->amp);
            t += blocks_s + singles_s;
            prt_bake_pilot_fit(blocks_s, 8, m->block, singles_s, 4, &fixed_s, &vertex_s);
            cost[k] = m->old_pilot ? blocks_s / (8.0 * m->block) : prt_bake_pass_model_s(fixed_s, vertex_s, m->nv, 65472) / m->nv;
            piloted[k] = true;
        }
        total += cost[k] * m->nv;
    }
    double before = t;
    total += before;
    for (int i = 0; i < m->passes; i++) {
        int k = m->kind[i];
        uint32_t slice = m->nv / 8, done = 0;
        while (done < m->nv) {
            uint32_t n = done == 0 ? 64 : done == 64 ? slice - 64 : slice;
            if (n > m->nv - done) n = m->nv - done;
            t += (m->fixed + n * m->per_vertex[k]) * noise(&seed, m->amp);
            done += n;
            add(r, t, (before + cost[k] * done) / total);
        }
        before += cost[k] * m->nv;
    }
    r->f[r->n - 1] = 1; // the last update's fraction is 1 to rounding: say so exactly
}

// The case measured on 2026-12-25 (docs/prt.md "ETA"): the unshadowed GPU pass, which traces nothing, where the
// fixed cost per submit weighs most. The old pilot (blocks of 16 vertices, cost = the blocks' mean) paid it once per
// 16 vertices, the pass's batches once per 651: each vertex looked dearer than it is, the fraction lagged the time
// and the ETA was too long (160 % measured). Replayed with the old pilot the bound fails (the check that the model
// shows the failure); with the new pilot (blocks of 32 and single vertices, the fixed cost fitted) it holds.
// Costs: 30 us per vertex (the pilot's fit on that scene), 50 ms first-dispatch compile; noise +-15 % per submit (a
// loaded machine's CPU time moves by about that from one submit to the next). Seeds 1..20: the bound holds for each.
static void test_gpu_unshadowed(void)
{
    static run r;
    for (int old = 1; old >= 0; old--) {
        gpu_model m = {.passes = 1, .kind = {0}, .per_vertex = {30e-6}, .fixed = FIXED, .compile = 0.05, .amp = 0.15, .nv = 5208,
                       .block = old ? 16 : 32, .old_pilot = old};
        double worst = 0, naive = 0;
        for (uint64_t seed = 1; seed <= 20; seed++) {
            gpu_sequence(&m, seed, &r);
            double nv_err;
            worst = fmax(worst, replay(&r, &nv_err));
            naive = fmax(naive, nv_err);
        }
        printf("GPU unshadowed model, %s pilot: worst ETA error after 10 %%: %.1f %% (elapsed / f: %.1f %%)\n", old ? "old" : "new",
               100 * worst, 100 * naive);
        if (old) CHECK(worst > 0.25, "the model no longer shows the failure it replays (off by only %.1f %%)", 100 * worst);
        else CHECK(worst <= 0.25, "ETA off by %.1f %%", 100 * worst);
    }
}

// Passes of different cost per vertex (shadowed direct, gather, glossy: 50 / 90 / 1000 us per vertex, the pilot's
// fits at 256 rays, order 3, ASan, lavapipe), each weighed by the pilot's fit, its noise included: a shadowed
// direct pass then 2 gathers (interreflected), and a direct pass then a glossy gather (glossy, 1 bounce). The rate
// since the first update then follows the fraction through the pass changes; noise +-15 %.
static void test_gpu_passes(void)
{
    gpu_model inter = {.passes = 3, .kind = {0, 1, 1}, .per_vertex = {50e-6, 90e-6}, .fixed = FIXED, .compile = 0.05, .amp = 0.15,
                       .nv = 5208, .block = 32};
    gpu_model glossy = {.passes = 2, .kind = {0, 1}, .per_vertex = {50e-6, 1000e-6}, .fixed = FIXED, .compile = 0.05, .amp = 0.15,
                        .nv = 5208, .block = 32};
    gpu_model shadowed = {.passes = 1, .kind = {0}, .per_vertex = {50e-6}, .fixed = FIXED, .compile = 0.05, .amp = 0.15, .nv = 5208,
                          .block = 32};
    // Pilot blocks of 64 vertices (a 50k-vertex mesh: 1 % in 8 blocks): the fixed cost's share of the pilot shrinks.
    gpu_model big = {.passes = 3, .kind = {0, 1, 1}, .per_vertex = {50e-6, 90e-6}, .fixed = FIXED, .compile = 0.05, .amp = 0.15,
                     .nv = 51200, .block = 64};
    const gpu_model *models[] = {&shadowed, &inter, &glossy, &big};
    const char *names[] = {"shadowed", "interreflected, 2 bounces", "glossy, 1 bounce", "interreflected, 51,200 vertices"};
    static run r;
    for (int c = 0; c < 4; c++) {
        double worst = 0;
        for (uint64_t seed = 1; seed <= 20; seed++) {
            gpu_sequence(models[c], seed, &r);
            worst = fmax(worst, replay(&r, NULL));
        }
        printf("GPU %s model: worst ETA error after 10 %%: %.1f %%\n", names[c], 100 * worst);
        CHECK(worst <= 0.25, "%s: ETA off by %.1f %%", names[c], 100 * worst);
    }
}

// The Haar bake (prt_haar_bake.c): equal batches of vertices, progress by vertex count; the first batch also pays
// the pipeline's first-dispatch compile (here as long as 3 batches), which elapsed / f carries to the end. Also a
// CPU-path-like run: 650 updates (a group of 8 vertices each) with +-30 % noise per update.
static void test_haar_and_cpu(void)
{
    static run r;
    double worst_haar = 0, worst_cpu = 0;
    for (uint64_t seed = 1; seed <= 20; seed++) {
        uint64_t st = seed;
        memset(&r, 0, sizeof r);
        add(&r, 0, 0);
        double t = 0;
        for (int b = 1; b <= 40; b++) {
            t += (b == 1 ? 3.0 : 0) + noise(&st, 0.15);
            add(&r, t, b / 40.0);
        }
        worst_haar = fmax(worst_haar, replay(&r, NULL));
        memset(&r, 0, sizeof r);
        add(&r, 0, 0);
        t = 0;
        for (int g = 1; g <= 650; g++) {
            t += 0.01 * noise(&st, 0.3);
            add(&r, t, g / 650.0);
        }
        worst_cpu = fmax(worst_cpu, replay(&r, NULL));
    }
    printf("Haar model: %.1f %%, CPU-path model: %.1f %%\n", 100 * worst_haar, 100 * worst_cpu);
    CHECK(worst_haar <= 0.25, "Haar: ETA off by %.1f %%", 100 * worst_haar);
    CHECK(worst_cpu <= 0.25, "CPU path: ETA off by %.1f %%", 100 * worst_cpu);
}

// The estimate's edges: unknown before any progress, 0 at the end, and the fake clock is the one used.
static void test_edges(void)
{
    progress p;
    fake_now = 100;
    progress_begin_clock(&p, "edges", 10, fake_clock, NULL);
    CHECK(progress_eta_s(&p) < 0, "no progress yet: unknown");
    fake_now = 102;
    progress_update(&p, 2); // 2 of 10 in 2 s: 8 s left at that rate
    CHECK(fabs(progress_eta_s(&p) - 8) < 1e-9, "ETA %.6f, want 8", progress_eta_s(&p));
    fake_now = 104;
    progress_update(&p, 3); // the rate since the first update: 1 per 2 s, 14 s left
    CHECK(fabs(progress_eta_s(&p) - 14) < 1e-9, "ETA %.6f, want 14", progress_eta_s(&p));
    fake_now = 105;
    progress_update(&p, 10);
    CHECK(progress_eta_s(&p) == 0, "done: 0 left");
    progress_end(&p);
}

int main(void)
{
    test_edges();
    for (int k = 0; k < 2; k++) {
        FIXED = k ? 2e-3 : 0.35e-3;
        printf("fixed cost per submit %.2f ms:\n", 1e3 * FIXED);
        test_gpu_unshadowed();
        test_gpu_passes();
    }
    test_haar_and_cpu();
    return check_report();
}
