// PRT, CPU side (src/prt): settings, stratified directions, bake-mesh subdivision, the cache file (round trips and
// every kind of damage), the CPU twin of the bake against closed forms and an independent Monte Carlo reference.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "core/hash.h"
#include "core/util.h"
#include "image/image.h"
#include "test_prt_common.h"

#ifndef BOUNCE_TEST_TMP
#define BOUNCE_TEST_TMP "/tmp"
#endif

static double tri_area(const float *p, const uint32_t *t)
{
    vec3 a = v3_load(p + 3 * t[0]), b = v3_load(p + 3 * t[1]), c = v3_load(p + 3 * t[2]);
    return 0.5 * v3_len(v3_cross(v3_sub(b, a), v3_sub(c, a)));
}
static double mesh_area(const float *p, const uint32_t *idx, uint32_t n)
{
    double s = 0;
    for (uint32_t t = 0; t < n / 3; t++) s += tri_area(p, idx + 3 * t);
    return s;
}

static int cmp_u64(const void *x, const void *y)
{
    uint64_t a = *(const uint64_t *)x, b = *(const uint64_t *)y;
    return a < b ? -1 : a > b;
}

// Edges used once (boundary) and more than twice (non-manifold) by vertex pair; total boundary length.
static void edge_census(const uint32_t *idx, uint32_t n, const float *pos, uint32_t *boundary, uint32_t *over, double *blen)
{
    uint32_t ne = n;
    uint64_t *keys = malloc(ne * sizeof *keys);
    for (uint32_t t = 0; t < n / 3; t++)
        for (int e = 0; e < 3; e++) {
            uint32_t a = idx[3 * t + e], b = idx[3 * t + (e + 1) % 3];
            keys[3 * t + e] = a < b ? ((uint64_t)a << 32) | b : ((uint64_t)b << 32) | a;
        }
    qsort(keys, ne, sizeof *keys, cmp_u64);
    *boundary = *over = 0;
    *blen = 0;
    for (uint32_t i = 0; i < ne;) {
        uint32_t j = i;
        while (j < ne && keys[j] == keys[i]) j++;
        if (j - i == 1) {
            (*boundary)++;
            uint32_t a = (uint32_t)(keys[i] >> 32), b = (uint32_t)keys[i];
            *blen += v3_len(v3_sub(v3_load(pos + 3 * a), v3_load(pos + 3 * b)));
        }
        if (j - i > 2) (*over)++;
        i = j;
    }
    free(keys);
}

static void check_mesh_invariants(const prt_mesh *m, const scene *s, const char *what)
{
    uint32_t next_i = 0, next_v = 0, bad_idx = 0, bad_n = 0;
    for (uint32_t i = 0; i < m->surface_count; i++) {
        const scene_surface *sf = &m->surfaces[i];
        CHECK(sf->first_index == next_i && sf->first_vertex == next_v, "%s: surface %u ranges", what, i);
        CHECK(sf->material == s->surfaces[i].material, "%s: surface %u material", what, i);
        for (uint32_t k = sf->first_index; k < sf->first_index + sf->index_count; k++)
            bad_idx += m->indices[k] < sf->first_vertex || m->indices[k] >= sf->first_vertex + sf->vertex_count;
        next_i += sf->index_count, next_v += sf->vertex_count;
    }
    CHECK(next_i == m->index_count && next_v == m->vertex_count, "%s: surfaces cover the mesh", what);
    CHECK(bad_idx == 0, "%s: %u indices outside their surface", what, bad_idx);
    for (uint32_t v = 0; v < m->vertex_count; v++) bad_n += fabs(v3_len(v3_load(m->normals + 3 * v)) - 1) > 1e-5;
    CHECK(bad_n == 0, "%s: %u normals not unit", what, bad_n);
}

static void test_settings(void)
{
    prt_settings s;
    for (int t = 0; t < PRT_TRANSPORT_COUNT; t++) {
        prt_settings_default(&s, (prt_transport)t);
        CHECK(prt_settings_check(&s, "test") == BN_OK, "default %s", prt_transport_name((prt_transport)t));
        prt_transport back;
        CHECK(prt_transport_parse(prt_transport_name((prt_transport)t), &back) && back == (prt_transport)t);
    }
    int errors = log_error_count();
    prt_settings_default(&s, PRT_GLOSSY);
    s.order = 6;
    CHECK(prt_settings_check(&s, "test") == BN_EINPUT);
    prt_settings_default(&s, PRT_SHADOWED);
    s.bounces = 1;
    CHECK(prt_settings_check(&s, "test") == BN_EINPUT);
    prt_settings_default(&s, PRT_INTERREFLECTED);
    s.bounces = 0;
    CHECK(prt_settings_check(&s, "test") == BN_EINPUT);
    s.bounces = 2, s.rays = 0;
    CHECK(prt_settings_check(&s, "test") == BN_EINPUT);
    CHECK(log_error_count() == errors + 4, "one error line per refusal");
    // The key ignores the order (caches of a higher order serve lower ones) and nothing else.
    prt_settings a, b;
    prt_settings_default(&a, PRT_SHADOWED);
    b = a, b.order = 7;
    CHECK(prt_settings_key(&a) == prt_settings_key(&b));
    b = a, b.rays = 256;
    CHECK(prt_settings_key(&a) != prt_settings_key(&b));
    b = a, b.seed = 2;
    CHECK(prt_settings_key(&a) != prt_settings_key(&b));
    b = a, b.encoding = PRT_ENCODING_F16;
    CHECK(prt_settings_key(&a) != prt_settings_key(&b));
    uint32_t sx, sy;
    prt_strata(1024, &sx, &sy);
    CHECK(sx == 32 && sy == 32);
    prt_strata(96, &sx, &sy);
    CHECK(sx == 8 && sy == 12);
    prt_strata(97, &sx, &sy);
    CHECK(sx == 1 && sy == 97);
}

// Directions: unit, in the hemisphere, one per stratum (the concentric map is a bijection of cells), and the
// stratified estimator of the unshadowed transport against the closed form, well below the iid standard error.
static void test_directions(void)
{
    uint32_t sx, sy, bad = 0;
    prt_strata(256, &sx, &sy);
    vec3 n = v3_norm(v3(0.3f, -0.5f, 0.8f));
    for (uint32_t s = 0; s < 256; s++) {
        vec3 w = prt_direction(7, 42, s, sx, sy, n);
        bad += fabsf(v3_len(w) - 1) > 1e-5f || v3_dot(w, n) < -1e-6f;
    }
    CHECK(bad == 0, "%u directions not unit or below the surface", bad);
    // Equal seeds give equal directions; different vertices, different ones.
    vec3 a = prt_direction(1, 3, 5, sx, sy, n), b = prt_direction(1, 3, 5, sx, sy, n), c = prt_direction(1, 4, 5, sx, sy, n);
    CHECK(a.x == b.x && a.y == b.y && a.z == b.z);
    CHECK(a.x != c.x || a.y != c.y);

    // Unshadowed: T_k = (1/S) sum Y_k(w_s) against A_l/pi Y_k(n). A mesh is only needed for the normals.
    scene_builder bd;
    scene_builder_init(&bd, "sphere");
    scene_material mt = scene_material_diffuse("m", 0.5f, 0.5f, 0.5f);
    scene_builder_add_uv_sphere(&bd, "ball", scene_builder_add_material(&bd, &mt), m4_identity(), 1, 16, 8);
    scene sc;
    scene_builder_finish(&bd, &sc);
    prt_mesh m;
    CHECK(prt_mesh_build(&sc, 0, 0, &m) == BN_OK);
    prt_settings st;
    prt_settings_default(&st, PRT_UNSHADOWED);
    st.order = 8, st.rays = 1024;
    double worst = 0, sum2 = 0, iid2 = 0;
    int count = 0;
    for (uint32_t v = 0; v < m.vertex_count; v += 7) {
        float t[64];
        double ref[64], nn[3] = {m.normals[3 * v], m.normals[3 * v + 1], m.normals[3 * v + 2]};
        prt_cpu_bake_vertex(&m, NULL, &st, PRT_TRACE_NONE, false, 1, NULL, v, t, NULL);
        prt_unshadowed_analytic(8, nn, ref);
        for (int k = 0; k < 64; k++) {
            double e = t[k] - ref[k];
            worst = fmax(worst, fabs(e));
            sum2 += e * e;
            // iid variance of Y_k under cos/pi sampling: E[Y^2] - T^2 <= (2l+1)/(4pi) (addition theorem bound)
            int l = (int)floor(sqrt(k));
            iid2 += (2 * l + 1) / (4 * M_PI) / 1024;
            count++;
        }
    }
    double rms = sqrt(sum2 / count), iid = sqrt(iid2 / count);
    printf("unshadowed, order 8, 1024 stratified rays: max error %.3g, rms %.3g (iid bound %.3g)\n", worst, rms, iid);
    CHECK(worst < 6e-3, "unshadowed max error %g", worst);
    CHECK(rms < 0.2 * iid, "stratification: rms %g vs iid %g", rms, iid);
    prt_mesh_free(&m);
    scene_free(&sc);
}

static void test_subdivision(void)
{
    // One 2 x 2 m quad (2 triangles) to 0.3 m edges.
    scene_builder bd;
    scene_builder_init(&bd, "quad");
    scene_material mt = scene_material_diffuse("m", 0.5f, 0.5f, 0.5f);
    int mat = scene_builder_add_material(&bd, &mt);
    scene_builder_add_quad(&bd, "q", mat, v3(-1, 0, 1), v3(2, 0, 0), v3(0, 0, -2), 1, 1);
    scene_builder_add_box(&bd, "box", mat, m4_translate(v3(0, 0.5f, 0)), v3(0.6f, 1, 0.6f));
    scene sc;
    scene_builder_finish(&bd, &sc);
    prt_mesh m;
    CHECK(prt_mesh_build(&sc, 0.3f, 0, &m) == BN_OK);
    check_mesh_invariants(&m, &sc, "quad+box 0.3");
    CHECK(prt_mesh_max_edge(&m) <= 0.3 + 1e-6, "max edge %g", prt_mesh_max_edge(&m));
    CHECK_REL(mesh_area(m.positions, m.indices, m.index_count), mesh_area(sc.positions, sc.indices, sc.index_count), 1e-6, 0);
    uint32_t nb0, no0, nb, no;
    double bl0, bl;
    edge_census(sc.indices, sc.index_count, sc.positions, &nb0, &no0, &bl0);
    edge_census(m.indices, m.index_count, m.positions, &nb, &no, &bl);
    CHECK(no == 0, "%u non-manifold edges", no);
    CHECK_REL(bl, bl0, 1e-6, 0); // boundary edges only ever split: no T-junction opens the mesh
    printf("subdivision: %u -> %u vertices, %u -> %u triangles in %u passes, max edge %.3f m\n", sc.vertex_count, m.vertex_count,
           sc.index_count / 3, m.index_count / 3, m.passes, prt_mesh_max_edge(&m));
    // Attributes: on the planar quad, texcoords stay the linear function of the position they were.
    double worst_uv = 0;
    const scene_surface *q = &m.surfaces[0];
    for (uint32_t v = q->first_vertex; v < q->first_vertex + q->vertex_count; v++) {
        double s = (m.positions[3 * v] + 1) / 2, t = (1 - m.positions[3 * v + 2]) / 2;
        worst_uv = fmax(worst_uv, fmax(fabs(m.texcoords[2 * v] - s), fabs(m.texcoords[2 * v + 1] - (1 - t))));
        CHECK(m.normals[3 * v + 1] > 0.99999f);
    }
    CHECK(worst_uv < 1e-6, "texcoords %g", worst_uv);
    prt_mesh_free(&m);

    // A budget: never exceeded, the longest edges go first.
    uint32_t budget = sc.vertex_count + 40;
    CHECK(prt_mesh_build(&sc, 0.05f, budget, &m) == BN_OK);
    CHECK(m.vertex_count <= budget && m.vertex_count > sc.vertex_count, "%u vertices for a budget of %u", m.vertex_count, budget);
    check_mesh_invariants(&m, &sc, "budget");
    edge_census(m.indices, m.index_count, m.positions, &nb, &no, &bl);
    CHECK_REL(bl, bl0, 1e-6, 0);
    prt_mesh_free(&m);
    // Budget only (no edge target): splits the longest edges up to the budget (stopping before a group of equal
    // lengths that would not fit), so the longest edge shrinks.
    CHECK(prt_mesh_build(&sc, 0, 500, &m) == BN_OK);
    CHECK(m.vertex_count <= 500 && m.vertex_count > 200, "%u vertices", m.vertex_count);
    CHECK(prt_mesh_max_edge(&m) <= 0.5 * 2 * sqrt(2) + 1e-6, "longest edge %g", prt_mesh_max_edge(&m));
    prt_mesh_free(&m);
    // Neither: the scene itself.
    CHECK(prt_mesh_build(&sc, 0, 0, &m) == BN_OK);
    CHECK(m.vertex_count == sc.vertex_count && m.index_count == sc.index_count && m.passes == 0);
    CHECK(!memcmp(m.positions, sc.positions, sc.vertex_count * 12) && !memcmp(m.indices, sc.indices, sc.index_count * 4));
    prt_mesh_free(&m);
    int errors = log_error_count();
    CHECK(prt_mesh_build(&sc, 0.1f, 3, &m) == BN_EINPUT && log_error_count() == errors + 1);
    scene_free(&sc);

    // The Cornell box at the automatic edge length.
    CHECK(scene_builtin("cornell", &sc) == BN_OK);
    prt_settings st;
    prt_settings_default(&st, PRT_SHADOWED);
    float e = prt_settings_edge_m(&st, &sc);
    CHECK(prt_mesh_build(&sc, e, 0, &m) == BN_OK);
    check_mesh_invariants(&m, &sc, "cornell");
    CHECK(prt_mesh_max_edge(&m) <= e * (1 + 1e-6), "cornell max edge %g > %g", prt_mesh_max_edge(&m), e);
    CHECK_REL(mesh_area(m.positions, m.indices, m.index_count), mesh_area(sc.positions, sc.indices, sc.index_count), 1e-5, 0);
    printf("cornell at auto edge %.3f m: %u -> %u vertices (%u passes)\n", e, sc.vertex_count, m.vertex_count, m.passes);
    prt_mesh_free(&m);
    scene_free(&sc);
}

static size_t file_size(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) return 0;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fclose(f);
    return (size_t)n;
}
static uint8_t *slurp(const char *path, size_t *size)
{
    *size = file_size(path);
    uint8_t *b = malloc(*size ? *size : 1);
    FILE *f = fopen(path, "rb");
    if (!f || fread(b, 1, *size, f) != *size) *size = 0;
    if (f) fclose(f);
    return b;
}
static void spit(const char *path, const uint8_t *b, size_t n)
{
    FILE *f = fopen(path, "wb");
    fwrite(b, 1, n, f);
    fclose(f);
}

static void test_cache(void)
{
    scene sc;
    prt_test_sphere_on_plane(&sc, 0.6f);
    prt_settings st;
    prt_settings_default(&st, PRT_SHADOWED);
    st.order = 4, st.rays = 64, st.max_edge_m = 0;
    prt_data d = {0};
    CHECK(prt_mesh_build(&sc, 0, 0, &d.mesh) == BN_OK);
    d.scene_hash = sc.content_hash;
    CHECK(prt_cpu_bake(&d.mesh, &st, &d) == BN_OK);
    char path[512], path16[512], damaged[512];
    snprintf(path, sizeof path, "%s/test_prt_cache.prt", BOUNCE_TEST_TMP);
    snprintf(path16, sizeof path16, "%s/test_prt_cache16.prt", BOUNCE_TEST_TMP);
    snprintf(damaged, sizeof damaged, "%s/test_prt_damaged.prt", BOUNCE_TEST_TMP);
    unlink(path), unlink(path16);
    CHECK(prt_cache_write(path, &d, false) == BN_OK);
    size_t per_vertex = prt_data_bytes_per_vertex(&st);
    CHECK(per_vertex == 16 * 4);
    printf("cache: %zu bytes for %u vertices (%zu bytes of transport per vertex)\n", file_size(path), d.mesh.vertex_count, per_vertex);
    // Refuses to overwrite unless asked; one error line.
    int errors = log_error_count();
    CHECK(prt_cache_write(path, &d, false) == BN_EINPUT && log_error_count() == errors + 1);
    CHECK(prt_cache_write(path, &d, true) == BN_OK);

    // Round trip: bit-exact in f32.
    prt_data r;
    char why[256];
    CHECK(prt_cache_read(path, &sc, &st, &r, why, sizeof why) == PRT_CACHE_OK, "%s", why);
    size_t nd = (size_t)d.mesh.vertex_count * 16;
    CHECK(r.mesh.vertex_count == d.mesh.vertex_count && r.mesh.index_count == d.mesh.index_count);
    CHECK(!memcmp(r.diffuse, d.diffuse, nd * 4) && !memcmp(r.mesh.positions, d.mesh.positions, d.mesh.vertex_count * 12) &&
          !memcmp(r.mesh.indices, d.mesh.indices, d.mesh.index_count * 4) &&
          !memcmp(r.mesh.albedo_exponent, d.mesh.albedo_exponent, d.mesh.vertex_count * 16));
    prt_data_free(&r);
    // A lower order is served by truncation: exactly the first coefficients.
    prt_settings lower = st;
    lower.order = 2;
    CHECK(prt_cache_read(path, &sc, &lower, &r, why, sizeof why) == PRT_CACHE_OK, "%s", why);
    int same = 1;
    for (uint32_t v = 0; v < d.mesh.vertex_count; v++)
        for (int k = 0; k < 4; k++) same &= r.diffuse[v * 4 + k] == d.diffuse[v * 16 + k];
    CHECK(same && r.settings.order == 2);
    prt_data_free(&r);
    prt_settings higher = st;
    higher.order = 5;
    CHECK(prt_cache_read(path, &sc, &higher, &r, why, sizeof why) == PRT_CACHE_STALE);
    CHECK(strstr(why, "order") != NULL, "%s", why);
    prt_settings other = st;
    other.rays = 128;
    CHECK(prt_cache_read(path, &sc, &other, &r, why, sizeof why) == PRT_CACHE_STALE);
    // Another scene (one material changed).
    scene sc2;
    prt_test_sphere_on_plane(&sc2, 0.61f);
    CHECK(sc2.content_hash != sc.content_hash);
    CHECK(prt_cache_read(path, &sc2, &st, &r, why, sizeof why) == PRT_CACHE_STALE);
    CHECK(strstr(why, "another scene") != NULL, "%s", why);
    scene_free(&sc2);
    char missing[600];
    snprintf(missing, sizeof missing, "%s/no-such-cache.prt", BOUNCE_TEST_TMP);
    CHECK(prt_cache_read(missing, &sc, &st, &r, why, sizeof why) == PRT_CACHE_MISSING);

    // Damage: every truncation length class, single-bit flips anywhere, wrong version, bad content with good CRCs.
    size_t size;
    uint8_t *bytes = slurp(path, &size);
    CHECK(prt_cache_validate(bytes, size, why, sizeof why) == PRT_CACHE_OK, "%s", why);
    size_t cuts[] = {0, 1, 8, 255, 256, 257, size / 3, size / 2, size - 8, size - 1};
    int truncated_ok = 0;
    for (size_t i = 0; i < sizeof cuts / sizeof *cuts; i++) {
        spit(damaged, bytes, cuts[i]);
        truncated_ok += prt_cache_read(damaged, &sc, &st, &r, why, sizeof why) == PRT_CACHE_CORRUPT;
    }
    CHECK(truncated_ok == (int)(sizeof cuts / sizeof *cuts), "%d truncations detected", truncated_ok);
    for (size_t n = 0; n < size; n += 97) // every truncation length, in steps
        truncated_ok += prt_cache_validate(bytes, n, why, sizeof why) == PRT_CACHE_CORRUPT;
    uint8_t *copy = malloc(size + 16);
    int flips = 0, caught = 0;
    for (int i = 0; i < 400; i++) {
        memcpy(copy, bytes, size);
        size_t at = i < 256 ? (size_t)i : (size_t)(prt_test_rand() * size);
        copy[at] ^= (uint8_t)(1u << (int)(prt_test_rand() * 8));
        flips++;
        caught += prt_cache_validate(copy, size, why, sizeof why) == PRT_CACHE_CORRUPT;
    }
    CHECK(caught == flips, "%d of %d bit flips caught", caught, flips);
    memcpy(copy, bytes, size);
    memset(copy + size, 0, 16);
    CHECK(prt_cache_validate(copy, size + 16, why, sizeof why) == PRT_CACHE_CORRUPT && strstr(why, "trailing"), "%s", why);
    // Version: a header that is otherwise self-consistent.
    memcpy(copy, bytes, size);
    uint32_t version = PRT_CACHE_VERSION + 1, zero = 0;
    memcpy(copy + PRT_CACHE_OFFSET_VERSION, &version, 4);
    memcpy(copy + PRT_CACHE_OFFSET_HEADER_CRC, &zero, 4);
    uint32_t crc = crc32_bytes(0, copy, 256);
    memcpy(copy + PRT_CACHE_OFFSET_HEADER_CRC, &crc, 4);
    spit(damaged, copy, size);
    CHECK(prt_cache_read(damaged, &sc, &st, &r, why, sizeof why) == PRT_CACHE_CORRUPT && strstr(why, "version"), "%s", why);
    // An index out of range behind valid checksums: the content checks catch it.
    memcpy(copy, bytes, size);
    uint32_t nv = d.mesh.vertex_count, big = nv + 5;
    size_t idx_at = 256 + ((size_t)nv * 12 + 7) / 8 * 8 * 2 + ((size_t)nv * 8 + 7) / 8 * 8 + ((size_t)nv * 16 + 7) / 8 * 8;
    memcpy(copy + idx_at + 4 * 10, &big, 4);
    uint32_t data_crc = crc32_bytes(0, copy + 256, size - 256);
    memcpy(copy + PRT_CACHE_OFFSET_DATA_CRC, &data_crc, 4);
    memcpy(copy + PRT_CACHE_OFFSET_HEADER_CRC, &zero, 4);
    crc = crc32_bytes(0, copy, 256);
    memcpy(copy + PRT_CACHE_OFFSET_HEADER_CRC, &crc, 4);
    CHECK(prt_cache_validate(copy, size, why, sizeof why) == PRT_CACHE_CORRUPT && strstr(why, "index"), "%s", why);
    // Not a cache at all.
    char text[300];
    memset(text, 'x', sizeof text);
    memcpy(text, "hello, this is not a cache", 26);
    CHECK(prt_cache_validate((const uint8_t *)text, sizeof text, why, sizeof why) == PRT_CACHE_CORRUPT && strstr(why, "magic"), "%s", why);
    free(copy);
    free(bytes);

    // Compact encoding: halves, error within binary16 rounding (relative 2^-11, absolute 2^-25 near zero).
    d.settings.encoding = PRT_ENCODING_F16;
    CHECK(prt_cache_write(path16, &d, false) == BN_OK);
    prt_settings st16 = st;
    st16.encoding = PRT_ENCODING_F16;
    CHECK(prt_cache_read(path16, &sc, &st16, &r, why, sizeof why) == PRT_CACHE_OK, "%s", why);
    double worst = 0, worst_rel = 0, scale = 0;
    for (size_t i = 0; i < nd; i++) {
        double e = fabs(r.diffuse[i] - d.diffuse[i]);
        worst = fmax(worst, e);
        scale = fmax(scale, fabs(d.diffuse[i]));
        if (fabs(d.diffuse[i]) > 1e-3) worst_rel = fmax(worst_rel, e / fabs(d.diffuse[i]));
    }
    CHECK(worst_rel <= 1.0 / 2048 + 1e-9, "f16 relative error %g", worst_rel);
    printf("f16 cache: %zu bytes (f32 %zu), transport max error %.3g (%.2g of the largest |T|), relative %.3g\n", file_size(path16),
           file_size(path), worst, worst / scale, worst_rel);
    prt_data_free(&r);
    CHECK(prt_cache_read(path16, &sc, &st, &r, why, sizeof why) == PRT_CACHE_STALE); // f32 asked, f16 stored
    prt_data_free(&r);
    // The default location follows BOUNCE_CACHE_DIR.
    setenv("BOUNCE_CACHE_DIR", BOUNCE_TEST_TMP "/prt-cache-dir", 1);
    char def[1024];
    CHECK(prt_cache_default_path(&sc, &st, def, sizeof def));
    CHECK(strncmp(def, BOUNCE_TEST_TMP "/prt-cache-dir/prt/", strlen(BOUNCE_TEST_TMP "/prt-cache-dir/prt/")) == 0, "%s", def);
    CHECK(strstr(def, "shadowed") != NULL);
    prt_data_free(&d);
    unlink(path), unlink(path16), unlink(damaged);
    scene_free(&sc);
}

// The CPU twin (stratified, float) against the independent double-precision Monte Carlo reference, shadowed, on the
// floor around a sphere: agreement within 4 combined standard errors per coefficient (the twin's error is at most
// its iid standard error, since stratification does not increase variance).
static void test_shadowed_reference(void)
{
    scene sc;
    prt_test_sphere_on_plane(&sc, 0.6f);
    prt_mesh m;
    CHECK(prt_mesh_build(&sc, 0, 0, &m) == BN_OK);
    rt_bvh bvh;
    CHECK(rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "t", .positions = m.positions, .vertex_count = m.vertex_count, .indices = m.indices,
                                           .tri_count = m.index_count / 3}) == BN_OK);
    prt_settings st;
    prt_settings_default(&st, PRT_SHADOWED);
    st.order = 4, st.rays = 1024;
    int tested = 0, outside = 0;
    double worst_z = 0;
    const scene_surface *floor_s = &m.surfaces[0];
    for (uint32_t v = floor_s->first_vertex; v < floor_s->first_vertex + floor_s->vertex_count; v++) {
        vec3 p = v3_load(m.positions + 3 * v);
        if (v3_len(v3(p.x, 0, p.z)) > 1.2f) continue; // near the ball: shadowed
        float t[16];
        prt_cpu_bake_vertex(&m, &bvh, &st, PRT_TRACE_ANY, false, 1, NULL, v, t, NULL);
        double ref[16], se[16], pd[3] = {p.x, p.y, p.z}, nd[3] = {m.normals[3 * v], m.normals[3 * v + 1], m.normals[3 * v + 2]};
        uint32_t rays[1] = {4096};
        prt_mc_reference(&m, &bvh, 4, true, 0, rays, pd, nd, v + 11, ref, se);
        for (int k = 0; k < 16; k++) {
            double s = sqrt(se[k] * se[k] * (1 + 4096.0 / 1024.0)) + 1e-6;
            double z = fabs(t[k] - ref[k]) / s;
            worst_z = fmax(worst_z, z);
            outside += z > 4;
            tested++;
        }
    }
    printf("shadowed twin vs MC reference: %d coefficients, worst %.2f standard errors\n", tested, worst_z);
    CHECK(tested >= 16 * 8);
    CHECK(outside == 0, "%d of %d beyond 4 sigma", outside, tested);
    rt_bvh_finish(&bvh);
    prt_mesh_free(&m);
    scene_free(&sc);
}

// Interreflection in a spherical cavity against the closed form (test_prt_common.h), for the twin bake and the MC
// reference; 0, 1 and 3 bounces.
static void test_cavity(void)
{
    const double rho = 0.7, theta_c = 60 * M_PI / 180;
    scene sc;
    prt_test_cavity_scene(rho, theta_c, &sc);
    prt_mesh m;
    CHECK(prt_mesh_build(&sc, 0, 0, &m) == BN_OK);
    int bounces[] = {0, 1, 3};
    for (int bi = 0; bi < 3; bi++) {
        int B = bounces[bi];
        prt_settings st;
        prt_settings_default(&st, B ? PRT_INTERREFLECTED : PRT_SHADOWED);
        st.order = 2, st.rays = 256, st.bounces = B;
        prt_data dd = {.mesh = m}; // borrows the mesh: only dd.diffuse is freed below
        CHECK(prt_cpu_bake(&m, &st, &dd) == BN_OK);
        uint32_t ch = dd.channels;
        double sum = 0, worst = 0;
        int n = 0;
        double want = prt_test_cavity_t00(rho, theta_c, B);
        for (uint32_t v = 0; v < m.vertex_count; v++) {
            if (m.positions[3 * v + 1] > 0.2f) continue; // away from the rim, where the tessellation's error is largest
            double t00 = dd.diffuse[(size_t)v * 4 * ch];
            sum += t00, n++;
            worst = fmax(worst, fabs(t00 - want));
        }
        double mean = sum / n;
        printf("cavity, %d bounce%s: mean T00 %.5f, closed form %.5f (%.2f%%), worst vertex %.4f\n", B, B == 1 ? "" : "s", mean, want,
               100 * (mean / want - 1), worst);
        CHECK(fabs(mean / want - 1) < 0.01, "cavity B=%d: mean %g vs %g", B, mean, want);
        CHECK(worst < 0.15 * want, "cavity B=%d: worst vertex off by %g", B, worst);
        free(dd.diffuse);
    }
    // The MC reference, through its own recursion, at one point on the bottom.
    rt_bvh bvh;
    CHECK(rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "c", .positions = m.positions, .vertex_count = m.vertex_count, .indices = m.indices,
                                           .tri_count = m.index_count / 3}) == BN_OK);
    double p[3] = {0.05, -0.99, 0.07}, nrm[3] = {0, 1, 0}, t[12], se[12];
    double l = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    for (int i = 0; i < 3; i++) p[i] = p[i] / l * 0.9999, nrm[i] = -p[i] / 0.9999;
    uint32_t rays[3] = {2048, 64, 16};
    prt_mc_reference(&m, &bvh, 2, true, 2, rays, p, nrm, 5, t, se);
    double want = prt_test_cavity_t00(rho, theta_c, 2);
    printf("cavity MC reference, 2 bounces: T00 %.5f +- %.5f, closed form %.5f\n", t[0], se[0], want);
    CHECK(fabs(t[0] - want) < 4 * se[0] + 0.01 * want, "MC reference %g vs %g", t[0], want);
    rt_bvh_finish(&bvh);
    prt_mesh_free(&m);
    scene_free(&sc);
}

int main(void)
{
    test_settings();
    test_directions();
    test_subdivision();
    test_cache();
    test_shadowed_reference();
    test_cavity();
    return check_report();
}
