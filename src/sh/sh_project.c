// Double-precision projection of texel streams, mapped images and lat-long maps; exact sphere quadrature.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "image/envmap.h"
#include "sh/sh.h"

static bool texel_finite(const sh_texel *t)
{
    return isfinite(t->dir[0]) && isfinite(t->dir[1]) && isfinite(t->dir[2]) && isfinite(t->solid_angle_sr) &&
           isfinite(t->rgb[0]) && isfinite(t->rgb[1]) && isfinite(t->rgb[2]);
}

bn_result sh_project_stream_d(int order, uint64_t texel_count, sh_texel_source_fn source, void *user, const char *what,
                              sh_coeffs *out)
{
    BN_CHECK(order >= 1 && order <= SH_MAX_ORDER);
    sh_coeffs_zero(out, order);
    const int n = sh_count(order);
    sh_texel batch[SH_STREAM_BATCH];
    double part[SH_MAX_COEFFS][3], y[SH_MAX_COEFFS];
    for (uint64_t first = 0; first < texel_count; first += SH_STREAM_BATCH) {
        uint32_t count = (uint32_t)(texel_count - first < SH_STREAM_BATCH ? texel_count - first : SH_STREAM_BATCH);
        source(user, first, count, batch);
        memset(part, 0, sizeof part);
        for (uint32_t i = 0; i < count; i++) {
            const sh_texel *t = &batch[i];
            if (!texel_finite(t)) {
                log_error("%s: texel %llu has a non-finite value, direction or solid angle", what,
                          (unsigned long long)(first + i));
                sh_coeffs_zero(out, order);
                return BN_EINPUT;
            }
            sh_eval_d(order, t->dir, y);
            double r = t->rgb[0] * t->solid_angle_sr, g = t->rgb[1] * t->solid_angle_sr,
                   b = t->rgb[2] * t->solid_angle_sr;
            for (int k = 0; k < n; k++) {
                part[k][0] += y[k] * r;
                part[k][1] += y[k] * g;
                part[k][2] += y[k] * b;
            }
        }
        for (int k = 0; k < n; k++)
            for (int ch = 0; ch < 3; ch++) out->c[k][ch] += part[k][ch];
    }
    return BN_OK;
}

static void array_source(void *user, uint64_t first, uint32_t count, sh_texel *out)
{
    memcpy(out, (const sh_texel *)user + first, count * sizeof *out);
}

bn_result sh_project_texels_d(int order, const sh_texel *texels, size_t count, const char *what, sh_coeffs *out)
{
    return sh_project_stream_d(order, count, array_source, (void *)texels, what, out);
}

typedef struct image_source {
    const image *img;
    const sh_image_mapping *map;
} image_source;

static void image_texels(void *user, uint64_t first, uint32_t count, sh_texel *out)
{
    const image_source *s = user;
    uint32_t w = s->img->width;
    for (uint32_t i = 0; i < count; i++) {
        uint64_t k = first + i;
        uint32_t x = (uint32_t)(k % w), y = (uint32_t)(k / w);
        s->map->dir(s->map->user, x, y, out[i].dir);
        out[i].solid_angle_sr = s->map->solid_angles_sr ? s->map->solid_angles_sr[k] : s->map->solid_angle_sr(s->map->user, x, y);
        const float *p = image_at(s->img, x, y);
        out[i].rgb[0] = p[0], out[i].rgb[1] = p[1], out[i].rgb[2] = p[2];
    }
}

bn_result sh_project_image_d(int order, const image *img, const sh_image_mapping *map, const char *what, sh_coeffs *out)
{
    BN_CHECK(map->dir && (map->solid_angles_sr || map->solid_angle_sr));
    image_source s = {img, map};
    return sh_project_stream_d(order, (uint64_t)img->width * img->height, image_texels, &s, what, out);
}

// Omega_j = (2pi/W) (cos theta_j - cos theta_{j+1}) written without cancellation:
// cos a - cos b = 2 sin((a+b)/2) sin((b-a)/2) = 2 sin(theta_centre) sin(pi / (2H)).
double sh_latlong_solid_angle_sr(uint32_t width, uint32_t height, uint32_t row)
{
    double theta_c = M_PI * (row + 0.5) / height;
    return (2.0 * M_PI / width) * 2.0 * sin(theta_c) * sin(M_PI / (2.0 * height));
}

static void latlong_dir(void *user, uint32_t x, uint32_t y, double dir[3])
{
    const image *img = user;
    envmap_dir_d((x + 0.5) / img->width, (y + 0.5) / img->height, dir);
}

static double latlong_solid_angle(void *user, uint32_t x, uint32_t y)
{
    const image *img = user;
    return sh_latlong_solid_angle_sr(img->width, img->height, y);
}

void sh_latlong_mapping(const image *img, sh_image_mapping *map)
{
    *map = (sh_image_mapping){.dir = latlong_dir, .solid_angle_sr = latlong_solid_angle, .user = (void *)img};
}

bn_result sh_project_latlong_d(int order, const image *img, const char *what, sh_coeffs *out)
{
    sh_image_mapping map;
    sh_latlong_mapping(img, &map);
    return sh_project_image_d(order, img, &map, what, out);
}

// ---- quadrature ----------------------------------------------------------------------------------------------
// Gauss-Legendre nodes by Newton's method on P_n from the Tricomi initial guess cos(pi (i + 3/4) / (n + 1/2));
// weights 2 / ((1 - x^2) P_n'(x)^2) (Abramowitz & Stegun 25.4.29).
static void legendre_pn(int n, double x, double *pn, double *dpn)
{
    double p0 = 1.0, p1 = x;
    for (int k = 2; k <= n; k++) {
        double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
    }
    *pn = p1;
    *dpn = n * (x * p1 - p0) / (x * x - 1.0); // P_n' = n (x P_n - P_{n-1}) / (x^2 - 1)
}

void sh_gauss_legendre_d(int n, double *nodes, double *weights)
{
    BN_CHECK(n >= 1);
    for (int i = 0; i < n; i++) {
        double x = cos(M_PI * (i + 0.75) / (n + 0.5)), p, dp;
        for (int it = 0; it < 100; it++) {
            legendre_pn(n, x, &p, &dp);
            double dx = p / dp;
            x -= dx;
            if (fabs(dx) < 1e-15) break;
        }
        legendre_pn(n, x, &p, &dp);
        nodes[i] = x;
        weights[i] = 2.0 / ((1.0 - x * x) * dp * dp);
    }
}

bn_result sh_quadrature_create(int n_theta, int n_phi, sh_quadrature *q)
{
    BN_CHECK(n_theta >= 1 && n_phi >= 1);
    memset(q, 0, sizeof *q);
    size_t count = (size_t)n_theta * n_phi;
    double *nodes = bn_try_alloc((size_t)n_theta * 2, sizeof(double), "SH quadrature");
    q->dir = bn_try_alloc(count, sizeof *q->dir, "SH quadrature");
    q->weight_sr = bn_try_alloc(count, sizeof(double), "SH quadrature");
    if (!nodes || !q->dir || !q->weight_sr) {
        free(nodes);
        sh_quadrature_destroy(q);
        return BN_EFAIL;
    }
    double *weights = nodes + n_theta;
    sh_gauss_legendre_d(n_theta, nodes, weights);
    for (int i = 0; i < n_theta; i++) {
        double z = nodes[i], r = sqrt(fmax(0.0, 1.0 - z * z));
        for (int k = 0; k < n_phi; k++) {
            double phi = 2.0 * M_PI * (k + 0.5) / n_phi;
            size_t j = (size_t)i * n_phi + k;
            q->dir[j][0] = r * cos(phi);
            q->dir[j][1] = r * sin(phi);
            q->dir[j][2] = z;
            q->weight_sr[j] = weights[i] * 2.0 * M_PI / n_phi;
        }
    }
    q->count = (uint32_t)count;
    free(nodes);
    return BN_OK;
}

void sh_quadrature_destroy(sh_quadrature *q)
{
    free(q->dir);
    free(q->weight_sr);
    memset(q, 0, sizeof *q);
}
