#include "image/envmap.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "core/util.h"
#include "image/cubemap.h"

// Lat-long convention (DEVELOPERS.md, docs/conventions.md):
//   u = 0.5 + atan2(x, -z) / (2 pi),  v = acos(y) / pi
// inverted: phi = 2 pi (u - 0.5), theta = pi v,  dir = (sin theta sin phi, cos theta, -sin theta cos phi).
// Check: u = 0.5 -> phi = 0 -> (0, ., -1) = -Z;  u = 0.75 -> phi = pi/2 -> +X;  v = 0 -> +Y.
void envmap_dir_d(double u, double v, double dir[3])
{
    double phi = 2.0 * M_PI * (u - 0.5), theta = M_PI * v;
    double st = sin(theta);
    dir[0] = st * sin(phi);
    dir[1] = cos(theta);
    dir[2] = -st * cos(phi);
}

void envmap_uv_d(const double dir[3], double *u, double *v)
{
    double len = sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    double y = len > 0 ? dir[1] / len : 1.0;
    if (y > 1) y = 1;
    if (y < -1) y = -1;
    double uu = 0.5 + atan2(dir[0], -dir[2]) / (2.0 * M_PI);
    *u = uu >= 1.0 ? uu - 1.0 : uu;
    *v = acos(y) / M_PI;
}

vec3 envmap_dir(float u, float v)
{
    double d[3];
    envmap_dir_d(u, v, d);
    return v3((float)d[0], (float)d[1], (float)d[2]);
}

void envmap_uv(vec3 dir, float *u, float *v)
{
    double d[3] = {dir.x, dir.y, dir.z}, uu, vv;
    envmap_uv_d(d, &uu, &vv);
    *u = (float)uu;
    *v = (float)vv;
}

double envmap_texel_solid_angle_sr(uint32_t width, uint32_t height, uint32_t row)
{
    return (2.0 * M_PI / width) * (cos(M_PI * row / height) - cos(M_PI * (row + 1.0) / height));
}

// ---- spec parsing ------------------------------------------------------------------------------------------------

typedef struct spec_key {
    const char *name;
    double lo, hi;
    double *value;
} spec_key;

// Splits "name:args" (args NULL when there is no ':').
static void spec_split(const char *spec, char *name, size_t cap, const char **args)
{
    const char *colon = strchr(spec, ':');
    size_t n = colon ? (size_t)(colon - spec) : strlen(spec);
    snprintf(name, cap, "%.*s", (int)(n < cap ? n : cap - 1), spec);
    *args = colon ? colon + 1 : NULL;
}

static bool is_generator(const char *name)
{
    return !strcmp(name, "white") || !strcmp(name, "constant") || !strcmp(name, "sky") || !strcmp(name, "studio");
}

bool envmap_spec_is_generated(const char *spec)
{
    char name[32];
    const char *args;
    if (!spec) return false;
    spec_split(spec, name, sizeof name, &args);
    return is_generator(name);
}

bn_result envmap_check_spec(const char *spec)
{
    struct stat st;
    if (!spec || !*spec || envmap_spec_is_generated(spec) || lstat(spec, &st) == 0 || errno != ENOENT) return BN_OK;
    log_error("%s: no such file, and not a generated map (white[:V], constant:R,G,B, sky[:key=value,...], "
              "studio[:key=value,...]; docs/images.md)", spec);
    return BN_EINPUT;
}

#define SPEC_ERR(...)                        \
    do {                                     \
        if (!quiet) log_error(__VA_ARGS__);  \
        return BN_EINPUT;                    \
    } while (0)

// "k=v,k=v" against a table of keys; every key at most once, every value a number in [lo, hi].
static bn_result parse_keys(const char *spec, const char *args, const spec_key *keys, int nkeys, bool quiet)
{
    if (!args) return BN_OK;
    char known[256] = "";
    for (int k = 0; k < nkeys; k++)
        snprintf(known + strlen(known), sizeof known - strlen(known), "%s%s", k ? ", " : "", keys[k].name);
    if (!*args) SPEC_ERR("env spec '%s': nothing after ':' (keys: %s)", spec, known);
    char buf[1024];
    if (strlen(args) >= sizeof buf) SPEC_ERR("env spec '%s': too long", spec);
    snprintf(buf, sizeof buf, "%s", args);
    bool seen[16] = {false};
    char *save = NULL;
    if (buf[0] == ',' || buf[strlen(buf) - 1] == ',' || strstr(buf, ",,"))
        SPEC_ERR("env spec '%s': empty item in the key list", spec);
    for (char *item = strtok_r(buf, ",", &save); item; item = strtok_r(NULL, ",", &save)) {
        char *eq = strchr(item, '=');
        if (!eq) SPEC_ERR("env spec '%s': '%s' is not key=value (keys: %s)", spec, item, known);
        *eq = 0;
        int k = 0;
        while (k < nkeys && strcmp(item, keys[k].name) != 0) k++;
        if (k == nkeys) SPEC_ERR("env spec '%s': unknown key '%s' (keys: %s)", spec, item, known);
        if (seen[k]) SPEC_ERR("env spec '%s': key '%s' given twice", spec, item);
        seen[k] = true;
        if (!parse_float(eq + 1, keys[k].lo, keys[k].hi, keys[k].value))
            SPEC_ERR("env spec '%s': bad value '%s' for %s (a number in [%g, %g])", spec, eq + 1, item, keys[k].lo,
                     keys[k].hi);
    }
    return BN_OK;
}

const envmap_sky envmap_sky_default = {
    .sun_deg = 0.53, .elev_deg = 35, .azim_deg = 30, .illum = 10, .sky = 1, .ground = 1};

static bn_result parse_sky(const char *spec, const char *args, envmap_sky *sky, bool quiet)
{
    *sky = envmap_sky_default;
    const spec_key keys[] = {{"sun", 0, 20, &sky->sun_deg},     {"elev", 0, 90, &sky->elev_deg},
                             {"azim", -360, 360, &sky->azim_deg}, {"illum", 0, 1e9, &sky->illum},
                             {"sky", 0, 1e9, &sky->sky},          {"ground", 0, 1e9, &sky->ground}};
    return parse_keys(spec, args, keys, (int)(sizeof keys / sizeof *keys), quiet);
}

// Key, fill and rim of a three-point setup for a camera on +Z looking down -Z (the glTF default view).
const envmap_studio envmap_studio_default = {
    .light = {{.elev_deg = 35, .azim_deg = 140, .half_w_deg = 18, .half_h_deg = 12, .radiance = 8},
              {.elev_deg = 10, .azim_deg = -130, .half_w_deg = 22, .half_h_deg = 15, .radiance = 2},
              {.elev_deg = 50, .azim_deg = 20, .half_w_deg = 8, .half_h_deg = 25, .radiance = 6}},
    .room = 0.03};

static bn_result parse_studio(const char *spec, const char *args, envmap_studio *st, bool quiet)
{
    *st = envmap_studio_default;
    const spec_key keys[] = {{"key", 0, 1e9, &st->light[0].radiance},
                             {"fill", 0, 1e9, &st->light[1].radiance},
                             {"rim", 0, 1e9, &st->light[2].radiance},
                             {"room", 0, 1e9, &st->room}};
    return parse_keys(spec, args, keys, (int)(sizeof keys / sizeof *keys), quiet);
}

bool envmap_sky_sun_direction(const char *spec, vec3 *to_sun)
{
    char name[32];
    const char *args;
    if (!spec) return false;
    spec_split(spec, name, sizeof name, &args);
    envmap_sky sky;
    if (strcmp(name, "sky") != 0 || parse_sky(spec, args, &sky, true)) return false;
    *to_sun = envmap_sky_to_sun(&sky);
    return true;
}

// ---- generators ----------------------------------------------------------------------------------------------------

static bn_result check_width(uint32_t width, const char *what)
{
    if (width < 4 || width > IMAGE_MAX_DIM || width % 2) {
        log_error("%s: map width %u must be even and in 4..%u", what, width, IMAGE_MAX_DIM);
        return BN_EINPUT;
    }
    return BN_OK;
}

static bn_result constant_map(double r, double g, double b, uint32_t width, const char *what, image *out)
{
    bn_result res = check_width(width, what);
    if (!res) res = image_alloc(out, width, width / 2, what);
    if (res) return res;
    for (size_t i = 0; i < (size_t)out->width * out->height; i++) {
        float *p = out->px + 4 * i;
        p[0] = (float)r, p[1] = (float)g, p[2] = (float)b, p[3] = 1.0f;
    }
    return BN_OK;
}

static void dir_of_angles(double elev_deg, double azim_deg, double d[3])
{
    double e = elev_deg * M_PI / 180, a = azim_deg * M_PI / 180;
    // Azimuth from -Z towards +X, as u = 0.5 + atan2(x, -z) / 2pi measures it.
    d[0] = cos(e) * sin(a), d[1] = sin(e), d[2] = -cos(e) * cos(a);
}

vec3 envmap_sky_to_sun(const envmap_sky *sky)
{
    double d[3];
    dir_of_angles(sky->elev_deg, sky->azim_deg, d);
    return v3((float)d[0], (float)d[1], (float)d[2]);
}

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void cross3(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1], out[1] = a[2] * b[0] - a[0] * b[2], out[2] = a[0] * b[1] - a[1] * b[0];
}

static void normalize3(double v[3])
{
    double l = sqrt(dot3(v, v));
    v[0] /= l, v[1] /= l, v[2] /= l;
}

// A region of the sphere, classified against a cone (centre direction, half-angle) around a texel.
typedef struct region {
    int kind;          // 0 = cap (sun disk), 1 = spherical rectangle (4 bounding great circles)
    double c[3];       // cap axis
    double cos_r, r;   // cap half-angle
    double n[4][3];    // rectangle: inside <=> n_k . d >= 0 for all k
} region;

static bool region_contains(const region *g, const double d[3])
{
    if (g->kind == 0) return dot3(g->c, d) >= g->cos_r;
    for (int k = 0; k < 4; k++)
        if (dot3(g->n[k], d) < 0) return false;
    return true;
}

// 1 = the whole cone of half-angle rho around d is inside, 0 = outside, -1 = it may cross the boundary.
// Cap: angular distance from d to the boundary is |angle(d, c) - r|. Rectangle: the angular distance from d to
// the great circle with unit normal n is asin(n . d).
static int region_classify(const region *g, const double d[3], double rho)
{
    if (g->kind == 0) {
        double a = acos(fmin(1.0, fmax(-1.0, dot3(g->c, d))));
        return a + rho <= g->r ? 1 : a - rho >= g->r ? 0 : -1;
    }
    double s = sin(fmin(rho, M_PI / 2));
    bool inside = true;
    for (int k = 0; k < 4; k++) {
        double t = dot3(g->n[k], d);
        if (t <= -s) return 0;
        if (t < s) inside = false;
    }
    return inside ? 1 : -1;
}

// Fraction of the solid angle of texel (x, y) of a W x H lat-long map inside the region: m x m samples on a
// grid uniform in theta and phi, weighted by sin(theta) (the lat-long area element). Uniform in theta (not in
// z = cos theta) so that a small region at a pole is still resolved.
static double region_coverage(const region *g, uint32_t w, uint32_t h, uint32_t x, uint32_t y, int m)
{
    double in = 0, all = 0;
    for (int j = 0; j < m; j++) {
        double th = M_PI * (y + (j + 0.5) / m) / h, st = sin(th), ct = cos(th);
        double row = 0;
        for (int i = 0; i < m; i++) {
            double phi = 2 * M_PI * ((x + (i + 0.5) / m) / w - 0.5);
            double d[3] = {st * sin(phi), ct, -st * cos(phi)};
            row += region_contains(g, d);
        }
        in += st * row;
        all += st * m;
    }
    return all > 0 ? in / all : 0;
}

// Conservative angular radius of texel (x, y) around its centre: half its theta extent plus half its widest
// parallel arc (theta and phi steps of a path from the centre to any point of the texel).
static double texel_radius(uint32_t w, uint32_t h, uint32_t y)
{
    double dth = M_PI / h, smax = fmax(sin(M_PI * y / h), sin(M_PI * (y + 1.0) / h));
    if (2 * y <= h && h <= 2 * y + 2) smax = 1.0; // the row holds the equator
    return 0.5 * dth + 0.5 * smax * 2 * M_PI / w;
}

static void sky_dome(const envmap_sky *p, const double d[3], double L[3])
{
    static const double zen[3] = {0.20, 0.38, 0.85}, hor[3] = {0.75, 0.85, 1.00}, gnd[3] = {0.30, 0.27, 0.24};
    double y = d[1], e = 0.02;
    double t = fmin(1.0, fmax(0.0, (y + e) / (2 * e)));
    t = t * t * (3 - 2 * t); // smoothstep over |y| < e
    double sy = sqrt(fmax(y, 0.0));
    for (int c = 0; c < 3; c++) {
        double skyv = p->sky * (hor[c] + (zen[c] - hor[c]) * sy), groundv = p->ground * gnd[c];
        L[c] = groundv + (skyv - groundv) * t;
    }
}

static bn_result check_sky(const envmap_sky *p)
{
    if (!(p->sun_deg >= 0 && p->sun_deg <= 20) || !(p->elev_deg >= 0 && p->elev_deg <= 90) ||
        !(fabs(p->azim_deg) <= 360) || !(p->illum >= 0 && p->illum <= 1e9) || !(p->sky >= 0 && p->sky <= 1e9) ||
        !(p->ground >= 0 && p->ground <= 1e9)) {
        log_error("sky: parameter out of range (sun 0..20 deg, elev 0..90 deg, |azim| <= 360, illum/sky/ground >= 0)");
        return BN_EINPUT;
    }
    return BN_OK;
}

bn_result envmap_sky_generate(const envmap_sky *p, uint32_t width, image *out)
{
    bn_result res = check_sky(p);
    if (!res) res = check_width(width, "sky");
    if (!res) res = image_alloc(out, width, width / 2, "sky");
    if (res) return res;
    uint32_t w = out->width, h = out->height;
    for (uint32_t y = 0; y < h; y++) {
        for (uint32_t x = 0; x < w; x++) {
            double d[3], L[3];
            envmap_dir_d((x + 0.5) / w, (y + 0.5) / h, d);
            sky_dome(p, d, L);
            float *o = image_at(out, x, y);
            o[0] = (float)L[0], o[1] = (float)L[1], o[2] = (float)L[2], o[3] = 1.0f;
        }
    }
    if (!(p->sun_deg > 0 && p->illum > 0)) return BN_OK;

    // Sun disk: cap of half-angle delta. L_sun from illum = integral_cap L cos(alpha) dw = L pi sin^2(delta).
    region sun = {.kind = 0, .r = 0.5 * p->sun_deg * M_PI / 180};
    dir_of_angles(p->elev_deg, p->azim_deg, sun.c);
    sun.cos_r = cos(sun.r);
    double sin_r = sin(sun.r);
    double L_sun = p->illum / (M_PI * sin_r * sin_r), omega_sun = 2 * M_PI * (1 - sun.cos_r);
    // Sub-samples about delta/8 apart, so a texel's coverage is resolved to a few percent of the disk's width.
    double texel = M_PI / h;
    int m = (int)ceil(8 * texel / sun.r);
    m = m < 16 ? 16 : m > 1024 ? 1024 : m;
    typedef struct cov { uint32_t x, y; double f; } cov;
    size_t ncov = 0, capc = 256;
    cov *covs = bn_xmalloc(capc * sizeof *covs);
    double total = 0; // sum of coverage x texel solid angle: omega_sun when exact
    if (sun.r >= 2 * texel / m) {
        double th_sun = acos(fmin(1.0, fmax(-1.0, sun.c[1])));
        for (uint32_t y = 0; y < h; y++) {
            double rho = texel_radius(w, h, y), th = M_PI * (y + 0.5) / h;
            if (fabs(th - th_sun) > sun.r + rho) continue;
            double omega = envmap_texel_solid_angle_sr(w, h, y);
            for (uint32_t x = 0; x < w; x++) {
                double d[3];
                envmap_dir_d((x + 0.5) / w, (y + 0.5) / h, d);
                int cls = region_classify(&sun, d, rho);
                if (cls == 0) continue;
                double f = cls == 1 ? 1.0 : region_coverage(&sun, w, h, x, y, m);
                if (f <= 0) continue;
                if (ncov == capc) covs = bn_xrealloc(covs, (capc *= 2) * sizeof *covs);
                covs[ncov++] = (cov){x, y, f};
                total += f * omega;
            }
        }
    }
    if (total <= 0) {
        // Smaller than a sub-sample (or missed by all of them): the whole disk goes into the texel holding its
        // centre (exact unless the disk straddles a texel edge, and then misplaced by less than its diameter).
        ncov = 0;
        double u, v;
        envmap_uv_d(sun.c, &u, &v);
        uint32_t x = (uint32_t)fmin(u * w, w - 1.0), y = (uint32_t)fmin(v * h, h - 1.0);
        covs[ncov++] = (cov){x, y, omega_sun / envmap_texel_solid_angle_sr(w, h, y)};
        total = omega_sun;
    }
    // The sampled coverage is accurate to the sub-sample grid; scale it so the disk's solid angle is exact.
    double scale = total > 0 ? omega_sun / total : 0;
    log_verbose("sky: sun disk over %zu texels, %dx%d sub-samples, coverage scaled by %.6f", ncov, m, m, scale);
    for (size_t i = 0; i < ncov; i++) {
        // f > 1 only in the point-sun case (more than a texel's solid angle of sun in one texel).
        double d[3], L[3], f = covs[i].f * scale;
        envmap_dir_d((covs[i].x + 0.5) / w, (covs[i].y + 0.5) / h, d);
        sky_dome(p, d, L);
        float *o = image_at(out, covs[i].x, covs[i].y);
        for (int c = 0; c < 3; c++) o[c] = (float)(L[c] * fmax(0.0, 1 - f) + L_sun * f);
    }
    free(covs);
    return BN_OK;
}

double envmap_studio_light_solid_angle_sr(const envmap_studio_light *l)
{
    // A rectangle at distance 1 with half extents a = tan(hw), b = tan(hh), centred on the axis:
    // Omega = 4 asin(a b / sqrt((1 + a^2)(1 + b^2))) = 4 asin(sin(hw) sin(hh)).
    return 4 * asin(sin(l->half_w_deg * M_PI / 180) * sin(l->half_h_deg * M_PI / 180));
}

static void studio_region(const envmap_studio_light *l, region *g)
{
    double c[3], up[3] = {0, 1, 0}, r[3], u[3];
    dir_of_angles(l->elev_deg, l->azim_deg, c);
    cross3(c, up, r); // right = forward x up
    if (dot3(r, r) < 1e-12) r[0] = 1, r[1] = 0, r[2] = 0;
    normalize3(r);
    cross3(r, c, u);
    double a = tan(l->half_w_deg * M_PI / 180), b = tan(l->half_h_deg * M_PI / 180);
    // Inside <=> |d.r| <= a (d.c) and |d.u| <= b (d.c): four half-spaces through the origin.
    for (int k = 0; k < 3; k++) {
        g->n[0][k] = a * c[k] - r[k], g->n[1][k] = a * c[k] + r[k];
        g->n[2][k] = b * c[k] - u[k], g->n[3][k] = b * c[k] + u[k];
    }
    for (int k = 0; k < 4; k++) normalize3(g->n[k]);
    g->kind = 1;
}

bn_result envmap_studio_generate(const envmap_studio *st, uint32_t width, image *out)
{
    for (int i = 0; i < 3; i++) {
        const envmap_studio_light *l = &st->light[i];
        if (!(l->radiance >= 0) || !(l->half_w_deg > 0 && l->half_w_deg < 89) ||
            !(l->half_h_deg > 0 && l->half_h_deg < 89) || !(fabs(l->elev_deg) <= 90)) {
            log_error("studio: light %d out of range (radiance >= 0, half sizes in (0, 89) deg)", i);
            return BN_EINPUT;
        }
    }
    if (!(st->room >= 0)) {
        log_error("studio: room radiance must be >= 0");
        return BN_EINPUT;
    }
    bn_result res = check_width(width, "studio");
    if (!res) res = image_alloc(out, width, width / 2, "studio");
    if (res) return res;
    region g[3];
    for (int i = 0; i < 3; i++) studio_region(&st->light[i], &g[i]);
    uint32_t w = out->width, h = out->height;
    for (uint32_t y = 0; y < h; y++) {
        double rho = texel_radius(w, h, y);
        for (uint32_t x = 0; x < w; x++) {
            double d[3], L = st->room;
            envmap_dir_d((x + 0.5) / w, (y + 0.5) / h, d);
            for (int i = 0; i < 3; i++) {
                int cls = region_classify(&g[i], d, rho);
                double f = cls == 1 ? 1.0 : cls == 0 ? 0.0 : region_coverage(&g[i], w, h, x, y, 16);
                L += f * (st->light[i].radiance - st->room);
            }
            float *o = image_at(out, x, y);
            o[0] = o[1] = o[2] = (float)L;
            o[3] = 1.0f;
        }
    }
    return BN_OK;
}

// ---- OpenEXR lat-long ---------------------------------------------------------------------------------------------

bn_result envmap_from_openexr_latlong(const image *in, image *out)
{
    bn_result res = image_alloc(out, in->width, in->height, "lat-long map");
    if (res) return res;
    uint32_t w = in->width, h = in->height;
    for (uint32_t y = 0; y < h; y++) {
        for (uint32_t x = 0; x < w; x++) {
            double d[3];
            envmap_dir_d((x + 0.5) / w, (y + 0.5) / h, d);
            // OpenEXR LatLongMap::latLong + pixelPosition: longitude atan2(x, z), latitude asin(y);
            // pixel x = (0.5 - lon / 2pi)(W - 1), y = (0.5 - lat / pi)(H - 1).
            double lon = atan2(d[0], d[2]), lat = asin(fmin(1.0, fmax(-1.0, d[1])));
            double px = (0.5 - lon / (2 * M_PI)) * (w - 1.0), py = (0.5 - lat / M_PI) * (h - 1.0);
            long x0 = (long)floor(px), y0 = (long)floor(py);
            double fx = px - x0, fy = py - y0;
            long x1 = x0 + 1 < (long)w ? x0 + 1 : x0, y1 = y0 + 1 < (long)h ? y0 + 1 : y0;
            const float *p00 = image_at(in, (uint32_t)x0, (uint32_t)y0), *p10 = image_at(in, (uint32_t)x1, (uint32_t)y0);
            const float *p01 = image_at(in, (uint32_t)x0, (uint32_t)y1), *p11 = image_at(in, (uint32_t)x1, (uint32_t)y1);
            float *o = image_at(out, x, y);
            for (int c = 0; c < 4; c++)
                o[c] = (float)((1 - fx) * (1 - fy) * p00[c] + fx * (1 - fy) * p10[c] + (1 - fx) * fy * p01[c] +
                               fx * fy * p11[c]);
        }
    }
    return BN_OK;
}

// ---- envmap_open ----------------------------------------------------------------------------------------------------

static bn_result open_generated(const char *spec, uint32_t width, image *out)
{
    char name[32];
    const char *args;
    spec_split(spec, name, sizeof name, &args);
    const bool quiet = false;
    if (width == 0) width = 512;
    if (!strcmp(name, "white")) {
        double v = 1;
        if (args && !parse_float(args, 0, 1e30, &v))
            SPEC_ERR("env spec '%s': bad value '%s' (white:V with V >= 0)", spec, args);
        return constant_map(v, v, v, width, spec, out);
    }
    if (!strcmp(name, "constant")) {
        double c[3];
        if (!args || !parse_floats(args, 3, c) || c[0] < 0 || c[1] < 0 || c[2] < 0)
            SPEC_ERR("env spec '%s': expected constant:R,G,B with three numbers >= 0", spec);
        return constant_map(c[0], c[1], c[2], width, spec, out);
    }
    if (!strcmp(name, "sky")) {
        envmap_sky sky;
        bn_result r = parse_sky(spec, args, &sky, false);
        return r ? r : envmap_sky_generate(&sky, width, out);
    }
    envmap_studio st;
    bn_result r = parse_studio(spec, args, &st, false);
    return r ? r : envmap_studio_generate(&st, width, out);
}

static bn_result open_cube(cubemap *c, bn_result r, uint32_t width, image *out)
{
    if (!r) r = cubemap_to_latlong(c, width, out);
    cubemap_free(c);
    return r;
}

bn_result envmap_open(const char *spec, uint32_t width, image *out)
{
    out->width = out->height = 0;
    out->px = NULL;
    if (!spec || !*spec) {
        log_error("empty environment map spec");
        return BN_EINPUT;
    }
    if (width != 0 && check_width(width, spec)) return BN_EINPUT;
    if (envmap_spec_is_generated(spec)) return open_generated(spec, width, out);
    if (envmap_check_spec(spec)) return BN_EINPUT;
    struct stat st;
    cubemap cube;
    if (stat(spec, &st) == 0 && S_ISDIR(st.st_mode)) return open_cube(&cube, cubemap_load_faces(spec, &cube), width, out);
    image img;
    image_load_info info;
    bn_result r = image_load(spec, NULL, &img, &info);
    return r ? r : envmap_from_image(&img, &info, spec, width, out);
}

bn_result envmap_from_image(image *loaded, const image_load_info *loaded_info, const char *spec, uint32_t width, image *out)
{
    image img = *loaded;
    image_load_info info = *loaded_info;
    *loaded = (image){0};
    cubemap cube;
    bn_result r;
    if (info.envmap == IMAGE_ENVMAP_CUBE) {
        r = cubemap_from_openexr(&img, spec, &cube);
        image_free(&img);
        return open_cube(&cube, r, width, out);
    }
    if (info.envmap == IMAGE_ENVMAP_LATLONG) {
        if (img.width != 2 * img.height) {
            log_error("%s: an OpenEXR lat-long map must be 2N x N texels, not %ux%u", spec, img.width, img.height);
            image_free(&img);
            return BN_EINPUT;
        }
        r = envmap_from_openexr_latlong(&img, out);
        image_free(&img);
        return r;
    }
    if (img.width == 2 * img.height) {
        *out = img;
        return BN_OK;
    }
    if ((img.width / 4 == img.height / 3 && img.width % 4 == 0 && img.height % 3 == 0) ||
        (img.width / 3 == img.height / 4 && img.width % 3 == 0 && img.height % 4 == 0)) {
        r = cubemap_from_cross(&img, spec, &cube);
        image_free(&img);
        return open_cube(&cube, r, width, out);
    }
    log_error("%s: %ux%u is neither a 2:1 lat-long map nor a 4:3 / 3:4 cube cross, and has no EXR envmap attribute",
              spec, img.width, img.height);
    image_free(&img);
    return BN_EINPUT;
}
