// The ZH, SG and PC transport cache (prt/prt_basis_cache.h), on the CPU: rows come back to the bit; every key field
// that changes the rows makes a file stale (and names itself); a damaged file is corrupt, never read; the ZH fit
// through the cache (prt_zh_load_or_fit) gives the same expansion to the bit from the file as from a fresh fit, and
// refits when its input changes. The GPU side (render and its bakes through the cache) is tests/cli_prt_basis_cache.sh.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "support/cache_dir.h"
#include "core/log.h"
#include "prt/prt_basis_cache.h"
#include "prt/prt_dense.h"
#include "test_prt_common.h"

static uint64_t rng = 0x243F6A8885A308D3ull;
static double uniform(void)
{
    rng ^= rng << 13, rng ^= rng >> 7, rng ^= rng << 17;
    return (double)(rng >> 11) * 0x1.0p-53;
}

static prt_basis_cache_key dense_key(void)
{
    return (prt_basis_cache_key){.kind = BASIS_SG, .terms = 12, .channels = 1, .cube_size = 8, .sharpness = 12 * 0.5 * 0.6931471805599453,
                                 .transport = PRT_SHADOWED, .scene_hash = 0x1111, .source_key = 0x2222, .mesh_hash = 0x3333,
                                 .vertex_count = 37};
}

static size_t rows_bytes(const prt_basis_cache_key *k)
{
    return (size_t)k->vertex_count * prt_basis_cache_row_values(k) * (k->kind == BASIS_ZH ? 8 : 4);
}

static void *random_rows(const prt_basis_cache_key *k)
{
    size_t n = (size_t)k->vertex_count * prt_basis_cache_row_values(k);
    void *p = malloc(rows_bytes(k));
    for (size_t i = 0; i < n; i++) {
        double x = 2 * uniform() - 1;
        if (k->kind == BASIS_ZH) ((double *)p)[i] = x;
        else ((float *)p)[i] = (float)x;
    }
    return p;
}

// A round trip gives the rows to the bit; each field changed in the wanted key is stale, its reason naming it.
static void test_keys(const char *path, prt_basis_cache_key k)
{
    void *rows = random_rows(&k), *back = NULL;
    CHECK(prt_basis_cache_write(path, &k, rows, 1.5, 0.25, true) == BN_OK);
    char why[512] = "";
    double make_s = 0, err = 0;
    prt_cache_status st = prt_basis_cache_read(path, &k, &back, &make_s, &err, why, sizeof why);
    CHECK(st == PRT_CACHE_OK, "%s: %s", basis_kind_name(k.kind), why);
    CHECK(back && !memcmp(back, rows, rows_bytes(&k)), "%s rows back to the bit", basis_kind_name(k.kind));
    CHECK(make_s == 1.5 && err == 0.25);
    free(back);
    static const char *const names[] = {"scene_hash", "kind", "transport", "terms", "order", "channels", "cube_size",
                                        "sharpness", "source_key", "vertex_count", "mesh_hash", "input_hash"};
    for (int f = 0; f < 12; f++) {
        prt_basis_cache_key w = k;
        switch (f) {
        case 0: w.scene_hash ^= 1; break;
        case 1: w.kind = k.kind == BASIS_SG ? BASIS_PC : BASIS_SG; break;
        case 2: w.transport = PRT_UNSHADOWED; break;
        case 3: w.terms += k.kind == BASIS_PC ? 18 : 1; break;
        case 4: w.order = k.order + 1; break;
        case 5: w.channels = 4 - k.channels; break;     // 1 <-> 3
        case 6: w.cube_size = 2 * k.cube_size + 8; break;
        case 7: w.sharpness = k.sharpness * (1 + 1e-15) + 1e-300; break;
        case 8: w.source_key ^= 1; break;
        case 9: w.vertex_count += 1; break;
        case 10: w.mesh_hash ^= 1; break;
        case 11: w.input_hash ^= 1; break;
        }
        if (k.kind == BASIS_ZH && f == 1) w.kind = BASIS_SG;
        back = NULL;
        st = prt_basis_cache_read(path, &w, &back, NULL, NULL, why, sizeof why);
        CHECK(st == PRT_CACHE_STALE && !back, "%s: %s changed: status %d", basis_kind_name(k.kind), names[f], (int)st);
        CHECK(strstr(why, names[f]) != NULL, "%s: the reason '%s' names %s", basis_kind_name(k.kind), why, names[f]);
        free(back);
    }
    free(rows);
}

static void write_bytes(const char *path, const uint8_t *b, size_t n)
{
    FILE *f = fopen(path, "wb");
    CHECK(f && fwrite(b, 1, n, f) == n);
    if (f) fclose(f);
}

// Damage of every kind is CORRUPT with its own reason; a missing file is MISSING; nothing is returned.
static void test_corrupt(const char *path, const char *bad)
{
    prt_basis_cache_key k = dense_key();
    void *rows = random_rows(&k);
    CHECK(prt_basis_cache_write(path, &k, rows, 0, 0, true) == BN_OK);
    FILE *f = fopen(path, "rb");
    size_t n = PRT_BASIS_CACHE_HEADER_BYTES + ((rows_bytes(&k) + 7) & ~(size_t)7);
    uint8_t *b = malloc(n + 8);
    CHECK(f && fread(b, 1, n + 8, f) == n);
    if (f) fclose(f);
    const struct { size_t at; int delta; const char *reason; } flips[] = {
        {0, 1, "bad magic"}, {8, 1, "version"}, {40, 1, "header checksum"}, {PRT_BASIS_CACHE_HEADER_BYTES + 5, 1, "data checksum"}};
    char why[512];
    void *back;
    for (size_t i = 0; i < sizeof flips / sizeof *flips; i++) {
        b[flips[i].at] += flips[i].delta;
        write_bytes(bad, b, n);
        b[flips[i].at] -= flips[i].delta;
        back = NULL;
        CHECK(prt_basis_cache_read(bad, &k, &back, NULL, NULL, why, sizeof why) == PRT_CACHE_CORRUPT && !back);
        CHECK(strstr(why, flips[i].reason) != NULL, "'%s' says %s", why, flips[i].reason);
    }
    write_bytes(bad, b, n - 8);
    CHECK(prt_basis_cache_read(bad, &k, &back, NULL, NULL, why, sizeof why) == PRT_CACHE_CORRUPT && strstr(why, "truncated"), "%s", why);
    b[n] = 0;
    write_bytes(bad, b, n + 1);
    CHECK(prt_basis_cache_read(bad, &k, &back, NULL, NULL, why, sizeof why) == PRT_CACHE_CORRUPT && strstr(why, "trailing"), "%s", why);
    write_bytes(bad, b, 100);
    CHECK(prt_basis_cache_read(bad, &k, &back, NULL, NULL, why, sizeof why) == PRT_CACHE_CORRUPT && strstr(why, "too short"), "%s", why);
    ((float *)rows)[7] = NAN; // a good file of a non-finite row: refused too
    CHECK(prt_basis_cache_write(bad, &k, rows, 0, 0, true) == BN_OK);
    CHECK(prt_basis_cache_read(bad, &k, &back, NULL, NULL, why, sizeof why) == PRT_CACHE_CORRUPT && strstr(why, "non-finite"), "%s", why);
    unlink(bad);
    CHECK(prt_basis_cache_read(bad, &k, &back, NULL, NULL, why, sizeof why) == PRT_CACHE_MISSING);
    free(b), free(rows);
}

// An SH transport of order 3 on the floor-box mesh (random, what the fit sees of a bake), deep-copied on demand.
static void sh_data(const scene *sc, prt_data *d)
{
    memset(d, 0, sizeof *d);
    prt_settings_default(&d->settings, PRT_SHADOWED);
    d->settings.max_edge_m = 0;
    CHECK(prt_mesh_build(sc, 0, 0, &d->mesh) == BN_OK);
    d->channels = 1, d->scene_hash = sc->content_hash;
    CHECK(prt_data_alloc(d) == BN_OK);
    for (size_t i = 0; i < prt_diffuse_floats(3, 1) * d->mesh.vertex_count; i++) d->diffuse[i] = (float)(uniform() - 0.3);
}

static void copy_data(const prt_data *a, prt_data *b)
{
    *b = *a;
    CHECK(prt_mesh_copy(&a->mesh, &b->mesh) == BN_OK);
    size_t n = prt_diffuse_floats(a->settings.order, a->channels) * a->mesh.vertex_count * sizeof(float);
    b->diffuse = malloc(n), b->glossy = NULL;
    memcpy(b->diffuse, a->diffuse, n);
}


// The fit through the cache: fresh, then from the file to the bit; a changed input, lobe count or bake setting misses.
static void test_zh(void)
{
    scene sc;
    prt_test_floor_box(&sc);
    cache_dir_clear(BOUNCE_TEST_TMP "/basis_cache/prt", ".prtb");
    prt_data src, a, b, c;
    sh_data(&sc, &src);
    size_t n = prt_diffuse_floats(3, 1) * src.mesh.vertex_count * sizeof(float);
    prt_zh_fit_info fa, fb, fc;
    copy_data(&src, &a);
    CHECK(prt_zh_load_or_fit(&sc, &a, 2, false, &fa) == BN_OK && !fa.cached, "a fresh fit");
    copy_data(&src, &b);
    CHECK(prt_zh_load_or_fit(&sc, &b, 2, false, &fb) == BN_OK && fb.cached, "the second reads the file");
    CHECK(!memcmp(a.diffuse, b.diffuse, n), "cached expansion = fresh expansion, bit for bit");
    CHECK(fa.rel_error == fb.rel_error && fa.rel_error > 0 && fa.rel_error < 1, "fit error %g stored", fa.rel_error);
    prt_data direct;
    copy_data(&src, &direct);
    double e, s;
    CHECK(prt_zh_fit_transport(&direct, 2, &e, &s) == BN_OK && !memcmp(direct.diffuse, a.diffuse, n), "= prt_zh_fit_transport");
    prt_data_free(&direct);
    for (int change = 0; change < 4; change++) { // the input, the lobes, the rays, the seed
        copy_data(&src, &c);
        uint32_t lobes = change == 1 ? 3 : 2;
        if (change == 0) c.diffuse[5] += 1e-3f;
        if (change == 2) c.settings.rays = 256;
        if (change == 3) c.settings.seed = 7;
        CHECK(prt_zh_load_or_fit(&sc, &c, lobes, false, &fc) == BN_OK && !fc.cached, "change %d misses", change);
        prt_data_free(&c);
    }
    copy_data(&src, &c);
    CHECK(prt_zh_load_or_fit(&sc, &c, 2, true, &fc) == BN_OK && !fc.cached && !memcmp(c.diffuse, a.diffuse, n), "refit = fit");
    prt_data_free(&c), prt_data_free(&b), prt_data_free(&a), prt_data_free(&src);
    scene_free(&sc);
}

int main(void)
{
    mkdir(BOUNCE_TEST_TMP, 0755);
    setenv("BOUNCE_CACHE_DIR", BOUNCE_TEST_TMP "/basis_cache", 1);
    const char *path = BOUNCE_TEST_TMP "/basis.prtb", *bad = BOUNCE_TEST_TMP "/basis_bad.prtb";
    test_keys(path, dense_key());
    prt_basis_cache_key pc = dense_key();
    pc.kind = BASIS_PC, pc.terms = 24, pc.sharpness = 0;
    test_keys(path, pc);
    prt_basis_cache_key zh = {.kind = BASIS_ZH, .terms = 3, .order = 3, .channels = 3, .transport = PRT_INTERREFLECTED,
                              .scene_hash = 9, .source_key = 8, .mesh_hash = 7, .input_hash = 6, .vertex_count = 11};
    test_keys(path, zh);
    test_corrupt(path, bad);
    test_zh();
    return check_report();
}
