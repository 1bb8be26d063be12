#include "support/haar_rows.h"

#include <stdlib.h>
#include <string.h>

bn_result haar_rows_unshadowed(const scene *s, uint32_t cube_size, double energy_drop, prt_haar_data *out)
{
    memset(out, 0, sizeof *out);
    basis b;
    bn_result r = basis_init(&b, &(basis_desc){.kind = BASIS_HAAR, .cube_size = cube_size, .what = "haar rows"});
    if (r) return r;
    if ((r = prt_mesh_build(s, 0, 0, &out->mesh))) {
        basis_finish(&b);
        return r;
    }
    const uint32_t nv = out->mesh.vertex_count, n = b.coeff_count;
    out->settings = (prt_haar_settings){.transport = PRT_UNSHADOWED, .cube_size = cube_size, .energy_drop = energy_drop};
    out->channels = 1, out->coeff_count = n;
    out->row_start = calloc((size_t)nv + 1, sizeof *out->row_start);
    double *field = malloc(n * sizeof *field), *coeffs = malloc(n * sizeof *coeffs), (*dir)[3] = malloc(n * sizeof *dir);
    for (uint32_t t = 0; t < n; t++) basis_texel_dir(&b, t, dir[t]);
    uint64_t cap = 0;
    for (uint32_t v = 0; v < nv && !r; v++) {
        const float *nrm = out->mesh.normals + 3 * (size_t)v;
        for (uint32_t t = 0; t < n; t++) {
            double c = nrm[0] * dir[t][0] + nrm[1] * dir[t][1] + nrm[2] * dir[t][2];
            field[t] = c > 0 ? c : 0;
        }
        basis_project(&b, BASIS_TRANSPORT, field, 1, coeffs);
        basis_sparse_row row;
        if ((r = basis_row_sparsify(coeffs, n, energy_drop, "haar rows", &row))) break;
        const uint64_t e0 = out->row_start[v];
        if (e0 + row.count > cap) {
            cap = 2 * (e0 + row.count);
            out->index = realloc(out->index, cap * sizeof *out->index);
            out->value = realloc(out->value, cap * sizeof *out->value);
        }
        for (uint32_t e = 0; e < row.count; e++) out->index[e0 + e] = row.index[e], out->value[e0 + e] = (float)row.value[e];
        out->row_start[v + 1] = e0 + row.count;
        basis_row_finish(&row);
    }
    out->entry_count = out->row_start[nv];
    free(field), free(coeffs), free(dir);
    basis_finish(&b);
    if (r) haar_rows_free(out);
    return r;
}

void haar_rows_free(prt_haar_data *d)
{
    prt_mesh_free(&d->mesh);
    free(d->row_start), free(d->index), free(d->value), free(d->code), free(d->scale);
    memset(d, 0, sizeof *d);
}

void haar_rows_view(const prt_haar_data *d, uint32_t v, double *scratch, basis_sparse_row *row)
{
    const uint64_t e0 = d->row_start[v];
    *row = (basis_sparse_row){.count = (uint32_t)(d->row_start[v + 1] - e0), .index = d->index + e0, .value = scratch};
    for (uint32_t e = 0; e < row->count; e++) scratch[e] = d->value[(e0 + e) * d->channels];
}
