// PRT relighting (Sloan, Kautz & Snyder 2002; src/prt/prt.h has the formulas): the bake mesh of a prt_data drawn with
// its transport against the environment's SH lighting vector. Per-vertex shading: a compute pass forms D = l . T
// (and the glossy S towards the camera) per vertex, the draw interpolates them (Gouraud) and applies the albedo and
// base colour texture per pixel. Per-pixel shading: the draw interpolates the three vertices' transport with the
// pixel's barycentrics and takes the dot product in the fragment shader (glossy: the transferred coefficients
// M l, evaluated in each pixel's view direction). The environment is the background, as in every method.
//
// Lighting: the coefficients come from the GPU SH projection of the map (passes/sh_project.h), scaled, rotated with
// the environment's rotation (sh_rotation_apply: the map is never re-projected) and windowed (sh.h windows).
#pragma once
#include "passes/camera.h"
#include "passes/environment.h"
#include "passes/gpu_scene.h"
#include "passes/sh_project.h"
#include "prt/prt.h"

#define PRT_SCOPES(X)                                                                                     \
    X(PRT_SHADE, "prt.shade")                                                                             \
    X(PRT_DRAW, "prt.draw")
#define X_ENUM(id, name) id,
enum { PRT_SCOPES(X_ENUM) PRT_SCOPE_COUNT };
#undef X_ENUM
extern const char *const prt_scope_names[PRT_SCOPE_COUNT];

#define PRT_RENDER_MAX_TERMS 100u // the lighting block's coefficients (shared.h prt_render_params.light)

typedef enum prt_shading { PRT_SHADING_VERTEX, PRT_SHADING_PIXEL } prt_shading;
const char *prt_shading_name(prt_shading s);

typedef struct prt_render_settings {
    uint32_t width, height;
    prt_shading shading;
    int order;                 // 0 = the data's order; otherwise <= it (the first L^2 coefficients are used)
    uint32_t timer_slots;      // frames in flight (viewer 2, offscreen 1)
    bool light_only;           // the environment's light only: no background (cleared to 0), no emission, unlit
                               // surfaces black; what another method adds to its own image (render --method rsm)
    bool gltf;                 // glossy transport of the glTF BRDF (prt/prt_glossy_gltf.h): the matrix holds the whole
                               // BRDF with the vertex's base colour, so L = sum_j c_j Y_j(o) (+ emission)
} prt_render_settings;

typedef struct prt_renderer {
    prt_render_settings settings;
    int data_order;            // order of the uploaded transport (its stride)
    uint32_t channels;
    bool glossy;
    uint32_t vertex_count, index_count, surface_count;
    scene_surface *surfaces;   // copy of the bake mesh's surfaces (draw ranges and materials)
    gpu_buffer positions, normals, texcoords, colors, indices, vertex_data; // bake mesh
    gpu_buffer transport, glossy_transport, shaded, params, sh_table, frame_ubo;
    gpu_pipeline shade, draw_vertex[2], draw_pixel[2], background; // [double-sided]
    gpu_image hdr, depth;
    gpu_timer timer;
    sh_coeffs light;           // the lighting vector in use (world frame)
    uint32_t terms;            // > 0: a basis other than SH, K coefficients per vertex (prt_renderer_create_terms)
    double term_light[PRT_RENDER_MAX_TERMS][3];
} prt_renderer;

// Uploads the bake mesh and transport of d (which may be freed afterwards) and makes the pipelines.
bn_result prt_renderer_create(gpu_context *ctx, const prt_data *d, const prt_render_settings *s, prt_renderer *out);
void prt_renderer_destroy(gpu_context *ctx, prt_renderer *r);
bn_result prt_renderer_resize(gpu_context *ctx, prt_renderer *r, uint32_t width, uint32_t height);
// Switches shading or order without a re-bake (pipelines are remade for the order; order <= the data's).
bn_result prt_renderer_configure(gpu_context *ctx, prt_renderer *r, prt_shading shading, int order);
// The lighting vector (radiance coefficients in the world frame, of any order >= the renderer's; the rest is unused).
void prt_renderer_set_lighting(prt_renderer *r, const sh_coeffs *light);
// Records one frame; the result is r->hdr in SHADER_READ_ONLY layout. Call gpu_timer_frame_begin(r->timer) first.
void prt_record(gpu_context *ctx, VkCommandBuffer cmd, prt_renderer *r, const gpu_scene *g, const gpu_environment *env,
                const render_camera *cam);
// The parts another basis's relighting shares (prt_haar_render.h), so that its mesh, draws, albedo, textures and
// background are the SH renderer's: a renderer of the bake mesh m without SH transport (vertex shading, order 1:
// `shaded` holds D and S per vertex, PRT_SHADED_STRIDE(0, 1)), and prt_record with the shading dispatch replaced
// by `shade`, which must write D (and S) of every vertex into r->shaded with compute shaders (the barriers around
// it and the prt.shade scope are prt_record's).
bn_result prt_renderer_create_mesh(gpu_context *ctx, const prt_mesh *m, const prt_render_settings *s, prt_renderer *out);
// The same with the glossy layout of `order` (PRT_SHADED_STRIDE(1, order): D, S and the L^2 transferred
// coefficients per vertex) and the glossy surface response in the draws (vertex shading; prt_cpca_render.h).
bn_result prt_renderer_create_mesh_glossy(gpu_context *ctx, const prt_mesh *m, int order, const prt_render_settings *s, prt_renderer *out);
typedef void (*prt_shade_fn)(gpu_context *ctx, VkCommandBuffer cmd, prt_renderer *r, void *user);
void prt_record_shaded_by(gpu_context *ctx, VkCommandBuffer cmd, prt_renderer *r, const gpu_scene *g, const gpu_environment *env,
                          const render_camera *cam, prt_shade_fn shade, void *user);
// Another basis's diffuse transport (prt/prt_dense.h: PC and SG): `terms` K (1..PRT_RENDER_MAX_TERMS) one-channel
// coefficients per vertex of mesh m (rows: vertex_count x K), relit by the same shading pass as SH, D = sum_k l_k
// r_k (shaders/prt_shade.comp with TERMS = K), its lighting from prt_renderer_set_terms_lighting (K x 3 doubles,
// the basis's coefficients of the radiance). Vertex shading only (else one error line, BN_EINPUT); no glossy.
bn_result prt_renderer_create_terms(gpu_context *ctx, const prt_mesh *m, uint32_t terms, const float *rows, const prt_render_settings *s,
                                    prt_renderer *out);
void prt_renderer_set_terms_lighting(prt_renderer *r, const double *light);
// Reads the per-vertex D (rgb, 3 floats per vertex) of the last frame (tests): valid after its submission completed.
bn_result prt_renderer_read_diffuse(gpu_context *ctx, const prt_renderer *r, float *rgb);

// The environment's lighting vector in its own frame: the GPU projection of env->latlong at `order`, times
// env->scale. Zero when there is no map.
bn_result prt_lighting_project(gpu_context *ctx, const gpu_environment *env, int order, sh_coeffs *out);
// World-frame lighting from the map-frame coefficients: rotated by `rotation` (sh.h convention: world direction =
// rotation * map direction) and windowed.
void prt_lighting_prepare(const sh_coeffs *map_frame, const double rotation[3][3], const sh_window *window, sh_coeffs *out);
