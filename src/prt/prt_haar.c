// Haar transport rows (prt_haar.h): settings, row assembly, the CPU twin of the GPU bake (src/passes/prt_haar_bake.c).
#include "prt/prt_haar.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "basis/haar.h"
#include "core/util.h"
#include "rt/ray.h"

void prt_haar_settings_default(prt_haar_settings *s, prt_transport transport)
{
    *s = (prt_haar_settings){.transport = transport, .bounces = transport == PRT_INTERREFLECTED ? PRT_DEFAULT_BOUNCES : 0,
                             .cube_size = PRT_HAAR_DEFAULT_CUBE_SIZE, .energy_drop = PRT_HAAR_DEFAULT_ENERGY_DROP, .bits = 0,
                             .max_edge_m = -1, .max_vertices = 0};
}

bn_result prt_haar_settings_check(const prt_haar_settings *s, const char *what)
{
    if (s->transport != PRT_UNSHADOWED && s->transport != PRT_SHADOWED && s->transport != PRT_INTERREFLECTED) {
        log_error("%s: Haar transport %s is not baked (unshadowed, shadowed and interreflected are)", what,
                  s->transport < PRT_TRANSPORT_COUNT ? prt_transport_name(s->transport) : "?");
        return BN_EINPUT;
    }
    if (s->transport == PRT_INTERREFLECTED && (s->bounces < 0 || s->bounces > PRT_MAX_BOUNCES)) {
        log_error("%s: interreflected Haar transport takes 0 .. %d bounces, not %d", what, PRT_MAX_BOUNCES, s->bounces);
        return BN_EINPUT;
    }
    if (s->transport != PRT_INTERREFLECTED && s->bounces != 0) {
        log_error("%s: %d bounces given for %s Haar transport, which has none", what, s->bounces, prt_transport_name(s->transport));
        return BN_EINPUT;
    }
    if (!haar_size_valid(s->cube_size)) {
        log_error("%s: cube size %u is not a power of two in %u..%u", what, s->cube_size, HAAR_MIN_SIZE, HAAR_MAX_SIZE);
        return BN_EINPUT;
    }
    if (!(s->energy_drop >= 0 && s->energy_drop < 1)) {
        log_error("%s: threshold (dropped energy fraction) %g is out of range [0, 1)", what, s->energy_drop);
        return BN_EINPUT;
    }
    if (s->bits != 0 && s->bits != 8 && s->bits != 16) {
        log_error("%s: %d bits per code: use 0 (f32), 8 or 16", what, s->bits);
        return BN_EINPUT;
    }
    return BN_OK;
}

void prt_haar_data_free(prt_haar_data *d)
{
    prt_mesh_free(&d->mesh);
    free(d->row_start), free(d->index), free(d->value), free(d->code), free(d->scale);
    memset(d, 0, sizeof *d);
}

uint64_t prt_haar_row_bytes(const prt_haar_data *d, uint32_t v)
{
    uint64_t n = d->row_start[v + 1] - d->row_start[v];
    uint64_t value_bytes = d->settings.bits ? (uint64_t)d->settings.bits / 8 : 4;
    return n * (4 + value_bytes * d->channels) + (d->settings.bits ? 4ull * d->channels : 0);
}

double prt_haar_bytes_per_vertex(const prt_haar_data *d)
{
    if (!d->mesh.vertex_count) return 0;
    uint64_t sum = 0;
    for (uint32_t v = 0; v < d->mesh.vertex_count; v++) sum += prt_haar_row_bytes(d, v);
    return (double)sum / d->mesh.vertex_count;
}

bn_result prt_haar_texel_table(uint32_t cube_size, float **out)
{
    basis b;
    bn_result r = basis_init(&b, &(basis_desc){.kind = BASIS_HAAR, .cube_size = cube_size, .what = "Haar bake"});
    if (r) return r;
    float *t = bn_try_alloc((size_t)b.texel_count * 4, sizeof(float), "Haar bake texel table");
    if (!t) {
        basis_finish(&b);
        return BN_EFAIL;
    }
    for (uint32_t i = 0; i < b.texel_count; i++) {
        double w[3];
        basis_texel_dir(&b, i, w);
        t[4 * i] = (float)w[0], t[4 * i + 1] = (float)w[1], t[4 * i + 2] = (float)w[2], t[4 * i + 3] = (float)basis_texel_sr(&b, i);
    }
    basis_finish(&b);
    *out = t;
    return BN_OK;
}

void prt_haar_cpu_field(const prt_mesh *m, const struct rt_bvh *bvh, const basis *b, prt_transport transport,
                        const float *table, uint32_t vertex, double *field)
{
    uint32_t texels = b->texel_count;
    vec3 p = v3_load(m->positions + 3 * (size_t)vertex), n = v3_load(m->normals + 3 * (size_t)vertex);
    vec3 org = rt_offset_ray(p, n);
    for (uint32_t t = 0; t < texels; t++) {
        const float *e = table + 4 * (size_t)t;
        double w[3];
        basis_texel_dir(b, t, w);
        double c = n.x * w[0] + n.y * w[1] + n.z * w[2];
        field[t] = 0;
        if (c <= 0) continue;
        if (transport == PRT_SHADOWED && rt_any_hit(bvh, org, v3(e[0], e[1], e[2]), 0.0f, INFINITY)) continue;
        field[t] = c;
    }
}

bn_result prt_haar_rows_begin(prt_haar_data *d)
{
    uint32_t nv = d->mesh.vertex_count, r = d->settings.cube_size;
    d->channels = prt_haar_channels(&d->settings);
    d->coeff_count = 6 * r * r;
    d->entry_count = 0;
    d->row_start = bn_try_alloc((size_t)nv + 1, sizeof *d->row_start, "Haar transport rows");
    if (!d->row_start) return BN_EFAIL;
    d->row_start[0] = 0;
    if (d->settings.bits) {
        d->scale = bn_try_alloc(nv ? (size_t)nv * d->channels : 1, sizeof *d->scale, "Haar transport scales");
        if (!d->scale) return BN_EFAIL;
    }
    return BN_OK;
}

// The entry arrays hold cap_for(entry_count) entries (a power of two, at least 4096; none before the first row), so
// the capacity needs no field of its own: rows are appended in order by one thread.
static uint64_t cap_for(uint64_t n)
{
    uint64_t c = 4096;
    while (c < n) c *= 2;
    return c;
}

static bn_result rows_reserve(prt_haar_data *d, uint64_t need)
{
    uint64_t have = d->index ? cap_for(d->entry_count) : 0;
    if (need <= have) return BN_OK;
    uint64_t c = cap_for(need);
    uint32_t *ix = realloc(d->index, c * sizeof *ix);
    if (ix) d->index = ix;
    float *val = ix ? realloc(d->value, c * d->channels * sizeof *val) : NULL;
    if (val) d->value = val;
    int16_t *code = val && d->settings.bits ? realloc(d->code, c * d->channels * sizeof *code) : NULL;
    if (code) d->code = code;
    if (!ix || !val || (d->settings.bits && !code)) {
        log_error("Haar transport rows: out of memory for %llu entries", (unsigned long long)c);
        return BN_EFAIL;
    }
    return BN_OK;
}

bn_result prt_haar_rows_add(prt_haar_data *d, const basis *b, uint32_t v, const double *field, bool with_sr, double *scratch)
{
    basis_project(b, with_sr ? BASIS_LIGHT : BASIS_TRANSPORT, field, 1, scratch);
    return prt_haar_rows_add_coeffs(d, v, scratch);
}

bn_result prt_haar_rows_add_coeffs(prt_haar_data *d, uint32_t v, const double *coeffs)
{
    basis_sparse_row row;
    bn_result r = basis_row_sparsify(coeffs, d->coeff_count, d->settings.energy_drop, "Haar transport row", &row);
    if (!r && d->settings.bits) r = basis_row_quantize(&row, d->settings.bits, "Haar transport row");
    if (r) {
        basis_row_finish(&row);
        return r;
    }
    uint64_t first = d->row_start[v];
    BN_CHECK(first == d->entry_count);
    r = rows_reserve(d, first + row.count);
    if (!r) {
        double q = d->settings.bits ? (double)row.scale / basis_row_qmax(d->settings.bits) : 0;
        for (uint32_t i = 0; i < row.count; i++) {
            d->index[first + i] = row.index[i];
            if (d->settings.bits) {
                d->code[first + i] = row.code[i];
                d->value[first + i] = (float)(row.code[i] * q);
            } else {
                d->value[first + i] = (float)row.value[i];
            }
        }
        if (d->settings.bits) d->scale[v] = row.scale;
        d->row_start[v + 1] = first + row.count;
        d->entry_count = first + row.count;
    }
    basis_row_finish(&row);
    return r;
}

// The kept entries of an RGB row: one index set from the RGB norm, each channel's values, and per channel the
// codes and scale of basis_row_quantize (run on that channel's values over the shared index set).
bn_result prt_haar_rows_add_rgb(prt_haar_data *d, const basis *b, uint32_t v, const double *field, double *scratch)
{
    const uint32_t n = d->coeff_count;
    BN_CHECK(d->channels == 3 && b->coeff_count == n);
    double *coef = scratch, *mag = scratch + 3 * (size_t)n;
    for (int c = 0; c < 3; c++) basis_project(b, BASIS_TRANSPORT, field + (size_t)c * n, 1, coef + (size_t)c * n);
    return prt_haar_rows_add_rgb_coeffs(d, v, coef, mag);
}

bn_result prt_haar_rows_add_rgb_coeffs(prt_haar_data *d, uint32_t v, const double *coef, double *mag)
{
    const uint32_t n = d->coeff_count;
    BN_CHECK(d->channels == 3);
    for (uint32_t i = 0; i < n; i++)
        mag[i] = sqrt(coef[i] * coef[i] + coef[n + i] * coef[n + i] + coef[2 * (size_t)n + i] * coef[2 * (size_t)n + i]);
    basis_sparse_row row;
    bn_result r = basis_row_sparsify(mag, n, d->settings.energy_drop, "Haar transport row", &row);
    if (r) return r;
    uint64_t first = d->row_start[v];
    BN_CHECK(first == d->entry_count);
    r = rows_reserve(d, first + row.count);
    for (uint32_t e = 0; !r && e < row.count; e++) {
        d->index[first + e] = row.index[e];
        for (int c = 0; c < 3; c++) d->value[(first + e) * 3 + c] = (float)coef[(size_t)c * n + row.index[e]];
    }
    for (int c = 0; !r && d->settings.bits && c < 3; c++) {
        basis_sparse_row q = {.count = row.count, .index = bn_try_alloc(row.count ? row.count : 1, sizeof(uint32_t), "Haar row"),
                              .value = bn_try_alloc(row.count ? row.count : 1, sizeof(double), "Haar row")};
        if (!q.index || !q.value) r = BN_EFAIL;
        for (uint32_t e = 0; !r && e < row.count; e++) q.index[e] = row.index[e], q.value[e] = coef[(size_t)c * n + row.index[e]];
        if (!r) r = basis_row_quantize(&q, d->settings.bits, "Haar transport row");
        if (!r) {
            double step = (double)q.scale / basis_row_qmax(d->settings.bits);
            for (uint32_t e = 0; e < row.count; e++) {
                d->code[(first + e) * 3 + c] = q.code[e];
                d->value[(first + e) * 3 + c] = (float)(q.code[e] * step);
            }
            d->scale[(size_t)v * 3 + c] = q.scale;
        }
        basis_row_finish(&q);
    }
    if (!r) d->row_start[v + 1] = d->entry_count = first + row.count;
    basis_row_finish(&row);
    return r;
}

typedef struct field_job {
    const prt_haar_data *d;
    const rt_bvh *bvh;
    const basis *b;
    const float *table;
    double *fields;     // (end - first) x 6R^2
    uint32_t first, end;
} field_job;

static void *field_thread(void *arg)
{
    field_job *j = arg;
    size_t nt = j->d->coeff_count;
    for (uint32_t v = j->first; v < j->end; v++)
        prt_haar_cpu_field(&j->d->mesh, j->bvh, j->b, j->d->settings.transport, j->table, v, j->fields + (v - j->first) * nt);
    return NULL;
}

bn_result prt_haar_cpu_bake(prt_haar_data *d, const prt_haar_settings *s)
{
    bn_result r = prt_haar_settings_check(s, "Haar CPU bake");
    if (r) return r;
    if (s->transport == PRT_INTERREFLECTED) return prt_haar_bounce_bake(d, s, NULL, NULL);
    double t0 = time_now_s();
    d->settings = *s;
    const prt_mesh *m = &d->mesh;
    rt_bvh bvh;
    if ((r = rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "haar cpu bake", .positions = m->positions, .vertex_count = m->vertex_count,
                                               .indices = m->indices, .tri_count = m->index_count / 3})))
        return r;
    basis b;
    float *table = NULL;
    double *fields = NULL, *scratch = NULL;
    if ((r = basis_init(&b, &(basis_desc){.kind = BASIS_HAAR, .cube_size = s->cube_size, .what = "Haar CPU bake"}))) {
        rt_bvh_finish(&bvh);
        return r;
    }
    size_t nt = b.texel_count;
    uint32_t batch = 256;
    if (!(r = prt_haar_texel_table(s->cube_size, &table)) && !(r = prt_haar_rows_begin(d))) {
        fields = bn_try_alloc(batch * nt, sizeof(double), "Haar CPU bake fields");
        scratch = bn_try_alloc(nt, sizeof(double), "Haar CPU bake row");
        if (!fields || !scratch) r = BN_EFAIL;
    }
    for (uint32_t first = 0; !r && first < m->vertex_count; first += batch) {
        uint32_t end = m->vertex_count - first < batch ? m->vertex_count : first + batch, half = first + (end - first) / 2;
        field_job jobs[2] = {{d, &bvh, &b, table, fields, first, half}, {d, &bvh, &b, table, fields + (size_t)(half - first) * nt, half, end}};
        pthread_t th[2];
        for (int i = 0; i < 2; i++) BN_CHECK(pthread_create(&th[i], NULL, field_thread, &jobs[i]) == 0);
        for (int i = 0; i < 2; i++) pthread_join(th[i], NULL);
        for (uint32_t v = first; v < end && !r; v++) r = prt_haar_rows_add(d, &b, v, fields + (size_t)(v - first) * nt, false, scratch);
    }
    free(fields), free(scratch), free(table);
    basis_finish(&b);
    rt_bvh_finish(&bvh);
    d->bake_s = time_now_s() - t0;
    return r;
}
