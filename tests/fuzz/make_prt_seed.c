// Writes the PRT cache seeds of fuzz_prt_cache into a folder: small, valid caches of one triangle (order 2,
// unshadowed f32; order 2, interreflected f16, 3 channels; glossy order 1). They are the project's own files
// (tests/fuzz/regress/prt_cache/seed-*.prt were made with it: `make_prt_seed tests/fuzz/regress/prt_cache`).
#include <stdio.h>
#include <string.h>

#include "prt/prt.h"

static int write_seed(const char *dir, const char *name, prt_transport t, int order, int bounces, prt_encoding enc)
{
    static const float pos[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0}, nrm[9] = {0, 0, 1, 0, 0, 1, 0, 0, 1};
    static const float uv[6] = {0, 0, 1, 0, 0, 1}, col[12] = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1};
    static const uint32_t idx[3] = {0, 1, 2};
    prt_data d;
    memset(&d, 0, sizeof d);
    prt_settings_default(&d.settings, t);
    d.settings.order = order, d.settings.bounces = bounces, d.settings.encoding = enc, d.settings.rays = 16;
    d.channels = prt_channels(&d.settings);
    d.scene_hash = 0x0123456789abcdefull;
    prt_mesh *m = &d.mesh;
    scene_surface surf;
    memset(&surf, 0, sizeof surf);
    snprintf(surf.name, sizeof surf.name, "triangle");
    surf.index_count = 3, surf.vertex_count = 3, surf.material = 1;
    m->vertex_count = 3, m->index_count = 3, m->surface_count = 1;
    m->positions = (float *)pos, m->normals = (float *)nrm, m->texcoords = (float *)uv, m->colors = (float *)col;
    m->indices = (uint32_t *)idx, m->surfaces = &surf;
    if (prt_data_alloc(&d)) return 1;
    size_t nd = 3 * prt_diffuse_floats(order, d.channels);
    for (size_t i = 0; i < nd; i++) d.diffuse[i] = 0.25f / (float)(1 + i);
    if (d.glossy)
        for (size_t i = 0; i < 3 * prt_glossy_floats(order, d.channels); i++) d.glossy[i] = 0.125f;
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    bn_result r = prt_cache_write(path, &d, true);
    free(d.diffuse), free(d.glossy);
    return r != BN_OK;
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: make_prt_seed FOLDER\n");
        return 2;
    }
    return write_seed(argv[1], "seed-unshadowed-f32.prt", PRT_UNSHADOWED, 2, 0, PRT_ENCODING_F32) |
           write_seed(argv[1], "seed-interreflected-f16.prt", PRT_INTERREFLECTED, 2, 1, PRT_ENCODING_F16) |
           write_seed(argv[1], "seed-glossy.prt", PRT_GLOSSY, 1, 0, PRT_ENCODING_F32);
}
