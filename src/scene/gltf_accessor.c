// glTF accessors: element sizes (glTF 2.0 spec 3.6.2) and decoding. The readers run after gltf_check_document,
// so every range they read is known to be inside its buffer.
#include <math.h>
#include <string.h>

#include "scene/gltf_internal.h"

int gltf_component_size(int c)
{
    switch (c) {
    case GLTF_BYTE: case GLTF_UNSIGNED_BYTE: return 1;
    case GLTF_SHORT: case GLTF_UNSIGNED_SHORT: return 2;
    case GLTF_UNSIGNED_INT: case GLTF_FLOAT: return 4;
    default: return 0; // GLTF_INT (5124) and doubles are not glTF 2.0 component types
    }
}

int gltf_type_components(gltf_type t)
{
    static const int n[] = {0, 1, 2, 3, 4, 4, 9, 16};
    return n[t];
}

const char *gltf_type_name(gltf_type t)
{
    static const char *const n[] = {"invalid", "SCALAR", "VEC2", "VEC3", "VEC4", "MAT2", "MAT3", "MAT4"};
    return n[t];
}

// Size of one element; matrix columns of 1- and 2-byte components start on 4-byte boundaries (spec 3.6.2.4).
uint64_t gltf_element_size(gltf_type t, int comp)
{
    int cs = gltf_component_size(comp);
    if (t == GLTF_MAT2 && cs == 1) return 8;
    if (t == GLTF_MAT3 && cs == 1) return 12;
    if (t == GLTF_MAT3 && cs == 2) return 24;
    return (uint64_t)cs * (uint64_t)gltf_type_components(t);
}

// Bytes the last element occupies: a padded matrix's last column needs no padding after it (what the validator
// accepts: MAT2 of bytes 6, MAT3 of bytes 11, MAT3 of shorts 22).
uint64_t gltf_element_extent(gltf_type t, int comp)
{
    int cs = gltf_component_size(comp);
    if (t == GLTF_MAT2 && cs == 1) return 6;
    if (t == GLTF_MAT3 && cs == 1) return 11;
    if (t == GLTF_MAT3 && cs == 2) return 22;
    return gltf_element_size(t, comp);
}

uint64_t gltf_read_uint(const uint8_t *p, int comp)
{
    if (comp == GLTF_UNSIGNED_BYTE) return p[0];
    if (comp == GLTF_UNSIGNED_SHORT) {
        uint16_t v;
        memcpy(&v, p, 2);
        return v;
    }
    uint32_t v;
    memcpy(&v, p, 4);
    return v;
}

static double read_component(const uint8_t *p, int comp, bool normalized)
{
    // Normalised integers, glTF 2.0 spec 3.11 "Animations" table: f = max(c / (2^(b-1) - 1), -1) for signed,
    // f = c / (2^b - 1) for unsigned.
    switch (comp) {
    case GLTF_FLOAT: {
        float f;
        memcpy(&f, p, 4);
        return f;
    }
    case GLTF_UNSIGNED_BYTE: return normalized ? p[0] / 255.0 : p[0];
    case GLTF_BYTE: {
        int8_t v;
        memcpy(&v, p, 1);
        return normalized ? fmax(v / 127.0, -1.0) : v;
    }
    case GLTF_UNSIGNED_SHORT: {
        uint16_t v;
        memcpy(&v, p, 2);
        return normalized ? v / 65535.0 : v;
    }
    case GLTF_SHORT: {
        int16_t v;
        memcpy(&v, p, 2);
        return normalized ? fmax(v / 32767.0, -1.0) : v;
    }
    default: {
        uint32_t v;
        memcpy(&v, p, 4);
        return v;
    }
    }
}

// All elements of a vector accessor as doubles (n components each, n = the accessor's component count).
void gltf_read_accessor(const gltf_doc *d, const gltf_accessor *a, double *out)
{
    int n = gltf_type_components(a->type), cs = gltf_component_size(a->component);
    uint64_t elem = gltf_element_size(a->type, a->component);
    memset(out, 0, (size_t)a->count * (size_t)n * sizeof *out);
    if (a->view >= 0) {
        uint64_t stride = d->views[a->view].stride ? d->views[a->view].stride : elem;
        const uint8_t *base = view_data(d, a->view) + a->offset;
        for (uint64_t e = 0; e < a->count; e++)
            for (int k = 0; k < n; k++) out[e * (uint64_t)n + (uint64_t)k] = read_component(base + e * stride + (uint64_t)k * (uint64_t)cs, a->component, a->normalized);
    }
    if (a->sparse) {
        const uint8_t *ip = view_data(d, a->sparse_indices_view) + a->sparse_indices_offset;
        const uint8_t *vp = view_data(d, a->sparse_values_view) + a->sparse_values_offset;
        int ics = gltf_component_size(a->sparse_indices_component);
        for (int64_t j = 0; j < a->sparse_count; j++) {
            uint64_t e = gltf_read_uint(ip + (uint64_t)j * (uint64_t)ics, a->sparse_indices_component);
            for (int k = 0; k < n; k++)
                out[e * (uint64_t)n + (uint64_t)k] = read_component(vp + (uint64_t)j * elem + (uint64_t)k * (uint64_t)cs, a->component, a->normalized);
        }
    }
}

// An index accessor (unsigned scalars, no stride) as 32-bit values, sparse substitution included.
void gltf_read_indices(const gltf_doc *d, const gltf_accessor *a, uint32_t *out)
{
    int cs = gltf_component_size(a->component);
    if (a->view >= 0) {
        const uint8_t *base = view_data(d, a->view) + a->offset;
        for (uint64_t e = 0; e < a->count; e++) out[e] = (uint32_t)gltf_read_uint(base + e * (uint64_t)cs, a->component);
    } else {
        memset(out, 0, (size_t)a->count * sizeof *out);
    }
    if (a->sparse) {
        const uint8_t *ip = view_data(d, a->sparse_indices_view) + a->sparse_indices_offset;
        const uint8_t *vp = view_data(d, a->sparse_values_view) + a->sparse_values_offset;
        int ics = gltf_component_size(a->sparse_indices_component);
        for (int64_t j = 0; j < a->sparse_count; j++)
            out[gltf_read_uint(ip + (uint64_t)j * (uint64_t)ics, a->sparse_indices_component)] =
                (uint32_t)gltf_read_uint(vp + (uint64_t)j * (uint64_t)cs, a->component);
    }
}
