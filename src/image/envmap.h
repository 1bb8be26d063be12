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
// Exact solid angle of a texel in row `row` of a W x H map: (2 pi / W)(cos(pi row / H) - cos(pi (row+1) / H)).
double envmap_texel_solid_angle_sr(uint32_t width, uint32_t height, uint32_t row);

// Environment specs, accepted wherever the CLI takes --env MAP (docs/images.md has every key and default):
//   path.exr / path.hdr       a lat-long file (2:1); an EXR with the `envmap` attribute is converted from
//                             OpenEXR's conventions (latlong or cube); a 4:3 / 3:4 image is a cube cross
//   folder/                   six cube faces px, nx, py, ny, pz, nz (.hdr/.exr, three.js convention)
//   white[:V]                 constant radiance V (default 1): the furnace map
//   constant:R,G,B            constant colour
//   sky[:key=value,...]       analytic sky (envmap_sky below): sun=<angular diameter, degrees, 0 = no sun disk,
//                             default 0.53>, elev=<sun elevation, degrees, 0..90, default 35>,
//                             azim=<degrees from -Z towards +X, default 30>, illum=<sun illuminance at normal
//                             incidence, default 10>, sky=<sky dome scale, default 1>, ground=<ground scale,
//                             default 1>
//   studio[:key=value,...]    dark room with three rectangular area lights (envmap_studio below): key=, fill=,
//                             rim= (radiance of each light), room= (radiance of the room)
// Generated maps are `width` x width/2 texels (0 = a default of 512; even, 4 .. IMAGE_MAX_DIM). Cube inputs
// are converted to a lat-long of `width` (0 = 4 x the face size); lat-long files keep their size. `out` is a
// lat-long image. Bad specs (unknown key, bad value, missing file) log one line and return BN_EINPUT.
// A generator name wins over a file of the same name (write ./sky for the file).
bn_result envmap_open(const char *spec, uint32_t width, image *out);
bool envmap_spec_is_generated(const char *spec);
// envmap_open's decisions for an image already loaded from `spec` (which it takes over and frees), so that a caller
// that looked at the file first does not load it (and warn about it) twice.
bn_result envmap_from_image(image *loaded, const image_load_info *info, const char *spec, uint32_t width, image *out);
// A spec that is neither a generated map nor an existing path (a typo such as "studo"): one line naming it and
// listing the generated maps, BN_EINPUT. BN_OK otherwise (the readers report any other problem with the file).
bn_result envmap_check_spec(const char *spec);
// The sun of a sky spec (for scenes that add a matching directional light): unit direction towards the sun.
// False (nothing logged) when `spec` is not a valid sky spec.
bool envmap_sky_sun_direction(const char *spec, vec3 *to_sun);

// ---- the generators ---------------------------------------------------------------------------------------------
// Analytic sky (docs/images.md "Sky"). With y = d.y:
//   sky dome (y >= 0):  L_sky(d) = sky * (C_h + (C_z - C_h) sqrt(y)),  C_z = (0.20, 0.38, 0.85) at the zenith,
//                       C_h = (0.75, 0.85, 1.00) at the horizon;
//   ground (y < 0):     L_ground = ground * (0.30, 0.27, 0.24);
//   horizon:            blended with smoothstep over |y| < 0.02 (about 1.15 degrees);
//   sun disk:           angular diameter `sun_deg`, uniform white radiance L_sun = illum / (pi sin^2(delta)),
//                       delta = half the diameter, so that its illuminance at normal incidence,
//                       integral over the disk of L cos, is exactly `illum`. Never hidden by the horizon.
// Texels are area-integrated: a texel whose bounding cone lies inside or outside the disk gets coverage 1 or 0
// exactly; one on the disk's edge gets the sin(theta)-weighted fraction of m x m samples (uniform in theta and
// phi, about 8 per sun radius) inside; the coverages are then scaled to sum exactly to the disk's solid angle,
// so the map holds L_sun x that solid angle at any resolution. The sky dome is sampled at texel centres.
typedef struct envmap_sky {
    double sun_deg, elev_deg, azim_deg; // sun angular diameter, elevation above the horizon, azimuth -Z -> +X
    double illum;                       // sun illuminance at normal incidence (renderer units, like glTF lux)
    double sky, ground;                 // scales of the sky dome and the ground colours
} envmap_sky;
extern const envmap_sky envmap_sky_default;
vec3 envmap_sky_to_sun(const envmap_sky *sky);
bn_result envmap_sky_generate(const envmap_sky *sky, uint32_t width, image *out);

// Studio: a uniform dark room of radiance `room` and three planar rectangular lights of uniform radiance,
// each centred on a direction (elevation, azimuth as for the sun), facing the centre, with angular
// half-widths (half_w_deg, half_h_deg) measured from its centre along its horizontal and vertical edges.
// Solid angle of one light: 4 asin(sin(half_w) sin(half_h)). Texels on a light's edge hold the
// solid-angle-weighted mean of 16 x 16 samples, so every light's power is right at any resolution.
typedef struct envmap_studio_light {
    double elev_deg, azim_deg, half_w_deg, half_h_deg, radiance;
} envmap_studio_light;
typedef struct envmap_studio {
    envmap_studio_light light[3]; // key, fill, rim
    double room;
} envmap_studio;
extern const envmap_studio envmap_studio_default;
bn_result envmap_studio_generate(const envmap_studio *studio, uint32_t width, image *out);
double envmap_studio_light_solid_angle_sr(const envmap_studio_light *light);

// An OpenEXR lat-long (ImfEnvmap.h: pixel x = 0 .. W-1 spans longitude +pi .. -pi centre to centre, longitude 0
// = +Z, latitude +pi/2 .. -pi/2 over rows 0 .. H-1) resampled into ours (bilinear). Same direction axes; the
// horizontal origin differs by half a turn and the texel grid by the centre-to-centre spacing.
bn_result envmap_from_openexr_latlong(const image *in, image *out);
