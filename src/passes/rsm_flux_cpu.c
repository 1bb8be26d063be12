// Flux importance sampling of the RSM (--sampling flux): the C twin of shaders/rsm_flux.comp (prefix sums and the
// drawn texels, float, the shader's operations in its order) and of the gather's flux branch (gather_flux in
// rsm_gather.comp; double sums, float where the shader's texel selection depends on rounding). docs/rsm.md,
// "Importance sampling", derives the estimator.
#include <math.h>
#include <string.h>

#include "image/image.h"
#include "passes/rsm.h"

void rsm_flux_split(uint32_t n, float share, uint32_t light_count, uint32_t *np, uint32_t *nf)
{
    uint32_t f = (uint32_t)lrintf((float)n * (share > 0 ? share : RSM_DEFAULT_FLUX_SHARE));
    if (f > n) f = n;
    *np = n - f;
    *nf = f * (light_count ? light_count : 1);
}

float rsm_texel_lum_cpu(const rsm_layer_cpu *m, uint32_t i, uint32_t j)
{
    vec3 rho;
    float q = rsm_texel_decode(m, i, j, NULL, &rho);
    float cx = rho.x * m->light.color.x, cy = rho.y * m->light.color.y, cz = rho.z * m->light.color.z;
    return fmaxf(q, 0.0f) * (0.2126f * cx + 0.7152f * cy + 0.0722f * cz);
}

size_t rsm_flux_cdf_count(uint32_t S, uint32_t L)
{
    return (size_t)L * S * S + (size_t)L * S;
}

void rsm_flux_build_cpu(const rsm_layer_cpu *maps, uint32_t L, float *cdf)
{
    uint32_t S = maps[0].size, R = S * L;
    size_t base = (size_t)S * R;
    for (uint32_t r = 0; r < R; r++) {
        float acc = 0.0f;
        for (uint32_t i = 0; i < S; i++) {
            acc += rsm_texel_lum_cpu(&maps[r / S], i, r % S);
            cdf[(size_t)r * S + i] = acc;
        }
    }
    float acc = 0.0f;
    for (uint32_t r = 0; r < R; r++) {
        acc += cdf[(size_t)r * S + S - 1];
        cdf[base + r] = acc;
    }
}

static uint32_t search(const float *cdf, uint32_t n, float t)
{
    uint32_t lo = 0, hi = n - 1;
    while (lo < hi) {
        uint32_t mid = (lo + hi) >> 1;
        if (cdf[mid] > t) hi = mid;
        else lo = mid + 1;
    }
    return lo;
}

static float fractf(float x) { return x - floorf(x); }

static float radical_inverse24(uint32_t k)
{
    k = (k << 16) | (k >> 16);
    k = ((k & 0x00ff00ffu) << 8) | ((k & 0xff00ff00u) >> 8);
    k = ((k & 0x0f0f0f0fu) << 4) | ((k & 0xf0f0f0f0u) >> 4);
    k = ((k & 0x33333333u) << 2) | ((k & 0xccccccccu) >> 2);
    k = ((k & 0x55555555u) << 1) | ((k & 0xaaaaaaaau) >> 1);
    return (float)(k >> 8) * (1.0f / 16777216.0f);
}

static uint32_t float_bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    return u;
}

static float bits_float(uint32_t u)
{
    float f;
    memcpy(&f, &u, 4);
    return f;
}

void rsm_flux_draw_cpu(const float *cdf, uint32_t S, uint32_t L, uint32_t nf, float offset, float offset2, uint32_t (*out)[4],
                       float *total)
{
    uint32_t R = S * L;
    const float *marg = cdf + (size_t)S * R;
    *total = marg[R - 1];
    for (uint32_t m = 0; m < RSM_FLUX_SETS * nf; m++) {
        uint32_t b = m / nf, k = m % nf;
        float u = ((float)k + fractf((float)b * (1.0f / 16.0f) + offset)) / (float)nf;
        float t = u * *total;
        uint32_t r = search(marg, R, t);
        float t2 = t - (r > 0 ? marg[r - 1] : 0.0f);
        const float *row = cdf + (size_t)r * S;
        uint32_t i = search(row, S, t2);
        float c0 = i > 0 ? row[i - 1] : 0.0f, c1 = row[i];
        float fx = c1 > c0 ? fminf(fmaxf((t2 - c0) / (c1 - c0), 0.0f), 0.99999994f) : 0.5f;
        float fy = fractf(radical_inverse24(k) + (float)b * (1.0f / 16.0f) + offset2);
        out[m][0] = i | ((r % S) << 16), out[m][1] = r / S, out[m][2] = float_bits(fx), out[m][3] = float_bits(fy);
    }
}

// The offset of the pattern's radius jitter and its rotation at a gathering cell (rsm_gather.comp, gather).
static void cell_set(uint32_t flags, float rotation_turns, uint32_t px, uint32_t py, uint32_t *b, float *turns)
{
    static const uint32_t bayer[16] = {0, 8, 2, 10, 12, 4, 14, 6, 3, 11, 1, 9, 15, 7, 13, 5};
    if (flags & RSM_FLAG_ROTATE) {
        uint32_t h = (uint32_t)(rsm_pixel_turns(px, py, 0.0f) * 16.0f);
        *b = h < 15 ? h : 15;
        *turns = rsm_pixel_turns(px, py, rotation_turns);
    } else if (flags & RSM_FLAG_INTERLEAVE) {
        *b = bayer[(py & 3u) * 4u + (px & 3u)];
        *turns = rsm_interleave_turns(px, py, rotation_turns);
    } else {
        *b = 0, *turns = rotation_turns;
    }
}

void rsm_gather_flux_cpu(const rsm_layer_cpu *maps, uint32_t L, const float (*table)[4], uint32_t np, uint32_t nf, float r_max,
                         const uint32_t (*drawn)[4], float total, uint32_t flags, float rotation_turns, float jitter_turns,
                         uint32_t px, uint32_t py, vec3 x, vec3 nrm, double E[3])
{
    E[0] = E[1] = E[2] = 0;
    uint32_t b;
    float turns;
    cell_set(flags, rotation_turns, px, py, &b, &turns);
    float c = cosf(2.0f * (float)M_PI * turns), s = sinf(2.0f * (float)M_PI * turns);
    float jr = fractf(jitter_turns + ((float)b + 0.5f) * (1.0f / 16.0f));
    double kf = (double)nf / fmax(total, 1e-30);
    float st[RSM_MAX_LAYERS][2];
    for (uint32_t l = 0; l < L; l++) {
        const rsm_layer_cpu *m = &maps[l];
        uint32_t S = m->size;
        double S2 = (double)S * S, acc[3] = {0, 0, 0};
        rsm_project_cpu(&m->light, x, st[l]);
        for (uint32_t k = 0; k < np; k++) {
            const float *t = table[k];
            float xi1 = fmaxf(((float)k + jr) / (float)np, 1e-7f);
            float dx = t[0] / t[3], dy = t[1] / t[3];
            float u = st[l][0] + (r_max * xi1) * (c * dx - s * dy), v = st[l][1] + (r_max * xi1) * (s * dx + c * dy);
            if (!(u >= 0.0f && v >= 0.0f && u < 1.0f && v < 1.0f)) continue;
            int ti = (int)floorf(u * (float)S), tj = (int)floorf(v * (float)S);
            ti = ti < 0 ? 0 : ti > (int)S - 1 ? (int)S - 1 : ti;
            tj = tj < 0 ? 0 : tj > (int)S - 1 ? (int)S - 1 : tj;
            double dens = np / (2.0 * M_PI * r_max * r_max * xi1) + kf * S2 * rsm_texel_lum_cpu(m, (uint32_t)ti, (uint32_t)tj);
            rsm_texel_term_cpu(m, (uint32_t)ti, (uint32_t)tj, x, nrm, S2 / dens, acc);
        }
        E[0] += acc[0] * m->light.color.x, E[1] += acc[1] * m->light.color.y, E[2] += acc[2] * m->light.color.z;
    }
    if (total > 0.0f && L > 0) {
        for (uint32_t k = 0; k < nf; k++) {
            const uint32_t *e = drawn[k];
            uint32_t l = e[1], i = e[0] & 0xffffu, j = e[0] >> 16;
            const rsm_layer_cpu *m = &maps[l];
            float fs = (float)m->size;
            float u = ((float)i + bits_float(e[2])) / fs - st[l][0], v = ((float)j + bits_float(e[3])) / fs - st[l][1];
            double r = sqrt((double)u * u + (double)v * v), S2 = (double)fs * fs;
            double pp = r < r_max && r > 0 ? np / (2.0 * M_PI * r * r_max) : 0.0;
            double dens = pp + kf * S2 * rsm_texel_lum_cpu(m, i, j);
            double acc[3] = {0, 0, 0};
            if (dens > 0) rsm_texel_term_cpu(m, i, j, x, nrm, S2 / dens, acc);
            E[0] += acc[0] * m->light.color.x, E[1] += acc[1] * m->light.color.y, E[2] += acc[2] * m->light.color.z;
        }
    }
    for (int k = 0; k < 3; k++) E[k] /= M_PI;
}
