// A small scene builder: materials, shapes, arbitrary indexed meshes, lights, cameras, environment; then
// scene_builder_finish() hands over a complete `scene` (bounds and content hash computed). The built-in scenes
// (builtin.c) are made with it, and so are the scenes of other modules' tests.
//
//     scene_builder b;
//     scene_builder_init(&b, "my-test");
//     scene_material m = scene_material_diffuse("white", 0.8f, 0.8f, 0.8f);
//     int white = scene_builder_add_material(&b, &m);
//     scene_builder_add_quad(&b, "floor", white, v3(-1, 0, 1), v3(2, 0, 0), v3(0, 0, -2), 1, 1); // normal +Y
//     scene_builder_add_uv_sphere(&b, "ball", white, m4_translate(v3(0, 0.5f, 0)), 0.5f, 32, 16);
//     scene_light l = scene_light_point("bulb", v3(0, 2, 0), 10.0f, v3(1, 1, 1));
//     scene_builder_add_light(&b, &l);
//     scene_camera c = scene_camera_look_at("cam", v3(0, 1, 3), v3(0, 0.5f, 0), v3(0, 1, 0), 0.7f, 0.05f, 50);
//     scene_builder_add_camera(&b, &c);
//     scene s;
//     scene_builder_finish(&b, &s); // ... scene_free(&s)
//
// Conventions, the same as for loaded files (scene.h): world space is glTF's (+Y up, right-handed, metres);
// each shape becomes one scene_surface with its own vertices; front faces are counter-clockwise seen from the
// side the normal points to; a shape placed by a transform has its positions transformed by it, its normals by
// the inverse transpose (renormalised), and its winding flipped when the transform mirrors (det < 0), exactly
// as the glTF loader treats a node's world matrix. Texture coordinates follow glTF (v = 0 at the image's top).
// Colours (COLOR_0) are 1. Units of lights are glTF's: candela (lm/sr) for point and spot, lux (lm/m^2) for
// directional.
//
// The builder is for scenes made by code: invalid arguments (an index out of range, a material that does not
// exist, a zero-length direction) are programming errors and abort with BN_CHECK; allocations abort on failure.
#pragma once
#include <stdint.h>

#include "core/vmath.h"
#include "scene/scene.h"

typedef struct scene_builder {
    scene s;                                  // the scene being built (owned until finish)
    uint32_t vertex_cap, index_cap, surface_cap, material_cap, light_cap, camera_cap;
} scene_builder;

void scene_builder_init(scene_builder *b, const char *name);
// Moves the scene into *out (bounds and content_hash computed) and leaves the builder empty (re-init to reuse).
// Checks that every surface's material exists.
void scene_builder_finish(scene_builder *b, scene *out);
void scene_builder_discard(scene_builder *b); // frees everything without producing a scene

// A Lambertian-looking glTF material: base colour (r, g, b, 1), metallic 0, roughness 1, no emission, opaque,
// single-sided, no textures.
scene_material scene_material_diffuse(const char *name, float r, float g, float b);
int scene_builder_add_material(scene_builder *b, const scene_material *m); // returns its index

// --- geometry: each call adds one surface and returns its index -------------------------------------------------

// A planar parallelogram corner + s*edge_u + t*edge_v (s, t in [0, 1]), split into nu x nv cells (2 triangles
// each, (nu+1)(nv+1) vertices). Front face (and normal) = normalize(edge_u x edge_v). Texcoords (s, 1 - t).
// Area = |edge_u x edge_v|.
int scene_builder_add_quad(scene_builder *b, const char *name, int material, vec3 corner, vec3 edge_u, vec3 edge_v,
                           uint32_t nu, uint32_t nv);

// An axis-aligned box of extents `size`, centred on the origin, then placed by `transform`: 6 faces of 4
// vertices with flat outward normals (24 vertices, 12 triangles). Area = 2 (xy + yz + zx) before transforming.
int scene_builder_add_box(scene_builder *b, const char *name, int material, mat4 transform, vec3 size);

// A UV sphere of `radius` centred on the origin, placed by `transform`: `segments` (>= 3) around +Y, `rings`
// (>= 2) from pole to pole; (segments + 1)(rings + 1) vertices (seams and poles duplicated so texcoords
// u = phi / 2pi, v = theta / pi are continuous), 2 segments (rings - 1) triangles. Normals are the exact sphere
// normals. Every band is made of planar isosceles trapezoids, so its area has the closed form of
// scene_uv_sphere_area() (tends to 4 pi r^2).
int scene_builder_add_uv_sphere(scene_builder *b, const char *name, int material, mat4 transform, float radius,
                                uint32_t segments, uint32_t rings);
double scene_uv_sphere_area(double radius, uint32_t segments, uint32_t rings);

// A torus around the +Y axis: tube centre circle of radius `major` in the XZ plane, tube radius `minor` (< major),
// `seg_major` x `seg_minor` cells, (seg_major + 1)(seg_minor + 1) vertices; exact torus normals; placed by
// `transform`. Area: scene_torus_area() (planar trapezoids again; tends to 4 pi^2 major minor).
int scene_builder_add_torus(scene_builder *b, const char *name, int material, mat4 transform, float major, float minor,
                            uint32_t seg_major, uint32_t seg_minor);
double scene_torus_area(double major, double minor, uint32_t seg_major, uint32_t seg_minor);

// A (p, q) torus knot as a tube: spine c(t) = scale * ((2 + cos qt) cos pt, -sin qt, (2 + cos qt) sin pt)
// (p turns around +Y, q through the hole; the knot lies around the XZ plane, |c| <= 3 scale), swept by a circle of
// radius `tube` in the plane normal to c'(t), with a rotation-minimising frame (double reflection, Wang et al.
// 2008) whose twist is spread evenly so that the tube closes. `segments` x `sides` vertices (the tube is closed
// in both directions, no duplicated seam), 2 segments sides triangles; exact tube normals (a tube's normal at
// c(t) + tube n is n). Placed by `transform`. Strong self-occlusion and concavities: a PRT test object.
int scene_builder_add_torus_knot(scene_builder *b, const char *name, int material, mat4 transform, int p, int q,
                                 float scale, float tube, uint32_t segments, uint32_t sides);

// Any indexed triangle mesh: vertex_count vertices (positions 3 floats each; normals 3 floats or NULL = generated,
// area-weighted, after transforming; texcoords 2 floats or NULL = 0), index_count (multiple of 3) local indices
// into them, counter-clockwise front faces; placed by `transform`.
int scene_builder_add_mesh(scene_builder *b, const char *name, int material, const float *positions, const float *normals,
                           const float *texcoords, uint32_t vertex_count, const uint32_t *indices, uint32_t index_count,
                           mat4 transform);

// --- lights, cameras, environment ---------------------------------------------------------------------------------

// direction: where the light travels (normalised here). Cone angles in radians from the axis,
// 0 <= inner < outer <= pi/2 (glTF KHR_lights_punctual).
scene_light scene_light_spot(const char *name, vec3 position, vec3 direction, float intensity_cd, float inner_cone,
                             float outer_cone, vec3 color);
scene_light scene_light_point(const char *name, vec3 position, float intensity_cd, vec3 color);
scene_light scene_light_directional(const char *name, vec3 direction, float illuminance_lux, vec3 color);
void scene_builder_add_light(scene_builder *b, const scene_light *l); // checks the conventions above

// A perspective camera at `eye` looking at `target` (its -Z), `up` giving its +Y; yfov in radians;
// zfar 0 = infinite; aspect 0 (the image's).
scene_camera scene_camera_look_at(const char *name, vec3 eye, vec3 target, vec3 up, float yfov, float znear, float zfar);
void scene_builder_add_camera(scene_builder *b, const scene_camera *c);

// The environment spec the scene is meant to be seen under (image/envmap.h syntax), "" = none.
void scene_builder_set_environment(scene_builder *b, const char *spec);
