// Environment maps. The canonical in-memory form is a lat-long (equirectangular) image:
//   u = 0.5 + atan2(x, -z) / (2 pi),  v = acos(y) / pi,  row 0 at the top (v = 0 is +Y, straight up),
// so the image centre (u = 0.5, v = 0.5) looks down -Z, u = 0.75 looks at +X, u = 0.25 at -X.
// Texel (i, j) of a W x H map covers u in [i/W, (i+1)/W], v in [j/H, (j+1)/H]; its centre direction is
// envmap_dir((i + 0.5) / W, (j + 0.5) / H). Texels hold radiance (linear, renderer units).
#pragma once
#include <stdbool.h>
#include <stdint.h>

#include "core/vmath.h"
#include "image/image.h"

vec3 envmap_dir(float u, float v);          // unit direction of lat-long coordinates
void envmap_uv(vec3 dir, float *u, float *v); // inverse; dir need not be unit
// Double-precision versions for reference code.
void envmap_dir_d(double u, double v, double dir[3]);
void envmap_uv_d(const double dir[3], double *u, double *v);

// Environment specs, accepted wherever the CLI takes --env MAP:
//   path.exr / path.hdr       a lat-long file
//   white[:V]                 constant radiance V (default 1): the furnace map
//   constant:R,G,B            constant colour
//   sky[:key=value,...]       analytic sky: sun=<angular diameter, degrees, 0 = no sun disk, default 0.53>,
//                             elev=<sun elevation, degrees, default 35>, azim=<degrees from -Z towards +X,
//                             default 30>, sunpower=<sun disk radiance scale>, ...
//   studio[:key=value,...]    dark room with a few rectangular area lights
// Generated maps are `width` x width/2 texels (0 = a default of 512). `out` is a lat-long image.
bn_result envmap_open(const char *spec, uint32_t width, image *out);
bool envmap_spec_is_generated(const char *spec);
// The sun of a sky spec (for scenes that add a matching directional light): unit direction towards the sun.
bool envmap_sky_sun_direction(const char *spec, vec3 *to_sun);
