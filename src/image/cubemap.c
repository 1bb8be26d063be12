#include "image/cubemap.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "image/envmap.h"

bn_result cubemap_alloc(cubemap *c, uint32_t size, const char *what)
{
    c->size = 0;
    c->faces = (image){0};
    if (size < 1 || size > IMAGE_MAX_DIM / 6) {
        log_error("%s: cube face size %u is out of range (1..%u)", what, size, IMAGE_MAX_DIM / 6);
        return BN_EINPUT;
    }
    bn_result r = image_alloc(&c->faces, size, 6 * size, what);
    if (!r) c->size = size;
    return r;
}

void cubemap_free(cubemap *c)
{
    image_free(&c->faces);
    c->size = 0;
}

// The face table of cubemap.h, both ways. (sc, tc) are in [-1, 1] on the face.
int cubemap_face_st_d(const double d[3], double *s, double *t)
{
    double ax = fabs(d[0]), ay = fabs(d[1]), az = fabs(d[2]), ma, sc, tc;
    int face;
    if (ax >= ay && ax >= az) {
        face = d[0] >= 0 ? CUBE_POS_X : CUBE_NEG_X;
        ma = ax, sc = d[0] >= 0 ? -d[2] : d[2], tc = -d[1];
    } else if (ay >= az) {
        face = d[1] >= 0 ? CUBE_POS_Y : CUBE_NEG_Y;
        ma = ay, sc = d[0], tc = d[1] >= 0 ? d[2] : -d[2];
    } else {
        face = d[2] >= 0 ? CUBE_POS_Z : CUBE_NEG_Z;
        ma = az, sc = d[2] >= 0 ? d[0] : -d[0], tc = -d[1];
    }
    if (!(ma > 0)) ma = 1; // zero direction: face +X centre
    *s = 0.5 * (sc / ma + 1.0);
    *t = 0.5 * (tc / ma + 1.0);
    return face;
}

void cubemap_dir_d(int face, double s, double t, double d[3])
{
    double sc = 2.0 * s - 1.0, tc = 2.0 * t - 1.0;
    switch (face) {
    case CUBE_POS_X: d[0] = 1, d[1] = -tc, d[2] = -sc; break;
    case CUBE_NEG_X: d[0] = -1, d[1] = -tc, d[2] = sc; break;
    case CUBE_POS_Y: d[0] = sc, d[1] = 1, d[2] = tc; break;
    case CUBE_NEG_Y: d[0] = sc, d[1] = -1, d[2] = -tc; break;
    case CUBE_POS_Z: d[0] = sc, d[1] = -tc, d[2] = 1; break;
    default: d[0] = -sc, d[1] = -tc, d[2] = -1; break;
    }
    double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    d[0] /= len, d[1] /= len, d[2] /= len;
}

void cubemap_texel_dir_d(uint32_t size, int face, uint32_t x, uint32_t y, double dir[3])
{
    cubemap_dir_d(face, (x + 0.5) / size, (y + 0.5) / size, dir);
}

static double cube_area_term(double a, double b) { return atan2(a * b, sqrt(a * a + b * b + 1.0)); }

double cubemap_texel_solid_angle_sr(uint32_t size, uint32_t x, uint32_t y)
{
    double a0 = 2.0 * x / size - 1.0, a1 = 2.0 * (x + 1.0) / size - 1.0;
    double b0 = 2.0 * y / size - 1.0, b1 = 2.0 * (y + 1.0) / size - 1.0;
    return cube_area_term(a0, b0) - cube_area_term(a0, b1) - cube_area_term(a1, b0) + cube_area_term(a1, b1);
}

// ---- sampling ------------------------------------------------------------------------------------------------

static void load4(const float *p, double w, double acc[4])
{
    for (int k = 0; k < 4; k++) acc[k] += w * p[k];
}

static long clampl(long v, long lo, long hi) { return v < lo ? lo : v > hi ? hi : v; }

// Bilinear inside one face at (s, t), taps clamped to the face.
static void face_bilinear(const cubemap *c, int face, double s, double t, double out[4])
{
    long n = (long)c->size;
    double fx = fmin(fmax(s * n - 0.5, 0.0), n - 1.0), fy = fmin(fmax(t * n - 0.5, 0.0), n - 1.0);
    long x0 = (long)floor(fx), y0 = (long)floor(fy), x1 = x0 + 1 < n ? x0 + 1 : x0, y1 = y0 + 1 < n ? y0 + 1 : y0;
    double wx = fx - x0, wy = fy - y0;
    out[0] = out[1] = out[2] = out[3] = 0;
    load4(cubemap_at(c, face, (uint32_t)x0, (uint32_t)y0), (1 - wx) * (1 - wy), out);
    load4(cubemap_at(c, face, (uint32_t)x1, (uint32_t)y0), wx * (1 - wy), out);
    load4(cubemap_at(c, face, (uint32_t)x0, (uint32_t)y1), (1 - wx) * wy, out);
    load4(cubemap_at(c, face, (uint32_t)x1, (uint32_t)y1), wx * wy, out);
}

// Texel (x, y) of `face`, where x or y may be one step outside the face: then the texel centre is continued in
// the face's plane, and the face that contains that direction is interpolated there (its own taps clamped).
static void cube_tap(const cubemap *c, int face, long x, long y, double w, double acc[4])
{
    long n = (long)c->size;
    if (x >= 0 && x < n && y >= 0 && y < n) {
        load4(cubemap_at(c, face, (uint32_t)x, (uint32_t)y), w, acc);
        return;
    }
    double d[3], s, t, v[4];
    cubemap_dir_d(face, (x + 0.5) / n, (y + 0.5) / n, d);
    int f2 = cubemap_face_st_d(d, &s, &t);
    face_bilinear(c, f2, s, t, v);
    for (int k = 0; k < 4; k++) acc[k] += w * v[k];
}

void cubemap_sample_d(const cubemap *c, const double dir[3], double rgba[4])
{
    double s, t;
    int face = cubemap_face_st_d(dir, &s, &t);
    double fx = s * c->size - 0.5, fy = t * c->size - 0.5;
    double x0 = floor(fx), y0 = floor(fy), wx = fx - x0, wy = fy - y0;
    rgba[0] = rgba[1] = rgba[2] = rgba[3] = 0;
    long ix = (long)x0, iy = (long)y0;
    cube_tap(c, face, ix, iy, (1 - wx) * (1 - wy), rgba);
    cube_tap(c, face, ix + 1, iy, wx * (1 - wy), rgba);
    cube_tap(c, face, ix, iy + 1, (1 - wx) * wy, rgba);
    cube_tap(c, face, ix + 1, iy + 1, wx * wy, rgba);
}

// Lat-long texel (x, y) with x wrapping and y reflected over the poles (the texel across the pole is half a
// turn away).
static const float *latlong_tap(const image *ll, long x, long y)
{
    long w = (long)ll->width, h = (long)ll->height;
    if (y < 0) y = -1 - y, x += w / 2;
    if (y >= h) y = 2 * h - 1 - y, x += w / 2;
    y = clampl(y, 0, h - 1);
    x %= w;
    if (x < 0) x += w;
    return image_at(ll, (uint32_t)x, (uint32_t)y);
}

void latlong_sample_d(const image *ll, const double dir[3], double rgba[4])
{
    double u, v;
    envmap_uv_d(dir, &u, &v);
    double fx = u * ll->width - 0.5, fy = v * ll->height - 0.5;
    double x0 = floor(fx), y0 = floor(fy), wx = fx - x0, wy = fy - y0;
    long ix = (long)x0, iy = (long)y0;
    rgba[0] = rgba[1] = rgba[2] = rgba[3] = 0;
    load4(latlong_tap(ll, ix, iy), (1 - wx) * (1 - wy), rgba);
    load4(latlong_tap(ll, ix + 1, iy), wx * (1 - wy), rgba);
    load4(latlong_tap(ll, ix, iy + 1), (1 - wx) * wy, rgba);
    load4(latlong_tap(ll, ix + 1, iy + 1), wx * wy, rgba);
}

// ---- resampling ------------------------------------------------------------------------------------------------

static int supersampling(double ratio)
{
    int k = (int)ceil(ratio - 1e-9);
    return k < 1 ? 1 : k > 8 ? 8 : k;
}

bn_result cubemap_from_latlong(const image *ll, uint32_t size, cubemap *out)
{
    // Source texel pi/H rad; target texel at the face centre 2/N rad.
    return cubemap_from_latlong_kernel(ll, size, supersampling((2.0 / size) / (M_PI / ll->height)), false, out);
}

bn_result cubemap_from_latlong_kernel(const image *ll, uint32_t size, int k, bool tent, cubemap *out)
{
    BN_CHECK(k >= 1);
    bn_result r = cubemap_alloc(out, size, "cube map");
    if (r) return r;
    // Box: k lookups per axis over the texel [0, 1); tent: 2k over [-0.5, 1.5) weighted 1 - |offset - 0.5|.
    const int m = tent ? 2 * k : k;
    const double span = tent ? 2.0 : 1.0, lo = tent ? -0.5 : 0.0;
    for (int f = 0; f < 6; f++) {
        for (uint32_t y = 0; y < size; y++) {
            for (uint32_t x = 0; x < size; x++) {
                double acc[4] = {0}, wsum = 0;
                for (int j = 0; j < m; j++) {
                    const double oy = lo + span * (j + 0.5) / m, ty = tent ? 1 - fabs(oy - 0.5) : 1;
                    for (int i = 0; i < m; i++) {
                        const double ox = lo + span * (i + 0.5) / m, tx = tent ? 1 - fabs(ox - 0.5) : 1;
                        double s = (x + ox) / size, t = (y + oy) / size;
                        double a = 2 * s - 1, b = 2 * t - 1, d[3], v[4];
                        double w = (k == 1 && !tent ? 1.0 : pow(1.0 + a * a + b * b, -1.5)) * tx * ty; // gnomonic area
                        cubemap_dir_d(f, s, t, d);
                        latlong_sample_d(ll, d, v);
                        for (int q = 0; q < 4; q++) acc[q] += w * v[q];
                        wsum += w;
                    }
                }
                float *o = cubemap_at(out, f, x, y);
                for (int q = 0; q < 4; q++) o[q] = (float)(acc[q] / wsum);
            }
        }
    }
    return BN_OK;
}

bn_result cubemap_to_latlong(const cubemap *c, uint32_t width, image *out)
{
    if (width == 0) width = 4 * c->size;
    if (width < 2 || width % 2) {
        log_error("lat-long width %u must be even", width);
        return BN_EINPUT;
    }
    uint32_t height = width / 2;
    bn_result r = image_alloc(out, width, height, "lat-long map");
    if (r) return r;
    // Source texel (face centre) 2/N rad; target texel pi/H rad.
    int k = supersampling((M_PI / height) / (2.0 / c->size));
    for (uint32_t y = 0; y < height; y++) {
        for (uint32_t x = 0; x < width; x++) {
            double acc[4] = {0}, wsum = 0;
            for (int j = 0; j < k; j++) {
                double v = (y + (j + 0.5) / k) / height, w = k == 1 ? 1.0 : sin(M_PI * v); // lat-long area element
                for (int i = 0; i < k; i++) {
                    double d[3], val[4];
                    envmap_dir_d((x + (i + 0.5) / k) / width, v, d);
                    cubemap_sample_d(c, d, val);
                    for (int q = 0; q < 4; q++) acc[q] += w * val[q];
                    wsum += w;
                }
            }
            float *o = image_at(out, x, y);
            for (int q = 0; q < 4; q++) o[q] = (float)(acc[q] / wsum);
        }
    }
    return BN_OK;
}

// ---- file conventions ------------------------------------------------------------------------------------------

// Bilinear inside the rectangle [x0, x0 + w) x [y0, y0 + h) of img at continuous pixel position (px, py),
// integer = texel centre, clamped to the rectangle. A position within 1e-7 of a texel centre takes that texel
// exactly, so pure index permutations (mirrors, rotations) copy texels bit-exactly.
static void rect_sample(const image *img, uint32_t x0, uint32_t y0, uint32_t w, uint32_t h, double px, double py,
                        float out[4])
{
    double rx = nearbyint(px), ry = nearbyint(py);
    if (fabs(px - rx) < 1e-7) px = rx;
    if (fabs(py - ry) < 1e-7) py = ry;
    px = fmin(fmax(px, 0.0), w - 1.0);
    py = fmin(fmax(py, 0.0), h - 1.0);
    long ix = (long)floor(px), iy = (long)floor(py);
    double wx = px - ix, wy = py - iy;
    long ix1 = ix + 1 < (long)w ? ix + 1 : ix, iy1 = iy + 1 < (long)h ? iy + 1 : iy;
    const float *p00 = image_at(img, x0 + (uint32_t)ix, y0 + (uint32_t)iy);
    const float *p10 = image_at(img, x0 + (uint32_t)ix1, y0 + (uint32_t)iy);
    const float *p01 = image_at(img, x0 + (uint32_t)ix, y0 + (uint32_t)iy1);
    const float *p11 = image_at(img, x0 + (uint32_t)ix1, y0 + (uint32_t)iy1);
    for (int q = 0; q < 4; q++) {
        if (wx == 0 && wy == 0) {
            out[q] = p00[q];
        } else {
            out[q] = (float)((1 - wx) * (1 - wy) * p00[q] + wx * (1 - wy) * p10[q] + (1 - wx) * wy * p01[q] +
                             wx * wy * p11[q]);
        }
    }
}

// three.js face files: our world direction d is looked up by three.js as the GL cube direction (-dx, dy, dz).
static bn_result cube_from_gl_faces_xflip(const image faces[6], cubemap *out)
{
    uint32_t n = out->size;
    for (int f = 0; f < 6; f++) {
        for (uint32_t y = 0; y < n; y++) {
            for (uint32_t x = 0; x < n; x++) {
                double d[3], s, t;
                cubemap_texel_dir_d(n, f, x, y, d);
                d[0] = -d[0];
                int g = cubemap_face_st_d(d, &s, &t); // the GL rule is our rule; only the lookup vector differs
                rect_sample(&faces[g], 0, 0, n, n, s * n - 0.5, t * n - 0.5, cubemap_at(out, f, x, y));
            }
        }
    }
    return BN_OK;
}

bn_result cubemap_load_faces(const char *folder, cubemap *out)
{
    static const char *const names[2][6] = {{"px", "nx", "py", "ny", "pz", "nz"},
                                            {"posx", "negx", "posy", "negy", "posz", "negz"}};
    static const char *const exts[] = {".hdr", ".exr", ".HDR", ".EXR"};
    image faces[6] = {{0}};
    bn_result r = BN_OK;
    out->size = 0;
    out->faces = (image){0};
    for (int f = 0; f < 6 && !r; f++) {
        char path[4096] = "";
        bool found = false;
        for (int set = 0; set < 2 && !found; set++) {
            for (size_t e = 0; e < sizeof exts / sizeof *exts && !found; e++) {
                snprintf(path, sizeof path, "%s/%s%s", folder, names[set][f], exts[e]);
                struct stat st;
                found = stat(path, &st) == 0 && S_ISREG(st.st_mode);
            }
        }
        if (!found) {
            log_error("%s: cube face %s not found (expected px, nx, py, ny, pz, nz .hdr or .exr)", folder, names[0][f]);
            r = BN_EINPUT;
            break;
        }
        r = image_load(path, NULL, &faces[f], NULL);
        if (r) break;
        if (faces[f].width != faces[f].height || (f > 0 && faces[f].width != faces[0].width)) {
            log_error("%s: cube face is %ux%u; faces must be square and all the same size (%s is %ux%u)", path,
                      faces[f].width, faces[f].height, names[0][0], faces[0].width, faces[0].height);
            r = BN_EINPUT;
        }
    }
    if (!r) r = cubemap_alloc(out, faces[0].width, folder);
    if (!r) r = cube_from_gl_faces_xflip(faces, out);
    for (int f = 0; f < 6; f++) image_free(&faces[f]);
    if (r) cubemap_free(out);
    return r;
}

// Cross cells: (column, row) of each of our faces, and the map from a direction on that face to the cell's
// (p, q) in [-1, 1] (p to the right, q down), for an unmirrored inside view (see cubemap.h).
static void cross_pq(int face, bool vertical, const double d[3], double *p, double *q)
{
    double ax = fabs(d[0]), ay = fabs(d[1]), az = fabs(d[2]);
    switch (face) {
    case CUBE_NEG_Z: *p = d[0] / az, *q = -d[1] / az; break; // (p, -q, -1)
    case CUBE_POS_X: *p = d[2] / ax, *q = -d[1] / ax; break; // (1, -q, p)
    case CUBE_NEG_X: *p = -d[2] / ax, *q = -d[1] / ax; break; // (-1, -q, -p)
    case CUBE_POS_Y: *p = d[0] / ay, *q = -d[2] / ay; break; // (p, 1, -q)
    case CUBE_NEG_Y: *p = d[0] / ay, *q = d[2] / ay; break; // (p, -1, q)
    default:                                                  // +Z
        if (vertical) *p = d[0] / az, *q = d[1] / az;        // upside down below -Y: (p, q, 1)
        else *p = -d[0] / az, *q = -d[1] / az;               // right of +X: (-p, -q, 1)
        break;
    }
}

bn_result cubemap_from_cross(const image *img, const char *what, cubemap *out)
{
    bool horizontal = img->width % 4 == 0 && img->height % 3 == 0 && img->width / 4 == img->height / 3;
    bool vertical = img->width % 3 == 0 && img->height % 4 == 0 && img->width / 3 == img->height / 4;
    if (!horizontal && !vertical) {
        log_error("%s: %ux%u is not a cube cross (4N x 3N or 3N x 4N)", what, img->width, img->height);
        return BN_EINPUT;
    }
    uint32_t n = horizontal ? img->width / 4 : img->width / 3;
    // Cell (column, row) per face, in cube_face order.
    static const int cell_h[6][2] = {{2, 1}, {0, 1}, {1, 0}, {1, 2}, {3, 1}, {1, 1}};
    static const int cell_v[6][2] = {{2, 1}, {0, 1}, {1, 0}, {1, 2}, {1, 3}, {1, 1}};
    bn_result r = cubemap_alloc(out, n, what);
    if (r) return r;
    for (int f = 0; f < 6; f++) {
        const int *cell = horizontal ? cell_h[f] : cell_v[f];
        for (uint32_t y = 0; y < n; y++) {
            for (uint32_t x = 0; x < n; x++) {
                double d[3], p, q;
                cubemap_texel_dir_d(n, f, x, y, d);
                cross_pq(f, !horizontal, d, &p, &q);
                rect_sample(img, (uint32_t)cell[0] * n, (uint32_t)cell[1] * n, n, n, (p + 1) / 2 * n - 0.5,
                            (q + 1) / 2 * n - 0.5, cubemap_at(out, f, x, y));
            }
        }
    }
    return BN_OK;
}

// OpenEXR's CubeMap::faceAndPixelPosition + pixelPosition (ImfEnvmap.cpp), restated: the face is the axis of
// largest |d| (ties X, Y, Z, as ours), the in-face position spans 0 .. N-1 centre to centre, and each face is
// placed in its N x N block of the N x 6N image with the orientation of the ImfEnvmap.h diagram.
static void openexr_cube_position(const double d[3], uint32_t n, int *face, double *px, double *py)
{
    double ax = fabs(d[0]), ay = fabs(d[1]), az = fabs(d[2]), e = n - 1.0, fx, fy;
    if (ax >= ay && ax >= az) {
        fx = (d[1] / ax + 1) / 2 * e, fy = (d[2] / ax + 1) / 2 * e;
        *face = d[0] > 0 ? CUBE_POS_X : CUBE_NEG_X;
    } else if (ay >= az) {
        fx = (d[0] / ay + 1) / 2 * e, fy = (d[2] / ay + 1) / 2 * e;
        *face = d[1] > 0 ? CUBE_POS_Y : CUBE_NEG_Y;
    } else {
        fx = (d[0] / az + 1) / 2 * e, fy = (d[1] / az + 1) / 2 * e;
        *face = d[2] > 0 ? CUBE_POS_Z : CUBE_NEG_Z;
    }
    // Positions inside the face's block (block origin added by the caller): min = 0, max = N - 1.
    switch (*face) {
    case CUBE_POS_X: *px = fy, *py = e - fx; break;
    case CUBE_NEG_X: *px = e - fy, *py = e - fx; break;
    case CUBE_POS_Y: *px = fx, *py = e - fy; break;
    case CUBE_NEG_Y: *px = fx, *py = fy; break;
    case CUBE_POS_Z: *px = e - fx, *py = e - fy; break;
    default: *px = fx, *py = e - fy; break;
    }
}

bn_result cubemap_from_openexr(const image *img, const char *what, cubemap *out)
{
    if (img->height != 6 * img->width) {
        log_error("%s: an OpenEXR cube map must be N x 6N texels, not %ux%u", what, img->width, img->height);
        return BN_EINPUT;
    }
    uint32_t n = img->width;
    bn_result r = cubemap_alloc(out, n, what);
    if (r) return r;
    for (int f = 0; f < 6; f++) {
        for (uint32_t y = 0; y < n; y++) {
            for (uint32_t x = 0; x < n; x++) {
                double d[3], px, py;
                int g;
                cubemap_texel_dir_d(n, f, x, y, d);
                openexr_cube_position(d, n, &g, &px, &py);
                rect_sample(img, 0, (uint32_t)g * n, n, n, px, py, cubemap_at(out, f, x, y));
            }
        }
    }
    return BN_OK;
}

bn_result cubemap_load(const char *path, cubemap *out)
{
    struct stat st;
    if (stat(path, &st) == 0 && S_ISDIR(st.st_mode)) return cubemap_load_faces(path, out);
    image img;
    image_load_info info;
    bn_result r = image_load(path, NULL, &img, &info);
    if (r) return r;
    if (info.envmap == IMAGE_ENVMAP_CUBE) r = cubemap_from_openexr(&img, path, out);
    else if (info.envmap == IMAGE_ENVMAP_LATLONG) {
        log_error("%s: is a lat-long environment map, not a cube map", path);
        r = BN_EINPUT;
    } else r = cubemap_from_cross(&img, path, out);
    image_free(&img);
    return r;
}
