// Cube maps, in the world frame of the project (glTF: +Y up, right-handed), double-precision CPU code.
//
// Storage: the six faces stacked vertically in one RGBA float image of N x 6N texels, face f in rows
// [f N, (f+1) N), in the order +X, -X, +Y, -Y, +Z, -Z (= Vulkan cube layers 0..5). Within a face, texel
// (x, y) covers s in [x/N, (x+1)/N], t in [y/N, (y+1)/N], row 0 (t = 0) at the top.
//
// Face orientation = the Vulkan/OpenGL/D3D cube map rule (Vulkan spec, "Cube Map Face Selection"), applied to
// the WORLD direction d, so `texture(samplerCube, d)` on a cube image made from these faces returns the texel
// this code assigns to d. The face is the axis of largest |d| (ties: X before Y before Z), and
//   s = (sc / |ma| + 1) / 2,  t = (tc / |ma| + 1) / 2  with
//   face  ma   sc   tc        s grows towards   t grows (down) towards
//   +X    +x   -z   -y        -Z                -Y
//   -X    -x   +z   -y        +Z                -Y
//   +Y    +y   +x   +z        +X                +Z
//   -Y    -y   +x   -z        +X                -Z
//   +Z    +z   +x   -y        +X                -Y
//   -Z    -z   -x   -y        -X                -Y
// This rule was made for a left-handed world, so in our right-handed world each face, seen from inside the
// cube, is the MIRROR image of the view in that direction (looking at +X with +Y up, +Z is on the right, but s
// grows towards -Z). Loaders below convert every file convention into this one. See docs/images.md.
#pragma once
#include <stdbool.h>
#include <stdint.h>

#include "core/log.h"
#include "image/image.h"

typedef enum cube_face { CUBE_POS_X, CUBE_NEG_X, CUBE_POS_Y, CUBE_NEG_Y, CUBE_POS_Z, CUBE_NEG_Z } cube_face;

typedef struct cubemap {
    uint32_t size; // N: texels per face side
    image faces;   // N x 6N, faces stacked in cube_face order
} cubemap;

bn_result cubemap_alloc(cubemap *c, uint32_t size, const char *what); // zeros; size 1..IMAGE_MAX_DIM/6
void cubemap_free(cubemap *c);
static inline float *cubemap_at(const cubemap *c, int face, uint32_t x, uint32_t y)
{
    return image_at(&c->faces, x, (uint32_t)face * c->size + y);
}

// Direction -> face and (s, t) in [0, 1]; dir need not be unit (must not be zero).
int cubemap_face_st_d(const double dir[3], double *s, double *t);
// Face and (s, t) -> unit direction. (s, t) outside [0, 1] continue the face's plane (used at seams).
void cubemap_dir_d(int face, double s, double t, double dir[3]);
// Unit direction through the centre of texel (x, y) of `face` on an N-texel face.
void cubemap_texel_dir_d(uint32_t size, int face, uint32_t x, uint32_t y, double dir[3]);
// Exact solid angle of texel (x, y) (the same on every face): with face coordinates a = 2s - 1, b = 2t - 1,
//   Omega = A(a0, b0) - A(a0, b1) - A(a1, b0) + A(a1, b1),  A(a, b) = atan2(a b, sqrt(a^2 + b^2 + 1))
// (formulas.md 3.4; A is the antiderivative of the gnomonic area element (1 + a^2 + b^2)^(-3/2)).
// The 6 N^2 texels sum to 4 pi.
double cubemap_texel_solid_angle_sr(uint32_t size, uint32_t x, uint32_t y);

// Bilinear lookup by direction, seam-aware: a tap that falls off its face (the texel centre continued half a
// texel past the edge in the face's plane) takes the bilinear value of the neighbouring face at that
// direction. RGBA out.
void cubemap_sample_d(const cubemap *c, const double dir[3], double rgba[4]);
// Bilinear lookup in a lat-long map (envmap.h convention), seam-aware across u = 0/1 and over the poles.
void latlong_sample_d(const image *ll, const double dir[3], double rgba[4]);

// Resampling in double precision. Each output texel is the solid-angle-weighted mean of k x k bilinear
// lookups spread over it, k = ceil(source texel density / target density) (1..8), so shrinking does not alias.
bn_result cubemap_from_latlong(const image *ll, uint32_t size, cubemap *out);
// The same with k given (>= 1) and the kernel: the box above (tent false) or a tent 2 texels wide (tent true: 2k x 2k
// lookups over the 2 x 2 texels around each texel, weighted by the area element and 1 - |offset| per axis, offsets
// in texels from the texel centre; s, t outside [0, 1] continue the face's plane). The twin of
// cube_convert_record_kernel (passes/cube_convert.h).
bn_result cubemap_from_latlong_kernel(const image *ll, uint32_t size, int k, bool tent, cubemap *out);
// width 0 = 4N (lat-long texels as wide as cube texels at the face centres); height = width / 2.
bn_result cubemap_to_latlong(const cubemap *c, uint32_t width, image *out);

// ---- file conventions -> ours ----------------------------------------------------------------------------------
// Six face images in a folder, three.js naming (px, nx, py, ny, pz, nz or posx .. negz; .hdr or .exr). three.js
// uploads them as GL cube faces and samples with (-x, y, z) (flipEnvMap = -1 for CubeTexture), so that in its
// right-handed world they show the unmirrored view; we reproduce exactly what three.js shows in each world
// direction: our face +X = file nx mirrored left-right, -X = px mirrored, and +Y, -Y, +Z, -Z = py, ny, pz, nz
// each mirrored left-right.
bn_result cubemap_load_faces(const char *folder, cubemap *out);
// One image holding an unfolded cube as a cross, every face an unmirrored view from inside (as photographed
// probes are): horizontal 4N x 3N
//          [+Y]
//     [-X] [-Z] [+X] [+Z]
//          [-Y]
// vertical 3N x 4N: +Y / -X -Z +X / -Y / +Z upside down. The centre face is the view straight ahead of a glTF
// camera (-Z), as the centre of our lat-long maps is. (Tools that label the centre "+Z" work in a left-handed
// world; mirrored into ours it is -Z.) `what` names the source in messages.
bn_result cubemap_from_cross(const image *img, const char *what, cubemap *out);
// An OpenEXR `envmap` cube (ImfEnvmap.h): N x 6N, faces +X, -X, +Y, -Y, +Z, -Z from the top, OpenEXR's own
// per-face orientation, texel centres spanning the face edge to edge ("pixel 0 looks along the face edge",
// positionInFace / (N - 1)). Resampled onto our texel centres (bilinear inside each face).
bn_result cubemap_from_openexr(const image *img, const char *what, cubemap *out);
// Any cube source: a folder of faces, an EXR with envmap = cube, or a 4:3 / 3:4 cross image.
bn_result cubemap_load(const char *path, cubemap *out);
