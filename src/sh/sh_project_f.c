// Float lat-long projection on CPU threads: the benchmark's plain C baseline, and a second implementation the
// GPU projection can be compared with. Same recurrence and loop order as sh_eval_f (sh_basis.c), evaluated on 8
// texels at once with GCC/Clang vector extensions, fused with the accumulation so no basis array is stored.
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "sh/sh.h"

#define LANES 8
typedef float v8f __attribute__((vector_size(LANES * sizeof(float))));

typedef struct fjob {
    const image *img;
    int order;
    uint32_t row0, row1;
    const float *sinphi, *cosphi; // per column
    double acc[SH_MAX_COEFFS][3];
} fjob;

static void *fjob_run(void *arg)
{
    fjob *job = arg;
    const image *img = job->img;
    const sh_recurrence_table *t = sh_table();
    const int order = job->order, n = sh_count(order);
    const uint32_t w = img->width;
    v8f ar[SH_MAX_COEFFS], ag[SH_MAX_COEFFS], ab[SH_MAX_COEFFS];
    memset(job->acc, 0, sizeof job->acc);
    for (uint32_t j = job->row0; j < job->row1; j++) {
        double theta = M_PI * (j + 0.5) / img->height;
        const float st = (float)sin(theta), ct = (float)cos(theta);
        const double omega = sh_latlong_solid_angle_sr(w, img->height, j);
        memset(ar, 0, sizeof(v8f) * n);
        memset(ag, 0, sizeof(v8f) * n);
        memset(ab, 0, sizeof(v8f) * n);
        const float *row = image_at(img, 0, j);
        for (uint32_t i0 = 0; i0 < w; i0 += LANES) {
            // lat-long direction (image/envmap.h): (sin theta sin phi, cos theta, -sin theta cos phi)
            v8f x, z, r, g, b;
            const v8f y = {ct, ct, ct, ct, ct, ct, ct, ct};
            for (int k = 0; k < LANES; k++) {
                uint32_t i = i0 + k < w ? i0 + k : w - 1;
                bool in = i0 + k < w;
                x[k] = st * job->sinphi[i];
                z[k] = -st * job->cosphi[i];
                r[k] = in ? row[4 * i + 0] : 0.0f;
                g[k] = in ? row[4 * i + 1] : 0.0f;
                b[k] = in ? row[4 * i + 2] : 0.0f;
            }
            v8f c = {1, 1, 1, 1, 1, 1, 1, 1}, s = {0};
            for (int m = 0; m < order; m++) {
                if (m > 0) {
                    v8f cn = x * c - y * s;
                    s = x * s + y * c;
                    c = cn;
                }
                v8f p2 = {0}, p1 = p2 + t->nmm_f[m];
                for (int l = m; l < order; l++) {
                    if (l > m) {
                        v8f p = t->a_f[l][m] * (z * p1 - t->b_f[l][m] * p2);
                        p2 = p1;
                        p1 = p;
                    }
                    if (m == 0) {
                        int k = sh_index(l, 0);
                        ar[k] += p1 * r, ag[k] += p1 * g, ab[k] += p1 * b;
                    } else {
                        int kp = sh_index(l, m), kn = sh_index(l, -m);
                        v8f yc = p1 * c, ys = p1 * s;
                        ar[kp] += yc * r, ag[kp] += yc * g, ab[kp] += yc * b;
                        ar[kn] += ys * r, ag[kn] += ys * g, ab[kn] += ys * b;
                    }
                }
            }
        }
        for (int k = 0; k < n; k++) {
            double sr = 0, sg = 0, sb = 0;
            for (int q = 0; q < LANES; q++) sr += ar[k][q], sg += ag[k][q], sb += ab[k][q];
            job->acc[k][0] += omega * sr;
            job->acc[k][1] += omega * sg;
            job->acc[k][2] += omega * sb;
        }
    }
    return NULL;
}

bn_result sh_project_latlong_f(int order, const image *img, int thread_count, const char *what, sh_coeffs *out)
{
    BN_CHECK(order >= 1 && order <= SH_MAX_ORDER && thread_count >= 1 && thread_count <= 64);
    sh_coeffs_zero(out, order);
    const uint32_t w = img->width;
    float *trig = bn_try_alloc((size_t)w * 2, sizeof(float), what);
    fjob *jobs = bn_try_alloc((size_t)thread_count, sizeof(fjob), what);
    pthread_t *tid = bn_try_alloc((size_t)thread_count, sizeof(pthread_t), what);
    bn_result res = BN_OK;
    if (!trig || !jobs || !tid) {
        res = BN_EFAIL;
        goto done;
    }
    for (uint32_t i = 0; i < w; i++) {
        double phi = 2.0 * M_PI * ((i + 0.5) / w - 0.5);
        trig[i] = (float)sin(phi);
        trig[w + i] = (float)cos(phi);
    }
    int started = 0;
    for (int k = 0; k < thread_count; k++) {
        jobs[k] = (fjob){.img = img, .order = order, .sinphi = trig, .cosphi = trig + w,
                         .row0 = (uint32_t)((uint64_t)img->height * k / thread_count),
                         .row1 = (uint32_t)((uint64_t)img->height * (k + 1) / thread_count)};
        if (k == 0) continue; // the calling thread takes the first block
        if (pthread_create(&tid[k], NULL, fjob_run, &jobs[k]) != 0) {
            log_error("%s: cannot start a projection thread", what);
            res = BN_EFAIL;
            break;
        }
        started = k;
    }
    if (res == BN_OK) fjob_run(&jobs[0]);
    for (int k = 1; k <= started; k++) pthread_join(tid[k], NULL);
    if (res != BN_OK) goto done;
    for (int k = 0; k < thread_count; k++)
        for (int q = 0; q < sh_count(order); q++)
            for (int ch = 0; ch < 3; ch++) out->c[q][ch] += jobs[k].acc[q][ch];
    for (int q = 0; q < sh_count(order); q++)
        for (int ch = 0; ch < 3; ch++)
            if (!isfinite(out->c[q][ch])) {
                log_error("%s: the map has non-finite texels (the projection is not finite)", what);
                sh_coeffs_zero(out, order);
                res = BN_EINPUT;
                goto done;
            }
done:
    free(trig);
    free(jobs);
    free(tid);
    return res;
}
