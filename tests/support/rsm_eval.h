// Measuring the RSM renderer against the CPU reference (rsm_reference.h): one frame rendered and read back,
// the Cornell-box regions (floor, ceiling, walls, boxes), and error metrics per region. Shared by the tests
// (tests/test_rsm*.c) and the benchmark suite (bench/suite_rsm.c), so both report the same numbers. A test bed, not
// part of the product: tests/support/ is the bn_test_support library, which the tests and the benchmark link.
#pragma once
#include "passes/rsm.h"
#include "support/rsm_reference.h"

typedef enum rsm_region {
    RSM_REGION_FLOOR,
    RSM_REGION_CEILING,
    RSM_REGION_WALLS,
    RSM_REGION_BOXES,
    RSM_REGION_OTHER,
    RSM_REGION_ALL,
    RSM_REGION_COUNT
} rsm_region;
extern const char *const rsm_region_names[RSM_REGION_COUNT];
// By the material's name, else the surface's (built-in "floor", "back", "short_box"...; the shared box's
// materials "floor", "leftWall", "shortBox"..., and "test_img", the front face of its tall block):
// "floor", "ceiling", "wall"/"back"/"left"/"right", "box"/"test_img".
rsm_region rsm_region_of_surface(const scene *s, int surface);

// One frame read back: final and indirect radiance, the foundation's output (direct), the camera G-buffer.
typedef struct rsm_frame {
    uint32_t width, height;
    float *final, *indirect, *direct, *position, *normal, *albedo; // 4 floats per pixel each
    double recomputed_fraction;
    double wall_ms;            // submit to fence
} rsm_frame;
// Records one full frame of r (rsm_frame_begin, rsm_record), submits, waits, collects and reads back.
bn_result rsm_frame_render(gpu_context *ctx, rsm_renderer *r, gpu_scene *g, const gpu_environment *env,
                           const render_camera *cam, rsm_frame *out);
void rsm_frame_free(rsm_frame *f);
// Reads back RSM layer `layer` (for rsm_gather_cpu and the flux checks); position/normal_flux are allocated.
bn_result rsm_layer_read(gpu_context *ctx, rsm_renderer *r, uint32_t layer, rsm_layer_cpu *out);
void rsm_layer_free(rsm_layer_cpu *m);

// Per region: relative L1 error of the indirect radiance, sum |L_gpu - L_ref| / sum L_ref over pixels and
// channels, with L_ref = K rho / pi E_ref; relative RMS error sqrt(mean (L_gpu - L_ref)^2) / mean L_ref (per
// channel, pooled); the largest ratio L_gpu / L_ref on pixels with L_ref above 5 % of the region's mean; and the
// number of compared pixels. A pixel is compared when the reference sees a surface there and the GPU G-buffer's
// position agrees with the reference's ray hit to 1e-3 of the camera distance and its normal to 25 degrees
// (silhouette and edge pixels, where the two may see different surfaces, are left out).
// `mask` (optional) restricts the comparison to pixels where it is non-zero.
typedef struct rsm_error {
    double rel_l1[RSM_REGION_COUNT], rel_rms[RSM_REGION_COUNT], max_ratio[RSM_REGION_COUNT];
    double ref_mean[RSM_REGION_COUNT], gpu_mean[RSM_REGION_COUNT];
    uint32_t pixels[RSM_REGION_COUNT];
    uint32_t nonfinite;        // NaN or Inf anywhere in the frame's final or indirect image
} rsm_error;
void rsm_compare(const scene *s, const rsm_receivers *rcv, const double *E_ref, const rsm_frame *f, double K,
                 const uint8_t *mask, rsm_error *out);
// Frame-to-frame change of the indirect radiance on the pixels both frames cover (a static camera: every covered
// pixel is static): sqrt(mean (a - b)^2) / mean a, pooled over channels.
double rsm_flicker(const rsm_frame *a, const rsm_frame *b);
// The clean-image metric (docs/rsm.md, "Clean images"): the pixel-level relative RMS error of f's indirect layer
// against `converged` (the same renderer with every texel at F = 1: the estimator's limit, so what is left is the
// sampling, interpolation and filter error), sqrt(mean (f - c)^2) / mean c over the channels of the pixels both
// cover (= rsm_flicker(converged, f)).
double rsm_indirect_rel_rms(const rsm_frame *f, const rsm_frame *converged);
// Counts non-finite values in a frame's final and indirect images.
uint32_t rsm_frame_nonfinite(const rsm_frame *f);

// ---- test beds: a scene, its GPU side, and the reference on a grid of receiver pixels ---------------------------

// The shared Cornell box (../shared/data/cornell/cornell_box.gltf: an emissive quad, no punctual light) with the
// built-in box's spot light added: 20 cd, cones 30/55 degrees, 4 cm under the ceiling's centre, pointing down; and
// a camera like the built-in's (3.6 m in front of the box's centre, 40 degrees).
bn_result rsm_scene_shared_cornell(const char *path, scene *out);

typedef struct rsm_testbed {
    scene *s;                  // borrowed
    rt_bvh bvh;
    gpu_scene gs;
    gpu_environment env;
    image env_img;
    render_camera cam;
    rsm_receivers rcv;         // the receivers; rcv.surface = -1 except at one pixel per stride x stride cell
    uint32_t stride;           // the reference is computed at one pixel (hashed position) per stride x stride cell
    double cell_m;
    double *E_ref;             // 3 per pixel (0 off the grid)
    double ref_s;              // seconds the last reference took
    bool visibility;           // the reference tests the indirect segment's visibility (set it, then update the reference)
} rsm_testbed;
// Builds everything for scene s at w x h (the scene's first camera, or the default view) and computes the
// reference (cell_m, see rsm_reference_desc) at one pixel of every stride x stride cell. The scene's environment is loaded when it
// names one (256 wide). s must outlive the test bed.
bn_result rsm_testbed_init(rsm_testbed *t, gpu_context *ctx, scene *s, uint32_t w, uint32_t h, uint32_t stride, double cell_m);
// After the scene's lights changed: uploads nothing (the renderers re-read the scene), recomputes the reference.
bn_result rsm_testbed_update_reference(rsm_testbed *t);
void rsm_testbed_finish(rsm_testbed *t, gpu_context *ctx);

// ---- stability scenes (tests and benchmark) ----------------------------------------------------------------------
// Grazing light: a 4 x 4 m floor (albedo 0.7) and a 4 x 2 m wall behind it (z = -2, facing +Z, albedo 0.7), lit by a
// 10 lux directional light from +Z at `elevation_deg` above the horizon; camera in front, looking at the wall's foot.
// The floor is seen edge-on by the light: its RSM texels are long (area / sin(elevation)) and few.
void rsm_scene_grazing(scene *out, float elevation_deg);
// Thin geometry: a 4 x 4 m floor and a zero-thickness, double-sided 1.2 x 1 m panel ("thin_wall") standing on it at
// x = 0, a 20 cd spot at (-1.2, 1.4, 0.2) aimed at the panel's -X face; the camera looks at the panel's unlit +X face.
void rsm_scene_thin(scene *out);
// Receivers within `dist` metres of a triangle of another surface (near-contact corners and edges), by brute force
// (for small test scenes). Returns a mask of width*height bytes (free()), NULL when out of memory.
uint8_t *rsm_contact_mask(const scene *s, const rsm_receivers *rcv, double dist);
