// bounce env MAP --decompose [--json] [--out REMAINDER.exr]: the report of image/env_decompose.h without a render.
#include <math.h>
#include <stdio.h>

#include "app/commands.h"
#include "core/json.h"
#include "image/env_decompose.h"

static void json_rgb(json_writer *j, const char *key, const double v[3])
{
    json_key(j, key);
    json_array_begin(j);
    for (int c = 0; c < 3; c++) json_number(j, v[c]);
    json_array_end(j);
}

// Elevation above the horizon and azimuth from -Z towards +X (the sky generator's angles), degrees.
static void angles_deg(const double d[3], double *elev, double *azim)
{
    *elev = asin(fmax(-1.0, fmin(1.0, d[1]))) * 180 / M_PI;
    *azim = atan2(d[0], -d[2]) * 180 / M_PI;
}

static void print_text(const image *map, const env_decomposition *dec)
{
    printf("map: %ux%u, median luminance %.6g, threshold %.6g, %d component%s above it, %d source%s\n", map->width,
           map->height, dec->median_y, dec->threshold_y, dec->candidates, dec->candidates == 1 ? "" : "s", dec->count,
           dec->count == 1 ? "" : "s");
    for (int i = 0; i < dec->count; i++) {
        const env_light_source *L = &dec->light[i];
        double e, a;
        angles_deg(L->dir, &e, &a);
        printf("source %d: towards (%.5f, %.5f, %.5f), elevation %.3f deg, azimuth %.3f deg; solid angle %.4g sr (region "
               "%.4g sr, %u texels, radius %.3f deg); illuminance %.6g lux (RGB %.6g %.6g %.6g); %.2f %% of the map's "
               "irradiance facing it, %.2f %% of its flux; fill %.4g %.4g %.4g\n", i, L->dir[0], L->dir[1], L->dir[2], e, a,
               L->source_sr, L->region_sr, L->texels, L->radius_deg, L->illuminance_y, L->illuminance[0], L->illuminance[1],
               L->illuminance[2], 100 * L->share, 100 * L->flux_share, L->fill[0], L->fill[1], L->fill[2]);
    }
}

static void print_json(const image *map, const env_decomposition *dec)
{
    json_writer j;
    json_begin(&j, stdout, false);
    json_object_begin(&j);
    json_kint(&j, "width", map->width);
    json_kint(&j, "height", map->height);
    json_knumber(&j, "median_luminance", dec->median_y);
    json_knumber(&j, "threshold", dec->threshold_y);
    json_knumber(&j, "flux_luminance", dec->flux_y);
    json_kint(&j, "candidates", dec->candidates);
    json_key(&j, "sources");
    json_array_begin(&j);
    for (int i = 0; i < dec->count; i++) {
        const env_light_source *L = &dec->light[i];
        double e, a;
        angles_deg(L->dir, &e, &a);
        json_object_begin(&j);
        json_rgb(&j, "direction", L->dir);
        json_knumber(&j, "elevation_deg", e);
        json_knumber(&j, "azimuth_deg", a);
        json_knumber(&j, "solid_angle_sr", L->source_sr);
        json_knumber(&j, "region_sr", L->region_sr);
        json_kint(&j, "texels", L->texels);
        json_knumber(&j, "radius_deg", L->radius_deg);
        json_knumber(&j, "illuminance_lux", L->illuminance_y);
        json_rgb(&j, "illuminance_rgb", L->illuminance);
        json_knumber(&j, "share", L->share);
        json_knumber(&j, "flux_share", L->flux_share);
        json_rgb(&j, "fill", L->fill);
        json_rgb(&j, "error_linear", L->error_linear);
        json_rgb(&j, "error_bound", L->error_bound);
        json_object_end(&j);
    }
    json_array_end(&j);
    json_object_end(&j);
    json_end(&j);
}

bn_result cmd_env_decompose(const image *map, bool json, const char *out, bool force)
{
    env_decomposition dec;
    image rem;
    bn_result r = env_decompose(map, NULL, &dec, out ? &rem : NULL);
    if (r) return r;
    if (out) {
        r = exr_write(out, &rem, IMAGE_PIXEL_FLOAT, force);
        image_free(&rem);
        if (r) return r;
    }
    if (json) print_json(map, &dec);
    else print_text(map, &dec);
    if (fflush(stdout) != 0) {
        log_error("env: cannot write the output");
        return BN_EFAIL;
    }
    return BN_OK;
}
