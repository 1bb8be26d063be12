// The path tracer's MIS weights and light-sampling density, NaN-free by construction: one source, read by GLSL
// (path_common.glsl, so path_trace.glsl) and by C (tests/test_path.c checks it over extreme inputs). Only float
// arithmetic, comparisons and ?: that mean the same in both languages.
//
// Why (issue 9): the power heuristic pa^2 / (pa^2 + pb^2) squares pdfs, so pdfs above 1.8e19 give inf / inf = NaN,
// and a light pdf p_A d^2 / max(cos, 1e-30) reaches 1e30 p_A d^2 at grazing angles; one NaN sample spoils a
// pixel's running mean for good. Here every pdf is first brought into [PATH_PDF_MIN, PATH_PDF_MAX] or to 0 (NaN,
// negative, inf and out-of-range values), the heuristic is written with the ratio of the smaller pdf to the larger
// (in [0, 1], so nothing overflows), and a light sample at a cosine at or below PATH_COS_MIN has pdf 0.
//
// Unbiasedness: a pdf of 0 means "this strategy does not make this sample". Light sampling skips exactly the
// samples whose cleaned pdf is 0, and the weight of the other strategy at such a sample is then 1 (power weight
// against 0), so the weights of the strategies that make a sample still sum to 1. What changes is only that the
// BSDF takes the whole weight for emitter points seen at cos <= 1e-6 (whose light samples would weigh
// p_A d^2 / cos >= 1e6 p_A d^2) and for pdfs outside [1e-30, 1e30]. With light sampling alone (no BSDF hits)
// the points at cos <= 1e-6 are left out: their share of the emitter's projected solid angle is below 1e-6.
#ifndef BOUNCE_PATH_MIS_H
#define BOUNCE_PATH_MIS_H

#if defined(__STDC__) || defined(__cplusplus)
#define PATH_MIS_FN static inline
#else
#define PATH_MIS_FN
#endif

// The range a pdf keeps: 1 / PATH_PDF_MIN <= PATH_PDF_MAX, so an estimator f / pdf stays finite, and the
// reciprocal of either bound is a normal float (GPUs divide by multiplying with a reciprocal and flush
// denormals to 0).
#define PATH_PDF_MIN 1e-30f
#define PATH_PDF_MAX 1e30f
#define PATH_COS_MIN 1e-6f

// A pdf as the weights use it: in [PATH_PDF_MIN, PATH_PDF_MAX], or 0 (for 0, below the range, negative and NaN:
// a NaN fails every comparison); above the range (inf included) it becomes PATH_PDF_MAX.
PATH_MIS_FN float path_pdf_clean(float p)
{
    return p >= PATH_PDF_MIN ? (p <= PATH_PDF_MAX ? p : PATH_PDF_MAX) : 0.0f;
}

// Power heuristic with beta = 2 (Veach & Guibas 1995): the weight of strategy a against b, pa^2 / (pa^2 + pb^2).
// With r = the smaller cleaned pdf over the larger (r in [0, 1]): 1 / (1 + r^2) when pa is the larger, else
// r^2 / (1 + r^2). In [0, 1] and finite for every float input: 0 when pa cleans to 0, 1 when pb does and pa
// does not; w(a, b) + w(b, a) = 1 up to rounding when both are positive.
PATH_MIS_FN float path_mis_power(float pa, float pb)
{
    float a = path_pdf_clean(pa), b = path_pdf_clean(pb);
    if (!(a > 0.0f)) return 0.0f;
    if (b <= a) {
        float r = b / a;
        return 1.0f / (1.0f + r * r);
    }
    float r = a / b, r2 = r * r;
    return r2 / (1.0f + r2);
}

// The solid-angle density of light sampling for a point y drawn with area density p_area, at squared distance
// d2 from the shaded point, seen under cosine cos_y at y: p_area d2 / cos_y (dir unit), or 0 (skip the light
// sample; the BSDF gets the whole weight) when cos_y <= PATH_COS_MIN or the density is outside
// [PATH_PDF_MIN, PATH_PDF_MAX] (an overflow to inf included). NaN inputs give 0.
PATH_MIS_FN float path_light_pdf_sa(float p_area, float d2, float cos_y)
{
    if (!(cos_y > PATH_COS_MIN)) return 0.0f;
    float p = p_area * d2 / cos_y;
    return p >= PATH_PDF_MIN && p <= PATH_PDF_MAX ? p : 0.0f;
}

#endif
