// Ray/box and ray/triangle tests and the self-intersection offset: the GLSL twin of src/rt/ray.h, line for line
// (docs/rt.md; the derivations and citations are in ray.h). Include only (no buffers, no bindings).
// Values whose bit patterns matter are `precise` (no FMA contraction), as the C side is compiled without
// contraction: the watertight test needs the exact sign symmetry of its edge functions.
// Options (define before including): RT_NO_FP64 drops the double re-evaluation of uncertain edge-function signs
// for devices without shaderFloat64 (still watertight; rare false hits on triangles seen nearly edge-on).
// Known differences from C: GLSL division is exact to 2.5 ulp only, so t, u, v can differ from the C results in
// the last bits, and a hit within those bits of an edge or of tmax can go either way.
#ifndef RT_RAY_GLSL
#define RT_RAY_GLSL

#define RT_BOX_TFAR_SCALE 1.00000191
#define RT_DIR_PARALLEL (1.0 / 1180591620717411303424.0)
#define RT_PARALLEL_INV 1e30
#define RT_PARALLEL_REL (1.0 / 2097152.0)
#define RT_PARALLEL_ABS (1.0 / 8589934592.0)
#define RT_EDGE_REL_ERROR (1.0 / 4194304.0)
#define RT_GAMMA(n) (float(n) * 5.9604645e-8 / (1.0 - float(n) * 5.9604645e-8))
#define RT_OFFSET_ORIGIN (1.0 / 32.0)
#define RT_OFFSET_FLOAT_SCALE (1.0 / 65536.0)
#define RT_OFFSET_INT_SCALE 256.0

struct rt_ray_pre {
    vec3 org;
    vec3 inv_dir;
    vec3 box_org_lo, box_org_hi; // the origin against the low and high planes of a slab (ray.h)
    int kx, ky, kz;
    float sx, sy, sz;
    float tmin;
};

float rt_max3_(float a, float b, float c) { return max(max(a, b), c); }

rt_ray_pre rt_ray_prepare(vec3 org, vec3 dir, float tmin)
{
    rt_ray_pre r;
    r.org = org;
    vec3 a = abs(dir);
    // Slabs: 1/d, or for a direction component parallel to them the widened closed slab of ray.h.
    bvec3 parallel = lessThanEqual(a, vec3(rt_max3_(a.x, a.y, a.z) * RT_DIR_PARALLEL));
    vec3 e = max(abs(org) * RT_PARALLEL_REL, vec3(RT_PARALLEL_ABS));
    for (int k = 0; k < 3; k++) {
        r.inv_dir[k] = parallel[k] ? RT_PARALLEL_INV : 1.0 / dir[k];
        r.box_org_lo[k] = parallel[k] ? org[k] + e[k] : org[k];
        r.box_org_hi[k] = parallel[k] ? org[k] - e[k] : org[k];
    }
    int kz = (a.x >= a.y && a.x >= a.z) ? 0 : (a.y >= a.z ? 1 : 2);
    int kx = kz == 2 ? 0 : kz + 1;
    int ky = kx == 2 ? 0 : kx + 1;
    if (dir[kz] < 0.0) {
        int t = kx;
        kx = ky;
        ky = t;
    }
    r.kx = kx;
    r.ky = ky;
    r.kz = kz;
    r.sx = dir[kx] / dir[kz];
    r.sy = dir[ky] / dir[kz];
    r.sz = 1.0 / dir[kz];
    r.tmin = tmin;
    return r;
}

// Conservative slab test (Ize 2013), parallel slabs widened and closed (ray.h); *tnear = entry distance.
bool rt_box_hit(rt_ray_pre r, vec3 lo, vec3 hi, float tmax, out float tnear)
{
    vec3 t0 = (lo - r.box_org_lo) * r.inv_dir, t1 = (hi - r.box_org_hi) * r.inv_dir;
    vec3 tn = min(t0, t1), tf = max(t0, t1);
    tnear = max(max(tn.x, tn.y), max(tn.z, r.tmin));
    float tfar = min(min(min(tf.x, tf.y), tf.z) * RT_BOX_TFAR_SCALE, tmax);
    return tnear <= tfar;
}

bool rt_edge_uncertain_(float e, float p, float q) { return abs(e) <= RT_EDGE_REL_ERROR * (abs(p) + abs(q)); }

// Watertight ray/triangle test (Woop, Benthin & Wald 2013) with exact edge-function signs and a bound on the
// error of t (see ray.h). True for tmin <= t < tmax and t above its error bound; both windings hit.
// Barycentrics: hit = (1-u-v) v0 + u v1 + v v2.
bool rt_tri_hit(rt_ray_pre r, vec3 v0, vec3 v1, vec3 v2, float tmax, out float t_out, out float u_out, out float v_out)
{
    t_out = 0.0;
    u_out = 0.0;
    v_out = 0.0;
    precise vec3 A = v0 - r.org;
    precise vec3 B = v1 - r.org;
    precise vec3 C = v2 - r.org;
    precise float Ax = A[r.kx] - r.sx * A[r.kz], Ay = A[r.ky] - r.sy * A[r.kz];
    precise float Bx = B[r.kx] - r.sx * B[r.kz], By = B[r.ky] - r.sy * B[r.kz];
    precise float Cx = C[r.kx] - r.sx * C[r.kz], Cy = C[r.ky] - r.sy * C[r.kz];
    precise float pu = Cx * By, qu = Cy * Bx, pv = Ax * Cy, qv = Ay * Cx, pw = Bx * Ay, qw = By * Ax;
    precise float U = pu - qu, V = pv - qv, W = pw - qw;
#ifndef RT_NO_FP64
    if (rt_edge_uncertain_(U, pu, qu) || rt_edge_uncertain_(V, pv, qv) || rt_edge_uncertain_(W, pw, qw)) {
        U = float(double(Cx) * double(By) - double(Cy) * double(Bx));
        V = float(double(Ax) * double(Cy) - double(Ay) * double(Cx));
        W = float(double(Bx) * double(Ay) - double(By) * double(Ax));
    }
#endif
    if ((U < 0.0 || V < 0.0 || W < 0.0) && (U > 0.0 || V > 0.0 || W > 0.0)) return false;
    float det = U + V + W;
    if (det == 0.0) return false;
    float Az = r.sz * A[r.kz], Bz = r.sz * B[r.kz], Cz = r.sz * C[r.kz];
    float u = V / det, v = W / det;
    float dB = Bz - Az, dC = Cz - Az;
    float t = Az + u * dB + v * dC;
    if (!(t >= r.tmin && t < tmax)) return false;
    float dmax = rt_max3_(rt_max3_(abs(A.x), abs(A.y), abs(A.z)), rt_max3_(abs(B.x), abs(B.y), abs(B.z)),
                          rt_max3_(abs(C.x), abs(C.y), abs(C.z)));
    float xmax = rt_max3_(abs(Ax), abs(Bx), abs(Cx)), ymax = rt_max3_(abs(Ay), abs(By), abs(Cy));
    float zmax = rt_max3_(abs(Az), abs(Bz), abs(Cz));
    float e1x = Bx - Ax, e1y = By - Ay, e2x = Cx - Ax, e2y = Cy - Ay;
    float grad = abs(dB * e2y - dC * e1y) + abs(dC * e1x - dB * e2x);
    float dsum = abs(dB) + abs(dC);
    float dxy = RT_GAMMA(5) * 2.0 * dmax;
    float dt = (2.0 * dxy * grad + 8.0 * RT_GAMMA(2) * xmax * ymax * dsum) / abs(det) + RT_GAMMA(4) * dsum +
               RT_GAMMA(8) * zmax;
    if (!(t > dt)) return false;
    t_out = t;
    u_out = u;
    v_out = v;
    return true;
}

// Self-intersection offset (Waechter & Binder 2019, Ray Tracing Gems ch. 6): p moved along the unit geometric
// normal n (on the side the new ray leaves) by 256 ULPs per coordinate, or 1/65536 near the origin. tmin = 0.
vec3 rt_offset_ray(vec3 p, vec3 n)
{
    ivec3 of = ivec3(RT_OFFSET_INT_SCALE * n);
    // int overflow cannot happen for finite p and |of| <= 256
    vec3 pi = intBitsToFloat(floatBitsToInt(p) + ivec3(p.x < 0.0 ? -of.x : of.x, p.y < 0.0 ? -of.y : of.y,
                                                          p.z < 0.0 ? -of.z : of.z));
    return vec3(abs(p.x) < RT_OFFSET_ORIGIN ? p.x + RT_OFFSET_FLOAT_SCALE * n.x : pi.x,
                abs(p.y) < RT_OFFSET_ORIGIN ? p.y + RT_OFFSET_FLOAT_SCALE * n.y : pi.y,
                abs(p.z) < RT_OFFSET_ORIGIN ? p.z + RT_OFFSET_FLOAT_SCALE * n.z : pi.z);
}

#endif
