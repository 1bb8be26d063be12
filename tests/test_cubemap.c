// Cube maps: exact texel solid angles, direction <-> (face, s, t), the documented face orientation, resampling
// both ways, the cross and three.js face conventions, and the shared OpenEXR/three.js cube maps against their
// lat-long twins.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "core/util.h"
#include "image/cubemap.h"
#include "image/envmap.h"

#define TEST_RNG_SEED 0x13198a2e03707344ull
#include "test_rng.h"
static double dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static void cross(const double a[3], const double b[3], double o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1], o[1] = a[2] * b[0] - a[0] * b[2], o[2] = a[0] * b[1] - a[1] * b[0];
}

static void test_geometry(void)
{
    uint32_t sizes[] = {1, 2, 7, 64, 256};
    for (size_t i = 0; i < sizeof sizes / sizeof *sizes; i++) {
        uint32_t n = sizes[i];
        double sum = 0;
        for (int f = 0; f < 6; f++)
            for (uint32_t y = 0; y < n; y++)
                for (uint32_t x = 0; x < n; x++) sum += cubemap_texel_solid_angle_sr(n, x, y);
        CHECK_NEAR(sum, 4 * M_PI, 1e-6);
    }
    // formulas.md 3.4: N = 64, centre texel 9.756e-4 sr, corner 1.939e-4 sr.
    CHECK_NEAR(cubemap_texel_solid_angle_sr(64, 32, 32), 9.756e-4, 0.0005e-4);
    CHECK_NEAR(cubemap_texel_solid_angle_sr(64, 0, 0), 1.939e-4, 0.0005e-4);
    // One face = 4 pi / 6 exactly.
    double face = 0;
    for (uint32_t y = 0; y < 5; y++)
        for (uint32_t x = 0; x < 5; x++) face += cubemap_texel_solid_angle_sr(5, x, y);
    CHECK_NEAR(face, 4 * M_PI / 6, 1e-12);

    // Direction -> (face, s, t) -> direction.
    double worst = 0;
    for (int i = 0; i < 100000; i++) {
        double d[3], s, t, back[3];
        random_dir(d);
        int f = cubemap_face_st_d(d, &s, &t);
        CHECK(f >= 0 && f < 6 && s >= 0 && s <= 1 && t >= 0 && t <= 1);
        cubemap_dir_d(f, s, t, back);
        worst = fmax(worst, 1 - dot(d, back));
        // The face is the axis of largest |d|.
        int axis = f / 2;
        CHECK(fabs(d[axis]) >= fabs(d[(axis + 1) % 3]) && fabs(d[axis]) >= fabs(d[(axis + 2) % 3]) &&
              (d[axis] >= 0) == (f % 2 == 0));
    }
    CHECK(worst < 1e-14, "round trip 1 - cos = %.3g", worst);
    // The documented table (cubemap.h): where s and t grow on each face, and the face centres.
    static const double s_dir[6][3] = {{0, 0, -1}, {0, 0, 1}, {1, 0, 0}, {1, 0, 0}, {1, 0, 0}, {-1, 0, 0}};
    static const double t_dir[6][3] = {{0, -1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}, {0, -1, 0}, {0, -1, 0}};
    for (int f = 0; f < 6; f++) {
        double c[3], ds[3], dt[3], a[3], b[3], n[3] = {0, 0, 0};
        n[f / 2] = f % 2 ? -1 : 1;
        cubemap_dir_d(f, 0.5, 0.5, c);
        CHECK(dot(c, n) > 1 - 1e-15, "face %d centre", f);
        cubemap_dir_d(f, 0.6, 0.5, a);
        cubemap_dir_d(f, 0.4, 0.5, b);
        for (int k = 0; k < 3; k++) ds[k] = a[k] - b[k];
        CHECK(dot(ds, s_dir[f]) > 0.19, "face %d: s grows as documented", f);
        cubemap_dir_d(f, 0.5, 0.6, a);
        cubemap_dir_d(f, 0.5, 0.4, b);
        for (int k = 0; k < 3; k++) dt[k] = a[k] - b[k];
        CHECK(dot(dt, t_dir[f]) > 0.19, "face %d: t grows as documented", f);
        // Seen from inside, with s to the right and t down, an unmirrored view has (ds x dt) . n > 0
        // (right x down = forward for a right-handed frame). This convention is the mirror image on every face.
        double cr[3];
        cross(ds, dt, cr);
        CHECK(dot(cr, n) < 0, "face %d is mirrored in our right-handed world, as documented", f);
    }
    // Vulkan's selection rule on two samples: (1, 0.2, -0.5) -> +X with s = (0.5 + 1)/2, t = (-0.2 + 1)/2.
    double s, t, d1[3] = {1, 0.2, -0.5}, d2[3] = {0.1, -0.3, -2};
    CHECK(cubemap_face_st_d(d1, &s, &t) == CUBE_POS_X && fabs(s - 0.75) < 1e-15 && fabs(t - 0.4) < 1e-15);
    CHECK(cubemap_face_st_d(d2, &s, &t) == CUBE_NEG_Z && fabs(s - 0.475) < 1e-15 && fabs(t - 0.575) < 1e-15);
}

static double smooth_f(const double d[3], int c) { return 1.0 + 0.5 * d[c] + 0.25 * d[(c + 1) % 3] * d[(c + 2) % 3]; }

static void test_resampling(void)
{
    // A smooth function as a lat-long map -> cube -> lat-long.
    image ll, back;
    CHECK(image_alloc(&ll, 512, 256, "smooth") == BN_OK);
    for (uint32_t y = 0; y < 256; y++)
        for (uint32_t x = 0; x < 512; x++) {
            double d[3];
            envmap_dir_d((x + 0.5) / 512, (y + 0.5) / 256, d);
            for (int c = 0; c < 3; c++) image_at(&ll, x, y)[c] = (float)smooth_f(d, c);
            image_at(&ll, x, y)[3] = 1;
        }
    cubemap cube;
    CHECK(cubemap_from_latlong(&ll, 128, &cube) == BN_OK);
    double worst = 0;
    for (int f = 0; f < 6; f++)
        for (uint32_t y = 0; y < 128; y++)
            for (uint32_t x = 0; x < 128; x++) {
                double d[3];
                cubemap_texel_dir_d(128, f, x, y, d);
                for (int c = 0; c < 4; c++) worst = fmax(worst, fabs(cubemap_at(&cube, f, x, y)[c] - (c < 3 ? smooth_f(d, c) : 1)));
            }
    // Bilinear on texels of pi/256 rad, second derivatives <= 1: <= h^2/8 ~ 2e-5, plus float rounding.
    CHECK(worst < 1e-4, "lat-long -> cube error %.3g", worst);
    CHECK(cubemap_to_latlong(&cube, 512, &back) == BN_OK);
    worst = 0;
    for (uint32_t y = 0; y < 256; y++)
        for (uint32_t x = 0; x < 512; x++) {
            double d[3];
            envmap_dir_d((x + 0.5) / 512, (y + 0.5) / 256, d);
            for (int c = 0; c < 3; c++) worst = fmax(worst, fabs(image_at(&back, x, y)[c] - smooth_f(d, c)));
        }
    CHECK(worst < 2e-4, "lat-long -> cube -> lat-long error %.3g", worst);
    // Seam-aware lookups: continuous across every face edge (directions within 1e-9 of an edge, both sides).
    double jump = 0;
    for (int i = 0; i < 20000; i++) {
        double d[3], a[3], b[3], va[4], vb[4];
        random_dir(d);
        int axis = (int)(urand() * 3), other = (axis + 1 + (int)(urand() * 2)) % 3;
        d[other] = copysign(fabs(d[axis]), d[other]); // on the edge between two faces
        for (int k = 0; k < 3; k++) a[k] = d[k], b[k] = d[k];
        a[other] *= 1 + 1e-9, b[other] *= 1 - 1e-9;
        cubemap_sample_d(&cube, a, va);
        cubemap_sample_d(&cube, b, vb);
        for (int c = 0; c < 3; c++) jump = fmax(jump, fabs(va[c] - vb[c]));
    }
    // Across a seam the two sides interpolate between the same texel pairs up to the nearest-texel choice at the
    // continued plane: bounded by the variation of f over one texel (|grad f| <= 0.75, texel <= 2/128 rad).
    CHECK(jump < 0.75 * 2.0 / 128, "seam jump %.3g", jump);
    image_free(&back);
    cubemap_free(&cube);
    // A constant stays exactly constant.
    for (size_t k = 0; k < (size_t)512 * 256 * 4; k++) ll.px[k] = 0.375f;
    CHECK(cubemap_from_latlong(&ll, 40, &cube) == BN_OK && cubemap_to_latlong(&cube, 0, &back) == BN_OK);
    int bad = 0;
    for (size_t k = 0; k < (size_t)back.width * back.height * 4; k++) bad += fabsf(back.px[k] - 0.375f) > 1e-7f;
    CHECK(bad == 0 && back.width == 160, "constant map through the cube: %d texels off", bad);
    image_free(&back);
    cubemap_free(&cube);
    image_free(&ll);
}

// A cross image drawn from the documented cell rules (cubemap.h): every cell is an unmirrored inside view,
// centre -Z; the texel at cell position (p right, q down) looks along the direction below.
static void cross_cell_dir(int cell, bool vertical, double p, double q, double d[3])
{
    switch (cell) {
    case 0: d[0] = p, d[1] = -q, d[2] = -1; break;                          // -Z, the front
    case 1: d[0] = 1, d[1] = -q, d[2] = p; break;                           // +X, right of the front
    case 2: d[0] = -1, d[1] = -q, d[2] = -p; break;                         // -X, left of the front
    case 3: d[0] = p, d[1] = 1, d[2] = -q; break;                           // +Y above: its bottom edge meets -Z
    case 4: d[0] = p, d[1] = -1, d[2] = q; break;                           // -Y below: its top edge meets -Z
    default:
        if (vertical) d[0] = p, d[1] = q, d[2] = 1;                        // +Z below -Y, upside down
        else d[0] = -p, d[1] = -q, d[2] = 1;                               // +Z right of +X
    }
}

static void test_cross(void)
{
    const int n = 24;
    for (int v = 0; v < 2; v++) {
        bool vertical = v == 1;
        image img;
        CHECK(image_alloc(&img, vertical ? 3 * n : 4 * n, vertical ? 4 * n : 3 * n, "cross") == BN_OK);
        // (column, row) of cells -Z, +X, -X, +Y, -Y, +Z.
        int cells[6][2] = {{1, 1}, {2, 1}, {0, 1}, {1, 0}, {1, 2}, {vertical ? 1 : 3, vertical ? 3 : 1}};
        for (int c = 0; c < 6; c++)
            for (int y = 0; y < n; y++)
                for (int x = 0; x < n; x++) {
                    double d[3], len;
                    cross_cell_dir(c, vertical, (x + 0.5) / n * 2 - 1, (y + 0.5) / n * 2 - 1, d);
                    len = sqrt(dot(d, d));
                    for (int k = 0; k < 3; k++) d[k] /= len;
                    float *p = image_at(&img, (uint32_t)(cells[c][0] * n + x), (uint32_t)(cells[c][1] * n + y));
                    for (int k = 0; k < 3; k++) p[k] = (float)d[k];
                    p[3] = 1;
                }
        cubemap cube;
        CHECK(cubemap_from_cross(&img, "cross", &cube) == BN_OK && cube.size == (uint32_t)n);
        double worst = 0;
        for (int f = 0; f < 6; f++)
            for (int y = 0; y < n; y++)
                for (int x = 0; x < n; x++) {
                    double d[3];
                    cubemap_texel_dir_d((uint32_t)n, f, (uint32_t)x, (uint32_t)y, d);
                    for (int k = 0; k < 3; k++) worst = fmax(worst, fabs(cubemap_at(&cube, f, (uint32_t)x, (uint32_t)y)[k] - d[k]));
                }
        // Same texel grid: an index permutation, so only float rounding of the stored directions remains.
        CHECK(worst < 1e-6, "%s cross: texel direction mismatch %.3g", vertical ? "vertical" : "horizontal", worst);
        cubemap_free(&cube);
        image_free(&img);
    }
}

// Solid-angle-weighted block means of a lat-long map (b x b texels).
static void block_mean(const image *a, uint32_t b, image *o)
{
    image_alloc(o, a->width / b, a->height / b, "blocks");
    for (uint32_t y = 0; y < o->height; y++)
        for (uint32_t x = 0; x < o->width; x++) {
            double s[4] = {0}, w = 0;
            for (uint32_t j = 0; j < b; j++) {
                double om = envmap_texel_solid_angle_sr(a->width, a->height, y * b + j);
                for (uint32_t i = 0; i < b; i++) {
                    const float *p = image_at(a, x * b + i, y * b + j);
                    for (int c = 0; c < 4; c++) s[c] += om * p[c];
                    w += om;
                }
            }
            for (int c = 0; c < 4; c++) image_at(o, x, y)[c] = (float)(s[c] / w);
        }
}

static double mean_abs_diff(const image *a, const image *b, double *max)
{
    double sum = 0;
    *max = 0;
    for (size_t k = 0; k < (size_t)a->width * a->height; k++)
        for (int c = 0; c < 3; c++) {
            double d = fabs(a->px[4 * k + c] - b->px[4 * k + c]);
            sum += d, *max = fmax(*max, d);
        }
    return sum / (3.0 * a->width * a->height);
}

// Mean |a - b| where b is looked up at a's texel centres moved by (du, dv) texels (rows near the poles skipped).
static double shifted_diff(const image *a, const image *b, double du, double dv)
{
    double sum = 0;
    long n = 0;
    for (uint32_t y = 8; y + 8 < a->height; y++)
        for (uint32_t x = 0; x < a->width; x++) {
            double d[3], v[4];
            envmap_dir_d((x + 0.5 + du) / a->width, (y + 0.5 + dv) / a->height, d);
            latlong_sample_d(b, d, v);
            for (int c = 0; c < 3; c++) sum += fabs(image_at(a, x, y)[c] - v[c]), n++;
        }
    return sum / n;
}

static void mirror_x(image *ll) // the same map in a world mirrored in x: u -> 1 - u (lat-long columns reversed)
{
    for (uint32_t y = 0; y < ll->height; y++)
        for (uint32_t x = 0; x < ll->width / 2; x++)
            for (int c = 0; c < 4; c++) {
                float *p = image_at(ll, x, y) + c, *q = image_at(ll, ll->width - 1 - x, y) + c, t = *p;
                *p = *q, *q = t;
            }
}

static void test_shared_pairs(void)
{
    const char *pairs[2][2] = {{"env/OrientationLatLong.exr", "env/OrientationCube.exr"},
                               {"env/WavyLinesLatLong.exr", "env/WavyLinesCube.exr"}};
    for (int p = 0; p < 2; p++) {
        const char *lp = test_shared_or_skip(pairs[p][0]), *cp = test_shared_or_skip(pairs[p][1]);
        image ll, cl;
        double t0 = time_now_s();
        CHECK(envmap_open(lp, 0, &ll) == BN_OK);
        double t1 = time_now_s();
        CHECK(envmap_open(cp, 1024, &cl) == BN_OK);
        double t2 = time_now_s();
        if (!ll.px || !cl.px) continue;
        // Both are renderings of the same scene in half floats, with sharp text and lines, each resampled from
        // OpenEXR's grid onto ours (the cube twice: onto our cube texels, then to lat-long). Texel by texel they
        // differ near every edge; so compare (1) 16 x 16-texel block means (5.6 degrees), where resampling
        // differences of a texel's width at edges average out, and (2) the alignment: the mean difference must
        // be smallest with no shift, i.e. the two agree on where every direction is to a quarter texel.
        image bl, bc;
        block_mean(&ll, 16, &bl);
        block_mean(&cl, 16, &bc);
        double mx, mean = mean_abs_diff(&bl, &bc, &mx);
        double d0 = shifted_diff(&ll, &cl, 0, 0), du0 = shifted_diff(&ll, &cl, -0.25, 0),
               du1 = shifted_diff(&ll, &cl, 0.25, 0), dv0 = shifted_diff(&ll, &cl, 0, -0.25),
               dv1 = shifted_diff(&ll, &cl, 0, 0.25);
        image_free(&bc);
        mirror_x(&cl);
        block_mean(&cl, 16, &bc);
        double mxm, mean_m = mean_abs_diff(&bl, &bc, &mxm);
        printf("%s vs %s: 16x16 block means differ by %.5f mean, %.4f max (x-mirrored cube: %.5f, %.4f); texel mean "
               "difference %.5f, shifted 1/4 texel in u %.5f %.5f, in v %.5f %.5f; open %.0f ms + %.0f ms\n",
               pairs[p][0], pairs[p][1], mean, mx, mean_m, mxm, d0, du0, du1, dv0, dv1, 1e3 * (t1 - t0),
               1e3 * (t2 - t1));
        CHECK(mean < (p == 0 ? 0.003 : 0.008), "%s: block means differ by %.5f", pairs[p][1], mean);
        CHECK(mean_m > 3 * mean, "a mirrored cube must be told apart (%.5f vs %.5f)", mean_m, mean);
        CHECK(d0 < du0 && d0 < du1 && d0 < dv0 && d0 < dv1, "%s is not aligned with %s to 1/4 texel", pairs[p][1],
              pairs[p][0]);
        if (p == 0) CHECK(mx < 0.05, "Orientation maps: block means differ by up to %.4f", mx);
        image_free(&bl);
        image_free(&bc);
        image_free(&ll);
        image_free(&cl);
    }
}

// Edge continuity of a cube: mean |difference| between the two texels that meet across every face edge, over
// the mean |difference| between neighbouring texels inside the faces.
static double seam_ratio(const cubemap *c)
{
    uint32_t n = c->size;
    double seam = 0, inner = 0;
    long ns = 0, ni = 0;
    for (int f = 0; f < 6; f++) {
        for (uint32_t i = 0; i < n; i++) {
            for (int e = 0; e < 4; e++) { // edges: left, right, top, bottom
                uint32_t x = e == 0 ? 0 : e == 1 ? n - 1 : i, y = e == 2 ? 0 : e == 3 ? n - 1 : i;
                double s = (x + 0.5) / n, t = (y + 0.5) / n, d[3], s2, t2;
                if (e == 0) s = -0.5 / n;
                if (e == 1) s = 1 + 0.5 / n;
                if (e == 2) t = -0.5 / n;
                if (e == 3) t = 1 + 0.5 / n;
                cubemap_dir_d(f, s, t, d); // the texel centre just across the edge
                int g = cubemap_face_st_d(d, &s2, &t2);
                uint32_t x2 = (uint32_t)fmin(s2 * n, n - 1.0), y2 = (uint32_t)fmin(t2 * n, n - 1.0);
                const float *a = cubemap_at(c, f, x, y), *b = cubemap_at(c, g, x2, y2);
                for (int k = 0; k < 3; k++) seam += fabs(a[k] - b[k]);
                ns++;
                uint32_t xi = e == 0 ? 1 : e == 1 ? n - 2 : x, yi = e == 2 ? 1 : e == 3 ? n - 2 : y;
                const float *in = cubemap_at(c, f, xi, yi);
                for (int k = 0; k < 3; k++) inner += fabs(a[k] - in[k]);
                ni++;
            }
        }
    }
    return (seam / ns) / (inner / ni);
}

static void test_pisa(void)
{
    const char *dir = test_shared_or_skip("env/pisa_cube");
    cubemap cube;
    CHECK(cubemap_load_faces(dir, &cube) == BN_OK && cube.size == 256);
    if (!cube.size) return;
    double ours = seam_ratio(&cube);
    // The exact three.js mapping (cubemap.h): our +X = nx mirrored left-right, -X = px mirrored, the others
    // mirrored in place.
    static const char *names[6] = {"nx", "px", "py", "ny", "pz", "nz"};
    int bad = 0;
    image faces[6];
    for (int f = 0; f < 6; f++) {
        char path[8192];
        snprintf(path, sizeof path, "%s/%s.hdr", dir, names[f]);
        CHECK(image_load(path, NULL, &faces[f], NULL) == BN_OK);
        for (uint32_t y = 0; faces[f].px && y < 256; y++)
            for (uint32_t x = 0; x < 256; x++)
                bad += memcmp(cubemap_at(&cube, f, x, y), image_at(&faces[f], 255 - x, y), 16) != 0;
    }
    CHECK(bad == 0, "%d texels differ from the documented three.js mapping", bad);
    // A wrong reading, for contrast: every face mirrored but px/nx not swapped. (The plain GL reading, no swap
    // and no mirror, is continuous too: it is the same cube in a world mirrored in x, which no seam can show.)
    cubemap wrong;
    CHECK(cubemap_alloc(&wrong, 256, "wrong") == BN_OK);
    static const int file_of[6] = {1, 0, 2, 3, 4, 5}; // faces[] holds nx, px, py, ny, pz, nz
    for (int f = 0; f < 6; f++)
        for (uint32_t y = 0; faces[file_of[f]].px && y < 256; y++)
            for (uint32_t x = 0; x < 256; x++)
                memcpy(cubemap_at(&wrong, f, x, y), image_at(&faces[file_of[f]], 255 - x, y), 16);
    double wr = seam_ratio(&wrong);
    printf("pisa: seam / interior neighbour difference %.3f (mirrored but px/nx not swapped: %.3f)\n", ours, wr);
    // The pisa faces repeat their border texels (their author sampled each face edge to edge, centre to centre),
    // so across a correct seam the two texels are nearly equal: the ratio is far below 1. A wrong reading puts
    // unrelated texels side by side: the ratio is above 1.
    CHECK(ours < 0.5, "pisa faces discontinuous at the seams: ratio %.3f", ours);
    CHECK(wr > 1.0 && wr > 4 * ours, "the wrong reading must look discontinuous (%.3f vs %.3f)", wr, ours);
    for (int f = 0; f < 6; f++) image_free(&faces[f]);
    cubemap_free(&wrong);
    cubemap_free(&cube);
}

// With the argument "shared" (the ctest entry test_cubemap_shared): the shared maps only, skipped when absent.
// The tent kernel (cubemap_from_latlong_kernel; the Haar lighting's resample, docs/wavelets.md "Stability"): a
// constant map stays constant (the weights are normalised: float rounding only), and a sun one lat-long texel wide
// (1.4 deg on 256 x 128) stepped across cube texels (7.2 deg at N = 16, face -Z) moves the cube's solid-angle-weighted
// centroid with it. The box holds the sun in one texel until it crosses the edge, so its centroid lags by up to half
// a texel (measured 0.50); the tent shares it linearly between neighbouring texels, so its centroid follows up to the
// gnomonic grid's unevenness and the bilinear source lookups (measured 0.017 texels): the test allows 0.1 texels.
static double centroid_lag(const cubemap *c, const double sun[3])
{
    double m[3] = {0};
    for (int f = 0; f < 6; f++)
        for (uint32_t y = 0; y < c->size; y++)
            for (uint32_t x = 0; x < c->size; x++) {
                double d[3], w = cubemap_at(c, f, x, y)[0] * cubemap_texel_solid_angle_sr(c->size, x, y);
                cubemap_texel_dir_d(c->size, f, x, y, d);
                for (int i = 0; i < 3; i++) m[i] += w * d[i];
            }
    const double len = sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]);
    return acos(fmin(1.0, (m[0] * sun[0] + m[1] * sun[1] + m[2] * sun[2]) / len));
}

static void test_tent(void)
{
    image ll;
    CHECK(image_alloc(&ll, 256, 128, "tent") == BN_OK);
    for (size_t i = 0; i < 256 * 128 * 4; i++) ll.px[i] = 1;
    cubemap cube;
    CHECK(cubemap_from_latlong_kernel(&ll, 16, 6, true, &cube) == BN_OK);
    double worst = 0;
    for (size_t i = 0; i < 16 * 16 * 6 * 4; i++) worst = fmax(worst, fabs(cube.faces.px[i] - 1));
    CHECK(worst < 1e-6, "tent: a constant map changes by %.3g", worst);
    cubemap_free(&cube);
    double lag[2] = {0};
    for (uint32_t x = 124; x <= 132; x++) { // +-5.6 deg around the face centre (u = 0.5)
        memset(ll.px, 0, 256 * 128 * 16);
        image_at(&ll, x, 64)[0] = 1;
        double sun[3];
        envmap_dir_d((x + 0.5) / 256, 64.5 / 128, sun);
        for (int tent = 0; tent < 2; tent++) {
            CHECK(cubemap_from_latlong_kernel(&ll, 16, 6, tent, &cube) == BN_OK);
            lag[tent] = fmax(lag[tent], centroid_lag(&cube, sun));
            cubemap_free(&cube);
        }
    }
    const double texel = 2.0 / 16;
    printf("sun centroid lag: box %.3f texels, tent %.3f texels\n", lag[0] / texel, lag[1] / texel);
    CHECK(lag[0] > 0.25 * texel, "the box must hold the sun in a texel (lag %.3g texels)", lag[0] / texel);
    CHECK(lag[1] < 0.1 * texel, "tent lag %.3g texels (box %.3g)", lag[1] / texel, lag[0] / texel);
    image_free(&ll);
}

int main(int argc, char **argv)
{
    if (test_shared_part(argc, argv)) {
        test_shared_or_skip("env");
        test_shared_pairs();
        test_pisa();
        return check_report();
    }
    test_geometry();
    test_resampling();
    test_tent();
    test_cross();
    return check_report();
}
