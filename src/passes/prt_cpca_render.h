// PRT relighting from the clustered-PCA form of the transport (prt/prt_cpca.h; Sloan, Hall, Hart & Snyder 2003),
// on the GPU: per frame a compute pass projects every cluster's mean and basis vectors onto the lighting
// (shaders/prt_cpca_project.comp), a second forms each vertex's D (and, glossy, its transferred coefficients and S
// towards the camera) from its cluster's projections and its n' weights (shaders/prt_cpca_shade.comp); the draws,
// albedo, textures and background are the SH renderer's (prt_record_shaded_by). Vertex shading only.
#pragma once
#include "passes/prt_render.h"
#include "prt/prt_cpca.h"

typedef struct prt_cpca_renderer {
    prt_renderer base;          // the mesh, draws and `shaded` (glossy layout for glossy transport)
    prt_cpca_layout layout;
    uint32_t clusters, vectors;
    bool q16;                   // the 16-bit form: `cluster` holds the packed records, `weights` the scales
    gpu_buffer light, vectors_buf, proj, cluster, weights;
    gpu_pipeline project, shade;
    float light_rgb[PRT_RENDER_MAX_TERMS][4];
} prt_cpca_renderer;

// The mesh m (of the bake c was made from, its vertex order) with c's compressed transport of layout `lay`; order
// is sqrt(lay->terms). q16 (NULL: c's u32 clusters and f32 weights) is c's 16-bit form (prt_cpca_quantize), which
// the GPU then holds instead. Vertex shading only (else one error line, BN_EINPUT).
bn_result prt_cpca_renderer_create(gpu_context *ctx, const prt_mesh *m, const prt_cpca *c, const prt_cpca_q16 *q16, const prt_cpca_layout *lay,
                                   const prt_render_settings *s, prt_cpca_renderer *out);
void prt_cpca_renderer_destroy(gpu_context *ctx, prt_cpca_renderer *r);
// The lighting's first lay->terms SH coefficients (world frame).
void prt_cpca_renderer_set_lighting(prt_cpca_renderer *r, const sh_coeffs *light);
// Records one frame (the result in r->base.hdr). Call gpu_timer_frame_begin(r->base.timer) first.
void prt_cpca_record(gpu_context *ctx, VkCommandBuffer cmd, prt_cpca_renderer *r, const gpu_scene *g, const gpu_environment *env,
                     const render_camera *cam);
