#include "image/ibl.h"

#include <math.h>

#include "image/cubemap.h"
#include "image/envmap.h"

void ibl_hammersley(uint32_t k, uint32_t n, double out[2])
{
    uint32_t b = k;
    b = (b << 16) | (b >> 16);
    b = ((b & 0x55555555u) << 1) | ((b & 0xAAAAAAAAu) >> 1);
    b = ((b & 0x33333333u) << 2) | ((b & 0xCCCCCCCCu) >> 2);
    b = ((b & 0x0F0F0F0Fu) << 4) | ((b & 0xF0F0F0F0u) >> 4);
    b = ((b & 0x00FF00FFu) << 8) | ((b & 0xFF00FF00u) >> 8);
    out[0] = (k + 0.5) / n;
    out[1] = b * 2.3283064365386963e-10; // 2^-32
}

void ibl_ggx_sample_h(double alpha, const double u[2], double h[3])
{
    double a2 = alpha * alpha, c2 = (1 - u[0]) / (1 + (a2 - 1) * u[0]);
    double c = sqrt(c2), s = sqrt(fmax(0, 1 - c2)), phi = 2 * M_PI * u[1];
    h[0] = s * cos(phi), h[1] = s * sin(phi), h[2] = c;
}

// Height-correlated Smith G2 / (4 n.l n.v), isotropic (brdf_gltf.h's bg_ggx_v).
static double smith_v(double a2, double nl, double nv)
{
    return 0.5 / (nl * sqrt(a2 + (1 - a2) * nv * nv) + nv * sqrt(a2 + (1 - a2) * nl * nl));
}

static double pow5(double x) { return x * x * x * x * x; }

void ibl_dfg_d(double mu, double roughness, uint32_t samples, double out[3])
{
    mu = fmin(fmax(mu, 1e-4), 1);
    double alpha = fmax(roughness * roughness, IBL_ALPHA_MIN), a2 = alpha * alpha;
    double v[3] = {sqrt(1 - mu * mu), 0, mu};
    double a = 0, b = 0, c = 0;
    for (uint32_t k = 0; k < samples; k++) {
        double u[2], h[3];
        ibl_hammersley(k, samples, u);
        // Specular: h ~ D(h) (n.h), l = reflect(-v, h); the estimator of integral D V (n.l) dl is
        // D V (n.l) / (D (n.h) / (4 v.h)) = 4 V (n.l) (v.h) / (n.h).
        ibl_ggx_sample_h(alpha, u, h);
        double vh = v[0] * h[0] + v[2] * h[2], lz = 2 * vh * h[2] - v[2];
        if (vh > 0 && lz > 0) {
            double w = 4 * smith_v(a2, lz, mu) * lz * vh / h[2], f = pow5(1 - vh);
            a += (1 - f) * w, b += f * w;
        }
        // Diffuse weight: l ~ (n.l) / pi (Malley), estimator 1 - (1 - v.h)^5.
        double r = sqrt(u[0]), phi = 2 * M_PI * u[1];
        double l[3] = {r * cos(phi), r * sin(phi), sqrt(fmax(0, 1 - u[0]))};
        double hx = l[0] + v[0], hy = l[1], hz = l[2] + v[2], len = sqrt(hx * hx + hy * hy + hz * hz);
        double vh2 = len > 0 ? (v[0] * hx + v[2] * hz) / len : 1;
        c += 1 - pow5(1 - fmin(fmax(vh2, 0), 1));
    }
    out[0] = a / samples, out[1] = b / samples, out[2] = c / samples;
}

void ibl_dfg_table(uint32_t size, uint32_t samples, float *out)
{
    for (uint32_t j = 0; j < size; j++)
        for (uint32_t i = 0; i < size; i++) {
            double e[3];
            ibl_dfg_d((i ? i : 0.5) / (size - 1), (double)j / (size - 1), samples, e);
            float *o = out + 4 * ((size_t)j * size + i);
            o[0] = (float)e[0], o[1] = (float)e[1], o[2] = (float)e[2], o[3] = 0;
        }
}

void ibl_prefilter_d(const image *env, uint32_t width, uint32_t height, double roughness, uint32_t samples, uint32_t row0,
                     uint32_t row1, float *out)
{
    double alpha = fmax(roughness * roughness, IBL_ALPHA_MIN);
    for (uint32_t y = row0; y < row1 && y < height; y++)
        for (uint32_t x = 0; x < width; x++) {
            double n[3];
            envmap_dir_d((x + 0.5) / width, (y + 0.5) / height, n);
            // A frame about n (Frisvad's construction, Duff et al. 2017 "Building an orthonormal basis, revisited").
            double sg = n[2] >= 0 ? 1 : -1, a = -1 / (sg + n[2]), b = n[0] * n[1] * a;
            double t[3] = {1 + sg * n[0] * n[0] * a, sg * b, -sg * n[0]}, bt[3] = {b, sg + n[1] * n[1] * a, -n[1]};
            double acc[4] = {0}, wsum = 0;
            for (uint32_t k = 0; k < samples; k++) {
                double u[2], hl[3], h[3], l[3], rgba[4];
                ibl_hammersley(k, samples, u);
                ibl_ggx_sample_h(alpha, u, hl);
                for (int q = 0; q < 3; q++) h[q] = hl[0] * t[q] + hl[1] * bt[q] + hl[2] * n[q];
                double nh = hl[2]; // v = n: l = 2 (n.h) h - n, n.l = 2 (n.h)^2 - 1
                double nl = 2 * nh * nh - 1;
                if (nl <= 0) continue;
                for (int q = 0; q < 3; q++) l[q] = 2 * nh * h[q] - n[q];
                latlong_sample_d(env, l, rgba);
                for (int q = 0; q < 4; q++) acc[q] += nl * rgba[q];
                wsum += nl;
            }
            float *o = out + 4 * ((size_t)y * width + x);
            for (int q = 0; q < 4; q++) o[q] = (float)(wsum > 0 ? acc[q] / wsum : 0);
        }
}
