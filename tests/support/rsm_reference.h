// An independent CPU reference for what RSM approximates: one diffuse bounce of the spot and directional lights,
// the direct light on the reflecting surfaces WITH shadows (rays through the CPU BVH), the indirect segment's
// visibility ignored (or, optionally, tested: the "one bounce" indirect light a path tracer computes), in double
// precision by dense quadrature over the scene's surfaces:
//
//   E(x, n) = sum over quadrature cells c of  L_c cos(theta_x) cos(theta_c) / |x - y_c|^2 * A_c,
//   L_c = rho_c / pi * E_direct(y_c)  (Lambertian reflectors; the side of the cell that faces x),
//
// with every scene triangle cut into sub-triangles of edge <= cell_m (a regular barycentric grid) and, for each
// receiver, cells closer than near_factor times their size split recursively into four (up to max_depth levels),
// each new cell with its own E_direct (shadow ray): the kernel's near-contact peak is resolved instead of
// clamped. Its error (docs/rsm.md; test_rsm_reference.c): against Lambert's closed form for a uniformly lit
// polygon, and against itself at half the cell size on the Cornell box.
//
// The lights are the ones RSM handles: the first RSM_MAX_LIGHTS punctual lights (spot, directional, point).
// Albedo is the material's base colour factor (textures are not sampled: the test scenes have none); unlit
// materials neither reflect nor receive.
#pragma once
#include "rt/bvh.h"
#include "scene/scene.h"
#include "passes/camera.h"

typedef struct rsm_reference_desc {
    const scene *scene;
    const rt_bvh *bvh;        // of the same scene (rt_bvh_init_scene)
    double cell_m;            // largest edge of a quadrature triangle, metres (default 0.03)
    double near_factor;       // split cells nearer than near_factor * their edge (default 5)
    int max_depth;            // most splitting levels per receiver (default 8)
    uint32_t threads;         // default 2
    bool visibility;          // test visibility between receiver and cell (default false: RSM's approximation)
} rsm_reference_desc;

typedef struct rsm_reference {
    rsm_reference_desc desc;
    size_t count;             // cells that reflect light (the others are dropped)
    double *tri;              // 9 per cell: vertices a, b, c
    double *normal;           // 3 per cell: unit front normal
    double *centroid;         // 3 per cell
    double *area;             // 1 per cell
    double *edge_len;         // 1 per cell: longest edge
    double *radiance;         // 6 per cell: front rgb, back rgb (back only for double-sided materials)
    double *albedo;           // 3 per cell (for the refined cells' radiance)
    uint8_t *double_sided;
    double edge;              // the cells' typical edge (sqrt(2 * mean area))
    uint32_t light_count;
    scene_light lights[RSM_MAX_LIGHTS];
    double reflected_flux[3]; // total flux the cells reflect (sum L pi A over both sides), lm
} rsm_reference;

bn_result rsm_reference_init(rsm_reference *ref, const rsm_reference_desc *desc);
void rsm_reference_finish(rsm_reference *ref);
// Direct irradiance (lux) at y with normal n from the reference's lights, with shadow rays (lights.glsl's formulas).
void rsm_reference_direct(const rsm_reference *ref, const double y[3], const double n[3], double E[3]);
// One-bounce indirect irradiance (lux) at x with unit normal n.
void rsm_reference_irradiance(const rsm_reference *ref, const double x[3], const double n[3], double E[3]);
// A glossy receiver (RSM's --brdf gltf, docs/rsm.md "Glossy receivers"): the glTF material's factors and the unit
// direction towards the viewer. The reflectors stay Lambertian (the cells' radiance), as RSM's texels.
typedef struct rsm_reference_gltf {
    double base[3];
    float metallic, roughness;
    double view[3];
} rsm_reference_gltf;
// The one-bounce indirect radiance towards the viewer at x (unit normal n): every cell's radiance times
// f(l, v) cos / |x - y|^2 A (brdf_gltf.h's f, isotropic); g NULL: the irradiance (rsm_reference_irradiance).
void rsm_reference_radiance_gltf(const rsm_reference *ref, const double x[3], const double n[3], const rsm_reference_gltf *g,
                                 double E[3]);

// Receivers: what a camera sees, by ray casting through the pixel centres (camera.h's convention) with the BVH,
// so that the reference depends on no GPU output. Normal = geometric normal facing the camera. Hits within 1e-5
// (barycentric) of a triangle's boundary are left out (surface -1): on an edge where surfaces meet, the
// integrand's value is not its limit.
typedef struct rsm_receivers {
    uint32_t width, height;
    double *position, *normal;   // 3 per pixel
    int32_t *surface;            // scene surface per pixel, -1 = nothing (or an unlit material)
    double camera[3];            // the camera's position
} rsm_receivers;
bn_result rsm_receivers_from_camera(const scene *s, const rt_bvh *bvh, const render_camera *cam, rsm_receivers *out);
void rsm_receivers_free(rsm_receivers *r);
// The reference irradiance at every receiver (3 doubles per pixel, 0 where there is none), on desc.threads
// threads, with progress on a terminal.
bn_result rsm_reference_image(const rsm_reference *ref, const rsm_receivers *rcv, double *E);
// Surface of a scene triangle (prim = global triangle index).
int rsm_surface_of_prim(const scene *s, uint32_t prim);
