// Ray/box and ray/triangle tests and the self-intersection offset: the C side of shaders/rt_ray.glsl, written
// operation for operation like the GLSL so that CPU and GPU classify the same rays the same way (docs/rt.md).
//
// Floating point contract: every function here must be compiled without FMA contraction (a*b+c fused in one
// place but not in another breaks the exact sign symmetry the watertight test relies on). The translation units
// that include this header switch contraction off with the pragma below; the GLSL marks the same values
// `precise`.
#pragma once
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "core/vmath.h"

#if defined(__clang__)
#pragma clang fp contract(off)
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#endif

// Conservative slab test (Ize 2013, "Robust BVH Ray Traversal", JCGT 2(2)): a computed slab distance
// (b - o) * (1/d) carries a relative error of at most gamma(3) = 3 eps / (1 - 3 eps), eps = 2^-24, when 1/d is
// correctly rounded, and always has the exact sign (rounding keeps the sign of b - o, and 0 only when b = o);
// GLSL allows 2.5 ulp for 1/d, which makes it about 7 eps per distance. Scaling the far distance by 1 + 2 * (that
// bound) keeps every box the exact ray touches; we use 1 + 16 * 2^-23 (about 1 + 1.9e-6, more than twice the
// bound), which costs nothing measurable.
#define RT_BOX_TFAR_SCALE 1.00000191f
// Rays parallel to a slab. A direction component d_k with |d_k| <= 2^-70 max|d| (zero, or too small to matter
// over any distance a float scene spans) is not inverted: 1/0 = inf and 0 * inf = NaN would poison the min/max,
// and any finite stand-in for 1/d_k misclassifies the ray that lies exactly in a slab's boundary plane (an axis-
// aligned ray along an edge of a zero-thickness box: with d_k = +0 replaced by +tiny, b - o = 0 on the far
// side gives an exit distance of 0, and the box is rejected although the ray lies in it for every t). Instead the
// slab is closed and widened by e = max(2^-21 |o_k|, 2^-33) on both sides (more than the drift |d_k| t of a
// nearly parallel ray over 2^37 times |d|, and 4 ulps of o_k so that o_k +- e != o_k): the box side uses the origins
// o_k + e (against lo) and o_k - e (against hi) with 1/d_k = +RT_PARALLEL_INV, so that lo - (o_k + e) < 0 <
// hi - (o_k - e) exactly when o_k is in [lo - e, hi + e] (times 1e30: distances beyond any scene, of the right
// sign), and otherwise both distances have the same sign and reject the box. Nothing is ever 0 * inf, and on the
// other axes both origins are o_k itself, so their arithmetic is unchanged.
#define RT_DIR_PARALLEL (1.0f / 1180591620717411303424.0f) // 2^-70
#define RT_PARALLEL_INV 1e30f
#define RT_PARALLEL_REL (1.0f / 2097152.0f)                // 2^-21
#define RT_PARALLEL_ABS (1.0f / 8589934592.0f)             // 2^-33

// min/max as compare-and-select, like GLSL's (fminf/fmaxf are library calls because of their NaN rules).
static inline float rt_minf(float a, float b) { return a < b ? a : b; }
static inline float rt_maxf(float a, float b) { return a > b ? a : b; }

// Per-ray constants of the watertight test (Woop, Benthin & Wald 2013, "Watertight Ray/Triangle
// Intersection", JCGT 2(1)) and of the slab test.
typedef struct rt_ray_pre {
    float org[3];
    float inv_dir[3];
    float box_org_lo[3], box_org_hi[3]; // the origin against the low and high planes of a slab (see above)
    int kx, ky, kz;     // kz: dimension of largest |dir|; (kx, ky) the other two, swapped when dir[kz] < 0
    float sx, sy, sz;   // shear: sx = dir[kx]/dir[kz], sy = dir[ky]/dir[kz], sz = 1/dir[kz]
    float tmin;
} rt_ray_pre;

static inline float rt_max3_(float a, float b, float c) { return rt_maxf(rt_maxf(a, b), c); }

// The slab constants of axis k: 1/d, or the parallel form above.
static inline void rt_slab_prepare_(rt_ray_pre *r, int k, float o, float d, float dmax)
{
    bool parallel = fabsf(d) <= dmax * RT_DIR_PARALLEL;
    float e = rt_maxf(fabsf(o) * RT_PARALLEL_REL, RT_PARALLEL_ABS);
    r->inv_dir[k] = parallel ? RT_PARALLEL_INV : 1.0f / d;
    r->box_org_lo[k] = parallel ? o + e : o;
    r->box_org_hi[k] = parallel ? o - e : o;
}

static inline rt_ray_pre rt_ray_prepare(vec3 org, vec3 dir, float tmin)
{
    rt_ray_pre r;
    r.org[0] = org.x, r.org[1] = org.y, r.org[2] = org.z;
    float d[3] = {dir.x, dir.y, dir.z};
    // The axis along which the ray is longest becomes the ray-space z (ties go to the lower axis, as in GLSL).
    float ax = fabsf(dir.x), ay = fabsf(dir.y), az = fabsf(dir.z);
    float dmax = rt_max3_(ax, ay, az);
    rt_slab_prepare_(&r, 0, org.x, dir.x, dmax);
    rt_slab_prepare_(&r, 1, org.y, dir.y, dmax);
    rt_slab_prepare_(&r, 2, org.z, dir.z, dmax);
    int kz = (ax >= ay && ax >= az) ? 0 : (ay >= az ? 1 : 2);
    int kx = kz == 2 ? 0 : kz + 1;
    int ky = kx == 2 ? 0 : kx + 1;
    // Swapping x and y when the ray points down its z keeps the winding (the sign of det) meaningful; both
    // windings are accepted below, so this only affects which sign a front face gets.
    if (d[kz] < 0.0f) {
        int t = kx;
        kx = ky, ky = t;
    }
    r.kx = kx, r.ky = ky, r.kz = kz;
    r.sx = d[kx] / d[kz];
    r.sy = d[ky] / d[kz];
    r.sz = 1.0f / d[kz];
    r.tmin = tmin;
    return r;
}

// Slab test against one box; returns the entry distance in *tnear_out when the box overlaps [tmin, tmax].
static inline bool rt_box_hit(const rt_ray_pre *r, const float lo[3], const float hi[3], float tmax, float *tnear_out)
{
    float t0x = (lo[0] - r->box_org_lo[0]) * r->inv_dir[0], t1x = (hi[0] - r->box_org_hi[0]) * r->inv_dir[0];
    float t0y = (lo[1] - r->box_org_lo[1]) * r->inv_dir[1], t1y = (hi[1] - r->box_org_hi[1]) * r->inv_dir[1];
    float t0z = (lo[2] - r->box_org_lo[2]) * r->inv_dir[2], t1z = (hi[2] - r->box_org_hi[2]) * r->inv_dir[2];
    float tnear = rt_maxf(rt_maxf(rt_minf(t0x, t1x), rt_minf(t0y, t1y)), rt_maxf(rt_minf(t0z, t1z), r->tmin));
    float tfar = rt_minf(rt_minf(rt_maxf(t0x, t1x), rt_maxf(t0y, t1y)), rt_maxf(t0z, t1z)) * RT_BOX_TFAR_SCALE;
    tfar = rt_minf(tfar, tmax);
    *tnear_out = tnear;
    return tnear <= tfar;
}

// Watertight ray/triangle test (Woop, Benthin & Wald 2013, "Watertight Ray/Triangle Intersection", JCGT 2(1)).
// The vertices are translated to the ray origin and sheared so that the ray becomes the +z axis through (0, 0);
// the 2D edge functions
//   U = Cx By - Cy Bx,  V = Ax Cy - Ay Cx,  W = Bx Ay - By Ax
// are the signed doubled areas of the triangles (origin, B, C), (origin, C, A), (origin, A, B), and the ray hits
// when they do not have strictly mixed signs (zero counts as inside, so edges and vertices are closed).
//
// Why no ray leaks between two triangles sharing an edge PQ: a shared vertex is translated and sheared by the
// same float operations in both triangles, so it gets bit-identical ray-space coordinates; the edge function of
// PQ is Px Qy - Py Qx in one triangle and Qx Py - Qy Px in the other, and IEEE rounding makes the second exactly
// the negation of the first. So the two triangles see opposite signs (or both zero) for their common edge, and a
// ray crossing the edge is accepted by at least one of them; the same holds around a shared vertex.
//
// Exact signs: a float edge function can have the wrong sign when the true value is within rounding of zero,
// e.g. for a small triangle far from the origin that lies nearly in a plane with the ray; if all three come out
// with the same sign the ray "hits" a triangle it passes far from, at a meaningless t. Where the paper re-evaluates
// in double when an edge function is exactly 0, we re-evaluate all three whenever one is within its rounding
// error bound: with p = fl(a d), q = fl(b c), |fl(p - q) - (a d - b c)| <= u (|a d| + |b c|) (u = 2^-24), so
// |fl(p - q)| > 2^-22 (|p| + |q|) guarantees the float sign, and otherwise the double value (products of floats
// are exact in double, the difference is rounded once) has the exact sign. Rounded back to float it keeps that
// sign, so the signs of U, V, W are the exact ones for the float ray-space vertices, and the re-evaluation stays
// symmetric (exact negation) on shared edges: watertightness is kept. Once the signs agree, det = U + V + W has
// no cancellation and t = T / det is a convex combination of the vertex depths.
// GLSL needs shaderFloat64 for the re-evaluation; rt_ray.glsl compiled with RT_NO_FP64 keeps the float signs
// (still watertight, but with the rare false hits described above).
//
// Distance: t is the barycentric mix of the vertex depths Z_i = sz A_i[kz] (in units of |dir|), evaluated as
// t = Z_0 + u (Z_1 - Z_0) + v (Z_2 - Z_0) rather than the paper's T / det = sum e_i Z_i / det: for a small
// triangle far from the origin both are the same number, but the errors of u and v then multiply the depth
// differences (about the triangle's extent along the ray) instead of the depths themselves.
// Near zero, t can still be rounding noise: for a ray that leaves a point (almost) on the triangle, a plane that
// lies behind the origin can come out at a small positive t. As in pbrt-v3 (Pharr, Jakob & Humphreys, 3rd ed.,
// section 3.9.6), a hit is accepted only if t exceeds a conservative bound dt on its own error. Our bound is
// derived in the sheared frame, where t = z(0, 0) of the plane through the three vertices, with
// gamma(n) = n u / (1 - n u), u = 2^-24:
//  - lateral coordinates are off by at most dxy = gamma(5) 2 Dmax (Dmax: largest |translated coordinate|;
//    |sx|, |sy| <= 1). Moving vertex i by delta changes the interpolated depth at a point with barycentrics b by
//    -b_i grad(z).delta, so at a point inside (sum |b_i| = 1) by at most dxy |grad z|_1, and
//    |grad z|_1 |det| = |dB e2y - dC e1y| + |dC e1x - dB e2x| (e1 = B - A, e2 = C - A, dB = Bz - Az, dC = Cz - Az);
//  - the products of the edge functions are off by at most gamma(2) |p|, which moves the barycentrics by at
//    most 4 gamma(2) Xmax Ymax / |det| each, and since they still sum to 1 the depth by that times
//    |dB| + |dC|;
//  - the depths themselves by gamma(3) Zmax, and evaluating t = Az + u dB + v dC rounds a few times more.
// So  dt = (2 dxy |grad z|_1 |det| + 8 gamma(2) Xmax Ymax (|dB| + |dC|)) / |det| + gamma(4) (|dB| + |dC|)
//          + gamma(8) Zmax,
// with factors of 2 over the first-order terms for the rounding of the bound itself and GLSL's 2.5-ulp
// division. dt exceeds a true t only for rays within about 1e-6 radians of the triangle's plane, or for hits
// closer than ~1e-6 of the triangle's distance to the origin: exactly the self-intersections to reject. Only hits
// that passed the edge test pay for this.
//
// Returns true for tmin <= t < tmax and t > dt; both windings hit. Barycentrics: hit = (1-u-v) v0 + u v1 + v v2.
#define RT_EDGE_REL_ERROR (1.0f / 4194304.0f) // 2^-22
#define RT_GAMMA(n) ((float)(n) * 5.9604645e-8f / (1.0f - (float)(n) * 5.9604645e-8f))

static inline bool rt_edge_uncertain_(float e, float p, float q)
{
    return fabsf(e) <= RT_EDGE_REL_ERROR * (fabsf(p) + fabsf(q));
}

static inline bool rt_tri_hit(const rt_ray_pre *r, vec3 v0, vec3 v1, vec3 v2, float tmax, float *t_out, float *u_out,
                              float *v_out)
{
    float A[3] = {v0.x - r->org[0], v0.y - r->org[1], v0.z - r->org[2]};
    float B[3] = {v1.x - r->org[0], v1.y - r->org[1], v1.z - r->org[2]};
    float C[3] = {v2.x - r->org[0], v2.y - r->org[1], v2.z - r->org[2]};
    const int kx = r->kx, ky = r->ky, kz = r->kz;
    float Ax = A[kx] - r->sx * A[kz], Ay = A[ky] - r->sy * A[kz];
    float Bx = B[kx] - r->sx * B[kz], By = B[ky] - r->sy * B[kz];
    float Cx = C[kx] - r->sx * C[kz], Cy = C[ky] - r->sy * C[kz];
    float pu = Cx * By, qu = Cy * Bx, pv = Ax * Cy, qv = Ay * Cx, pw = Bx * Ay, qw = By * Ax;
    float U = pu - qu, V = pv - qv, W = pw - qw;
    if (rt_edge_uncertain_(U, pu, qu) || rt_edge_uncertain_(V, pv, qv) || rt_edge_uncertain_(W, pw, qw)) {
        U = (float)((double)Cx * (double)By - (double)Cy * (double)Bx);
        V = (float)((double)Ax * (double)Cy - (double)Ay * (double)Cx);
        W = (float)((double)Bx * (double)Ay - (double)By * (double)Ax);
    }
    if ((U < 0.0f || V < 0.0f || W < 0.0f) && (U > 0.0f || V > 0.0f || W > 0.0f)) return false;
    float det = U + V + W;
    if (det == 0.0f) return false;
    float Az = r->sz * A[kz], Bz = r->sz * B[kz], Cz = r->sz * C[kz];
    float u = V / det, v = W / det;
    float dB = Bz - Az, dC = Cz - Az;
    float t = Az + u * dB + v * dC;
    if (!(t >= r->tmin && t < tmax)) return false; // also rejects NaN
    float dmax = rt_max3_(rt_max3_(fabsf(A[0]), fabsf(A[1]), fabsf(A[2])), rt_max3_(fabsf(B[0]), fabsf(B[1]), fabsf(B[2])),
                          rt_max3_(fabsf(C[0]), fabsf(C[1]), fabsf(C[2])));
    float xmax = rt_max3_(fabsf(Ax), fabsf(Bx), fabsf(Cx)), ymax = rt_max3_(fabsf(Ay), fabsf(By), fabsf(Cy));
    float zmax = rt_max3_(fabsf(Az), fabsf(Bz), fabsf(Cz));
    float e1x = Bx - Ax, e1y = By - Ay, e2x = Cx - Ax, e2y = Cy - Ay;
    float grad = fabsf(dB * e2y - dC * e1y) + fabsf(dC * e1x - dB * e2x); // |grad z|_1 |det|
    float dsum = fabsf(dB) + fabsf(dC);
    float dxy = RT_GAMMA(5) * 2.0f * dmax;
    float dt = (2.0f * dxy * grad + 8.0f * RT_GAMMA(2) * xmax * ymax * dsum) / fabsf(det) + RT_GAMMA(4) * dsum +
               RT_GAMMA(8) * zmax;
    if (!(t > dt)) return false;
    *t_out = t;
    *u_out = u;
    *v_out = v;
    return true;
}

// Self-intersection: offset a surface point p along the geometric normal n (unit, on the side the new ray
// leaves) by a fixed number of float ULPs, after Waechter & Binder 2019, "A Fast and Robust Method for Avoiding
// Self-Intersection", Ray Tracing Gems ch. 6. The error of a computed hit point is proportional to the magnitude
// of its coordinates, so offsetting each coordinate by 256 ULPs of itself (times |n| along that axis) moves it off
// the plane by more than that error at any scale. Near the origin (|p| < 1/32) ULPs become tiny and a fixed
// absolute offset of 1/65536 m along n is used instead. Use it with tmin = 0. p should come from the
// barycentrics (rt_hit_point), which is more accurate than org + t dir.
#define RT_OFFSET_ORIGIN (1.0f / 32.0f)
#define RT_OFFSET_FLOAT_SCALE (1.0f / 65536.0f)
#define RT_OFFSET_INT_SCALE 256.0f

static inline float rt_offset_coord_(float p, float n)
{
    int32_t of = (int32_t)(RT_OFFSET_INT_SCALE * n);
    int32_t bits;
    memcpy(&bits, &p, 4);
    // Integer arithmetic on the bit pattern: in unsigned to keep the wrap-around defined (it never wraps for
    // finite p and |of| <= 256).
    uint32_t ub = (uint32_t)bits + (uint32_t)(p < 0.0f ? -of : of);
    float pi;
    memcpy(&pi, &ub, 4);
    return fabsf(p) < RT_OFFSET_ORIGIN ? p + RT_OFFSET_FLOAT_SCALE * n : pi;
}

static inline vec3 rt_offset_ray(vec3 p, vec3 n)
{
    return v3(rt_offset_coord_(p.x, n.x), rt_offset_coord_(p.y, n.y), rt_offset_coord_(p.z, n.z));
}
