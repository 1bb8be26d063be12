// The CPCA cache (prt/prt_cpca_cache.h), on the CPU: a compression written and read back is the compression to the
// bit (means, bases, clusters, weights, error); every key field that changes it makes a file stale (and names
// itself), the builder's version too; a damaged file is corrupt, never read; the compression through the cache
// (prt_cpca_load_or_build) equals a fresh prt_cpca_build to the bit from the file, misses when C, n', the rounds, the
// order, the input or a bake setting changes, and rebuilds a damaged or stale file with one line. The GPU side (render
// through the cache) is tests/cli_prt_cpca.sh.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "support/cache_dir.h"
#include "core/hash.h"
#include "core/log.h"
#include "prt/prt_cpca_cache.h"
#include "prt/prt_part.h"
#include "test_prt_common.h"

static uint64_t rng = 0x9E3779B97F4A7C15ull;
static double uniform(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) * 0x1.0p-53;
}

// n points of dimension d around 5 centres (what a transport's clusters look like, roughly).
static float *points(uint32_t n, uint32_t d)
{
    float *x = malloc((size_t)n * d * sizeof *x), centre[5][64];
    for (int c = 0; c < 5; c++)
        for (uint32_t i = 0; i < d; i++) centre[c][i] = (float)(4 * uniform() - 2);
    for (uint32_t p = 0; p < n; p++)
        for (uint32_t i = 0; i < d; i++) x[(size_t)p * d + i] = centre[p % 5][i] + (float)(0.3 * (uniform() - 0.5));
    return x;
}

// Two compressions equal to the bit: counts, every array, the error and the rounds.
static bool same_cpca(const prt_cpca *a, const prt_cpca *b)
{
    if (a->count != b->count || a->dim != b->dim || a->clusters != b->clusters || a->vectors != b->vectors) return false;
    size_t cd = (size_t)a->clusters * a->dim, nv = a->vectors;
    return !memcmp(a->mean, b->mean, cd * 4) && !memcmp(a->basis, b->basis, cd * nv * 4) && !memcmp(a->cluster, b->cluster, a->count * 4u) &&
           !memcmp(a->weights, b->weights, (size_t)a->count * nv * 4) && a->sq_error == b->sq_error && a->sq_norm == b->sq_norm &&
           a->lloyd_rounds == b->lloyd_rounds && a->refine_rounds == b->refine_rounds;
}

// order 2, glossy rows (1 + 4) x 4 terms x 1 channel: D = 20.
static prt_cpca_cache_key glossy_key(uint32_t clusters, uint32_t vectors, uint32_t count)
{
    return (prt_cpca_cache_key){.clusters = clusters, .vectors = vectors, .refine = 2, .layout = {5, 4, 1}, .order = 2,
                                .transport = PRT_GLOSSY, .scene_hash = 0x1111, .source_key = 0x2222, .mesh_hash = 0x3333,
                                .input_hash = 0x4444, .vertex_count = count};
}

static void build(const prt_cpca_cache_key *k, prt_cpca *c)
{
    float *x = points(k->vertex_count, prt_cpca_dim(&k->layout));
    CHECK(prt_cpca_build(x, k->vertex_count, prt_cpca_dim(&k->layout),
                         &(prt_cpca_desc){.clusters = k->clusters, .vectors = k->vectors, .refine = k->refine, .what = "test"}, c) == BN_OK);
    free(x);
}

// A round trip gives the compression to the bit; each key field changed in the wanted key is stale, its reason naming it.
static void test_keys(const char *path, prt_cpca_cache_key k)
{
    prt_cpca c, back;
    build(&k, &c);
    CHECK(prt_cpca_cache_write(path, &k, &c, 1.5, true) == BN_OK);
    char why[512] = "";
    double make_s = 0;
    prt_cache_status st = prt_cpca_cache_read(path, &k, &back, &make_s, why, sizeof why);
    CHECK(st == PRT_CACHE_OK, "C %u n' %u: %s", k.clusters, k.vectors, why);
    CHECK(st == PRT_CACHE_OK && same_cpca(&c, &back), "C %u n' %u: the compression back to the bit", k.clusters, k.vectors);
    CHECK(make_s == (prt_reproducible() ? 0 : 1.5)); // SOURCE_DATE_EPOCH leaves the time out
    prt_cpca_free(&back);
    static const char *const names[] = {"scene_hash", "transport", "order", "rows", "terms", "channels", "clusters", "vectors",
                                        "refine", "source_key", "vertex_count", "mesh_hash", "input_hash"};
    for (int f = 0; f < 13; f++) {
        prt_cpca_cache_key w = k;
        switch (f) {
        case 0: w.scene_hash ^= 1; break;
        case 1: w.transport = PRT_SHADOWED; break;
        case 2: w.order = 3, w.layout.terms = 9, w.layout.rows = 10; break;
        case 3: w.layout.rows = k.layout.rows == 1 ? 1 + k.layout.terms : 1; break;
        case 4: w.layout.terms += 1; break;
        case 5: w.layout.channels = 4 - k.layout.channels; break; // 1 <-> 3
        case 6: w.clusters += 1; break;
        case 7: w.vectors = k.vectors ? k.vectors - 1 : 1; break;
        case 8: w.refine += 1; break;
        case 9: w.source_key ^= 1; break;
        case 10: w.vertex_count += 1; break;
        case 11: w.mesh_hash ^= 1; break;
        case 12: w.input_hash ^= 1; break;
        }
        st = prt_cpca_cache_read(path, &w, &back, NULL, why, sizeof why);
        CHECK(st == PRT_CACHE_STALE && !back.mean, "%s changed: status %d", names[f], (int)st);
        CHECK(strstr(why, names[f]) != NULL, "the reason '%s' names %s", why, names[f]);
    }
    prt_cpca_free(&c);
}

static uint8_t *read_bytes(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    CHECK(f != NULL);
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    *n = (size_t)ftell(f);
    rewind(f);
    uint8_t *b = malloc(*n + 8);
    CHECK(fread(b, 1, *n, f) == *n);
    fclose(f);
    return b;
}

static void write_bytes(const char *path, const uint8_t *b, size_t n)
{
    FILE *f = fopen(path, "wb");
    CHECK(f && fwrite(b, 1, n, f) == n);
    if (f) fclose(f);
}

static void expect_corrupt(const char *bad, const prt_cpca_cache_key *k, const char *reason)
{
    prt_cpca back;
    char why[512] = "";
    CHECK(prt_cpca_cache_read(bad, k, &back, NULL, why, sizeof why) == PRT_CACHE_CORRUPT && !back.mean, "%s: corrupt", reason);
    CHECK(strstr(why, reason) != NULL, "'%s' says %s", why, reason);
}

// Damage of every kind is CORRUPT with its own reason; another builder's file is STALE; a missing file is MISSING.
static void test_corrupt(const char *path, const char *bad)
{
    prt_cpca_cache_key k = glossy_key(4, 3, 60);
    prt_cpca c, back;
    build(&k, &c);
    CHECK(prt_cpca_cache_write(path, &k, &c, 0, true) == BN_OK);
    size_t n = 0;
    uint8_t *b = read_bytes(path, &n);
    if (!b) return;
    CHECK(n == PRT_CPCA_CACHE_HEADER_BYTES + 4 * 20 * 4 + 4 * 3 * 20 * 4 + 60 * 4 + 60 * 3 * 4, "%zu bytes", n);
    const struct { size_t at; const char *reason; } flips[] = {
        {0, "bad magic"}, {8, "version"}, {40, "header checksum"}, {PRT_CPCA_CACHE_HEADER_BYTES + 5, "data checksum"}, {n - 3, "data checksum"}};
    for (size_t i = 0; i < sizeof flips / sizeof *flips; i++) {
        b[flips[i].at] ^= 0x10;
        write_bytes(bad, b, n);
        b[flips[i].at] ^= 0x10;
        expect_corrupt(bad, &k, flips[i].reason);
    }
    write_bytes(bad, b, n - 8);
    expect_corrupt(bad, &k, "truncated");
    b[n] = 0;
    write_bytes(bad, b, n + 1);
    expect_corrupt(bad, &k, "trailing");
    write_bytes(bad, b, 100);
    expect_corrupt(bad, &k, "too short");
    // Another builder's version, its header checksum made good: a sound file of another compression, stale.
    uint32_t alg = PRT_CPCA_ALGORITHM + 1, zero = 0, crc;
    memcpy(b + PRT_CPCA_CACHE_OFFSET_ALGORITHM, &alg, 4);
    memcpy(b + PRT_CPCA_CACHE_OFFSET_HEADER_CRC, &zero, 4);
    crc = crc32_bytes(0, b, PRT_CPCA_CACHE_HEADER_BYTES);
    memcpy(b + PRT_CPCA_CACHE_OFFSET_HEADER_CRC, &crc, 4);
    write_bytes(bad, b, n);
    char why[512] = "";
    CHECK(prt_cpca_cache_read(bad, &k, &back, NULL, why, sizeof why) == PRT_CACHE_STALE && strstr(why, "algorithm"), "%s", why);
    // Good checksums over bad values: a cluster index past C, a non-finite weight.
    c.cluster[7] = c.clusters;
    CHECK(prt_cpca_cache_write(bad, &k, &c, 0, true) == BN_OK);
    expect_corrupt(bad, &k, "cluster index");
    c.cluster[7] = 0;
    c.weights[5] = NAN;
    CHECK(prt_cpca_cache_write(bad, &k, &c, 0, true) == BN_OK);
    expect_corrupt(bad, &k, "non-finite weight");
    unlink(bad);
    CHECK(prt_cpca_cache_read(bad, &k, &back, NULL, why, sizeof why) == PRT_CACHE_MISSING);
    free(b);
    prt_cpca_free(&c);
}

// An SH transport of order 3 on the floor-box mesh (random around a few centres, what the compression sees of a bake).
static void sh_data(const scene *sc, prt_data *d)
{
    memset(d, 0, sizeof *d);
    prt_settings_default(&d->settings, PRT_SHADOWED);
    d->settings.max_edge_m = 0;
    CHECK(prt_mesh_build(sc, 0, 0, &d->mesh) == BN_OK);
    d->channels = 1, d->scene_hash = sc->content_hash;
    CHECK(prt_data_alloc(d) == BN_OK);
    uint32_t nv = d->mesh.vertex_count, nk = (uint32_t)prt_diffuse_floats(3, 1);
    float *x = points(nv, nk);
    memcpy(d->diffuse, x, (size_t)nv * nk * sizeof *x);
    free(x);
}


// prt_cpca_load_or_build with the log captured: its lines into lines (cap bytes), the number of lines returned.
static int through_cache(const scene *sc, const prt_data *d, int order, uint32_t clusters, uint32_t vectors, uint32_t refine, bool rebuild,
                         prt_cpca *out, prt_cpca_info *info, char *lines, size_t cap)
{
    FILE *logf = tmpfile();
    CHECK(logf != NULL);
    if (logf) log_set_output(logf);
    prt_cpca_layout lay;
    bn_result r = prt_cpca_load_or_build(sc, d, order, &(prt_cpca_desc){.clusters = clusters, .vectors = vectors, .refine = refine, .what = "test"},
                                         rebuild, out, &lay, info);
    log_set_output(NULL);
    CHECK(r == BN_OK && lay.rows == 1 && lay.terms == (uint32_t)(order * order) && lay.channels == 1);
    lines[0] = 0;
    if (!logf) return -1;
    rewind(logf);
    size_t got = fread(lines, 1, cap - 1, logf);
    fclose(logf);
    lines[got] = 0;
    int count = 0;
    for (size_t i = 0; i < got; i++) count += lines[i] == '\n';
    return count;
}

static void test_through_cache(void)
{
    scene sc;
    prt_test_floor_box(&sc);
    const char *dir = BOUNCE_TEST_TMP "/cpca_cache/prt";
    cache_dir_clear(dir, ".prtc");
    prt_data src;
    sh_data(&sc, &src);
    char lines[4096];
    prt_cpca a, b, c, direct;
    prt_cpca_info ia, ib, ic;
    CHECK(through_cache(&sc, &src, 3, 8, 3, 2, false, &a, &ia, lines, sizeof lines) == 1 && !ia.cached, "a fresh build: %s", lines);
    CHECK(strstr(lines, "no cache yet, compressing (cpca 8 x 3)") != NULL, "the miss says so: %s", lines);
    CHECK(through_cache(&sc, &src, 3, 8, 3, 2, false, &b, &ib, lines, sizeof lines) == 0 && ib.cached, "the second reads the file: %s", lines);
    CHECK(same_cpca(&a, &b), "cached compression = fresh compression, bit for bit");
    CHECK(ib.seconds == (prt_reproducible() ? 0 : ia.seconds), "the build time stored (%g, %g)", ib.seconds, ia.seconds);
    prt_cpca_layout lay;
    float *x = prt_cpca_vectors(&src, 3, &lay);
    CHECK(prt_cpca_build(x, src.mesh.vertex_count, prt_cpca_dim(&lay), &(prt_cpca_desc){.clusters = 8, .vectors = 3, .refine = 2, .what = "t"},
                         &direct) == BN_OK);
    free(x);
    CHECK(same_cpca(&direct, &b), "= prt_cpca_build");
    prt_cpca_free(&direct), prt_cpca_free(&b);
    // C, n', rounds, order each miss (a file of their own); the rays (the bake's settings key) too.
    const struct { int order; uint32_t c, n, refine, rays; } changes[] = {{3, 9, 3, 2, 0}, {3, 8, 2, 2, 0}, {3, 8, 3, 1, 0}, {2, 8, 3, 2, 0}, {3, 8, 3, 2, 256}};
    for (size_t i = 0; i < sizeof changes / sizeof *changes; i++) {
        prt_data d = src;
        if (changes[i].rays) d.settings.rays = changes[i].rays;
        int n = through_cache(&sc, &d, changes[i].order, changes[i].c, changes[i].n, changes[i].refine, false, &c, &ic, lines, sizeof lines);
        CHECK(n == 1 && !ic.cached && strstr(lines, "no cache yet"), "change %zu misses: %s", i, lines);
        prt_cpca_free(&c);
    }
    // --rebake: built again, the same compression.
    CHECK(through_cache(&sc, &src, 3, 8, 3, 2, true, &c, &ic, lines, sizeof lines) == 1 && !ic.cached && strstr(lines, "rebake asked"), "%s", lines);
    CHECK(same_cpca(&a, &c), "rebuild = build");
    prt_cpca_free(&c);
    // A damaged file: one line, corrupt and why, the same compression, the file replaced (the next call reads it).
    char path[1024];
    prt_cpca_cache_key k = {.clusters = 8, .vectors = 3, .refine = 2, .layout = {1, 9, 1}, .order = 3, .transport = src.settings.transport,
                            .scene_hash = sc.content_hash, .source_key = prt_settings_key(&src.settings)};
    CHECK(prt_cpca_cache_default_path(&sc, &k, path, sizeof path));
    size_t n = 0;
    uint8_t *bytes = read_bytes(path, &n);
    if (bytes) {
        bytes[n - 5] ^= 0x40;
        write_bytes(path, bytes, n);
        free(bytes);
    }
    CHECK(through_cache(&sc, &src, 3, 8, 3, 2, false, &c, &ic, lines, sizeof lines) == 1 && !ic.cached, "%s", lines);
    CHECK(strstr(lines, "is corrupt (data checksum mismatch): recompressing (cpca 8 x 3)") != NULL, "the line says corrupt: %s", lines);
    CHECK(same_cpca(&a, &c), "the rebuilt compression = the first");
    prt_cpca_free(&c);
    CHECK(through_cache(&sc, &src, 3, 8, 3, 2, false, &c, &ic, lines, sizeof lines) == 0 && ic.cached, "the file was replaced: %s", lines);
    prt_cpca_free(&c);
    // Another transport under the same settings (a rebake that came out different): the same file name, stale.
    src.diffuse[4] += 1e-3f;
    CHECK(through_cache(&sc, &src, 3, 8, 3, 2, false, &c, &ic, lines, sizeof lines) == 1 && !ic.cached, "%s", lines);
    CHECK(strstr(lines, "is stale (made for another transport or compression (input_hash") != NULL, "the line says stale: %s", lines);
    prt_cpca_free(&c), prt_cpca_free(&a);
    prt_data_free(&src);
    scene_free(&sc);
}

int main(void)
{
    mkdir(BOUNCE_TEST_TMP, 0755);
    setenv("BOUNCE_CACHE_DIR", BOUNCE_TEST_TMP "/cpca_cache", 1);
    const char *path = BOUNCE_TEST_TMP "/cpca.prtc", *bad = BOUNCE_TEST_TMP "/cpca_bad.prtc";
    test_keys(path, glossy_key(6, 3, 80));
    test_keys(path, glossy_key(5, 0, 40)); // n' = 0: pure VQ, no basis and no weights stored
    prt_cpca_cache_key rgb = glossy_key(3, 7, 30);
    rgb.layout = (prt_cpca_layout){1, 4, 3}, rgb.transport = PRT_INTERREFLECTED; // D = 12
    test_keys(path, rgb);
    test_corrupt(path, bad);
    test_through_cache();
    return check_report();
}
