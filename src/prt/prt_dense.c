// PRT transport in PC, SG (rows from the dense transport) and ZH (a fit of the SH transport): prt_dense.h.
#include "prt/prt_dense.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "basis/zh.h"
#include "core/util.h"
#include "prt/prt_haar.h"
#include "rt/bvh.h"

bn_result prt_dense_basis(const basis_approx_spec *spec, uint32_t cube_size, const char *what, basis *out)
{
    if (spec->kind != BASIS_PC && spec->kind != BASIS_SG) {
        log_error("%s: dense transport rows are made for pc and sg only", what);
        return BN_EINPUT;
    }
    if (spec->terms < 1 || spec->terms > PRT_DENSE_MAX_TERMS) {
        log_error("%s: %u terms: the PRT renderer takes 1..%u coefficients per vertex", what, spec->terms, PRT_DENSE_MAX_TERMS);
        return BN_EINPUT;
    }
    basis_desc desc;
    uint32_t select_k;
    bn_result r = basis_approx_desc(spec, cube_size, what, &desc, &select_k);
    return r ? r : basis_init(out, &desc);
}

bn_result prt_dense_phi(const basis *b, double **phi)
{
    uint32_t k = b->coeff_count, nt = b->texel_count;
    double *p = bn_try_alloc((size_t)nt * k, sizeof *p, "dense PRT basis table");
    double *unit = bn_try_alloc(k, sizeof *unit, "dense PRT basis table");
    double *field = bn_try_alloc(nt, sizeof *field, "dense PRT basis table");
    if (!p || !unit || !field) {
        free(p), free(unit), free(field);
        return BN_EFAIL;
    }
    memset(unit, 0, k * sizeof *unit);
    for (uint32_t i = 0; i < k; i++) {
        unit[i] = 1;
        basis_reconstruct(b, BASIS_LIGHT, unit, 1, field);
        unit[i] = 0;
        for (uint32_t t = 0; t < nt; t++) p[(size_t)t * k + i] = field[t];
    }
    free(unit), free(field);
    *phi = p;
    return BN_OK;
}

void prt_dense_row(const basis *b, const double *phi, const double *w, double *row)
{
    uint32_t k = b->coeff_count;
    memset(row, 0, k * sizeof *row);
    for (uint32_t t = 0; t < b->texel_count; t++) {
        if (w[t] == 0) continue; // below the horizon or shadowed: half the texels or more
        const double *p = phi + (size_t)t * k;
        for (uint32_t i = 0; i < k; i++) row[i] += w[t] * p[i];
    }
    for (uint32_t i = 0; i < k; i++) row[i] /= M_PI;
}

void prt_dense_light(const basis *b, const double *field, double scale, double *light)
{
    basis_project(b, BASIS_LIGHT, field, 3, light);
    for (uint32_t i = 0; i < 3 * b->coeff_count; i++) light[i] *= scale;
}

void prt_dense_relight(uint32_t k, const double *light, const float *row, double out[3])
{
    out[0] = out[1] = out[2] = 0;
    for (uint32_t i = 0; i < k; i++)
        for (int c = 0; c < 3; c++) out[c] += light[3 * i + c] * row[i];
}

static void *dup(const void *src, size_t bytes, bool *ok)
{
    if (!src || !bytes) return NULL;
    void *p = bn_try_alloc(bytes, 1, "mesh copy");
    if (p) memcpy(p, src, bytes);
    else *ok = false;
    return p;
}

bn_result prt_mesh_copy(const prt_mesh *m, prt_mesh *out)
{
    bool ok = true;
    size_t v = m->vertex_count;
    *out = *m;
    out->positions = dup(m->positions, v * 12, &ok), out->normals = dup(m->normals, v * 12, &ok);
    out->texcoords = dup(m->texcoords, v * 8, &ok), out->colors = dup(m->colors, v * 16, &ok);
    out->indices = dup(m->indices, (size_t)m->index_count * 4, &ok);
    out->surfaces = dup(m->surfaces, m->surface_count * sizeof *m->surfaces, &ok);
    out->albedo_exponent = dup(m->albedo_exponent, v * 16, &ok);
    out->tangents = m->tangents ? dup(m->tangents, v * 16, &ok) : NULL;
    if (!ok) prt_mesh_free(out);
    return ok ? BN_OK : BN_EFAIL;
}

void prt_dense_data_free(prt_dense_data *d)
{
    prt_mesh_free(&d->mesh);
    free(d->rows);
    memset(d, 0, sizeof *d);
}

bn_result prt_dense_builder_begin(prt_dense_builder *bl, prt_dense_data *d, const char *what)
{
    memset(bl, 0, sizeof *bl);
    bn_result r = prt_dense_basis(&d->spec, d->cube_size, what, &bl->b);
    if (r) return r;
    bl->d = d;
    d->coeff_count = bl->b.coeff_count;
    if ((r = prt_dense_phi(&bl->b, &bl->phi))) {
        basis_finish(&bl->b);
        return r;
    }
    bl->row = bn_try_alloc(d->coeff_count, sizeof *bl->row, "dense PRT row");
    d->rows = bn_try_alloc((size_t)d->mesh.vertex_count * d->coeff_count + 1, sizeof *d->rows, "dense PRT rows");
    if (!bl->row || !d->rows) {
        prt_dense_builder_finish(bl);
        return BN_EFAIL;
    }
    return BN_OK;
}

void prt_dense_builder_add(prt_dense_builder *bl, uint32_t v, const double *w)
{
    double t0 = time_now_s();
    uint32_t k = bl->d->coeff_count;
    prt_dense_row(&bl->b, bl->phi, w, bl->row);
    for (uint32_t i = 0; i < k; i++) bl->d->rows[(size_t)v * k + i] = (float)bl->row[i];
    bl->d->convert_s += time_now_s() - t0;
}

void prt_dense_builder_finish(prt_dense_builder *bl)
{
    free(bl->phi), free(bl->row);
    if (bl->b.ops) basis_finish(&bl->b);
    memset(bl, 0, sizeof *bl);
}

bn_result prt_dense_cpu_bake(prt_dense_data *d, prt_transport transport)
{
    double t0 = time_now_s();
    const prt_mesh *m = &d->mesh;
    prt_dense_builder bl;
    bn_result r = prt_dense_builder_begin(&bl, d, "dense PRT CPU bake");
    if (r) return r;
    rt_bvh bvh;
    float *table = NULL;
    double *w = bn_try_alloc(bl.b.texel_count, sizeof *w, "dense PRT CPU bake field");
    if (!w || (r = prt_haar_texel_table(d->cube_size, &table)) ||
        (r = rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "dense cpu bake", .positions = m->positions, .vertex_count = m->vertex_count,
                                               .indices = m->indices, .tri_count = m->index_count / 3}))) {
        free(w), free(table);
        prt_dense_builder_finish(&bl);
        return r ? r : BN_EFAIL;
    }
    for (uint32_t v = 0; v < m->vertex_count; v++) {
        prt_haar_cpu_field(m, &bvh, &bl.b, transport, table, v, w);
        for (uint32_t t = 0; t < bl.b.texel_count; t++) w[t] *= basis_texel_sr(&bl.b, t);
        prt_dense_builder_add(&bl, v, w);
    }
    rt_bvh_finish(&bvh);
    free(w), free(table);
    prt_dense_builder_finish(&bl);
    d->bake_s = time_now_s() - t0 - d->convert_s;
    return BN_OK;
}

static bn_result zh_check(const prt_data *d, uint32_t lobes)
{
    if (d->glossy) {
        log_error("ZH transport: glossy transport (a matrix per vertex) has no ZH fit; diffuse transports do");
        return BN_EINPUT;
    }
    if (lobes < 1 || lobes > BASIS_ZH_MAX_LOBES) {
        log_error("ZH transport: %u lobes: use 1..%u", lobes, BASIS_ZH_MAX_LOBES);
        return BN_EINPUT;
    }
    return BN_OK;
}

bn_result prt_zh_fit_lobes(const prt_data *d, uint32_t lobes, double **coeffs, double *rel_error, double *seconds)
{
    *coeffs = NULL;
    bn_result r = zh_check(d, lobes);
    if (r) return r;
    int order = d->settings.order, ch = (int)d->channels;
    double t0 = time_now_s();
    size_t n = prt_diffuse_floats(order, d->channels), per = prt_zh_values_per_vertex(order, lobes, d->channels);
    double *sh = bn_try_alloc(n, sizeof *sh, "ZH transport fit");
    double *zh = bn_try_alloc(per * d->mesh.vertex_count + 1, sizeof *zh, "ZH transport fit");
    if (!sh || !zh) {
        free(sh), free(zh);
        return BN_EFAIL;
    }
    double res = 0, energy = 0;
    for (uint32_t v = 0; v < d->mesh.vertex_count; v++) {
        const float *t = d->diffuse + v * n;
        for (size_t i = 0; i < n; i++) sh[i] = t[i], energy += sh[i] * sh[i];
        res += zh_fit_sh(order, lobes, sh, ch, zh + v * per);
    }
    free(sh);
    *coeffs = zh;
    if (rel_error) *rel_error = energy > 0 ? sqrt(res / energy) : 0;
    if (seconds) *seconds = time_now_s() - t0;
    return BN_OK;
}

bn_result prt_zh_apply_lobes(prt_data *d, uint32_t lobes, const double *coeffs)
{
    int order = d->settings.order, ch = (int)d->channels;
    size_t n = prt_diffuse_floats(order, d->channels), per = prt_zh_values_per_vertex(order, lobes, d->channels);
    double *sh = bn_try_alloc(n, sizeof *sh, "ZH transport expansion");
    if (!sh) return BN_EFAIL;
    for (uint32_t v = 0; v < d->mesh.vertex_count; v++) {
        float *t = d->diffuse + v * n;
        zh_to_sh(order, lobes, coeffs + v * per, ch, sh);
        for (size_t i = 0; i < n; i++) t[i] = (float)sh[i];
    }
    free(sh);
    return BN_OK;
}

bn_result prt_zh_fit_transport(prt_data *d, uint32_t lobes, double *rel_error, double *seconds)
{
    double *zh;
    bn_result r = prt_zh_fit_lobes(d, lobes, &zh, rel_error, seconds);
    if (!r) r = prt_zh_apply_lobes(d, lobes, zh);
    free(zh);
    return r;
}
