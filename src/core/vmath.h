// Small float vector/matrix math. Matrices are column-major (m[col*4 + row]), as in glTF and GLSL.
// World space is glTF's: +Y up, right-handed, metres. Cameras look down -Z in their own frame.
// Projection matrices map to Vulkan clip space directly: x right, y DOWN (row 0 of an image is the top),
// depth 0 (near) .. 1 (far).
#pragma once
#include <math.h>
#include <stdbool.h>
#include <string.h>

typedef struct vec2 { float x, y; } vec2;
typedef struct vec3 { float x, y, z; } vec3;
typedef struct vec4 { float x, y, z, w; } vec4;
typedef struct mat4 { float m[16]; } mat4;
typedef struct quat { float x, y, z, w; } quat;

static inline vec3 v3(float x, float y, float z) { return (vec3){x, y, z}; }
static inline vec3 v3_add(vec3 a, vec3 b) { return v3(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline vec3 v3_sub(vec3 a, vec3 b) { return v3(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline vec3 v3_mul(vec3 a, vec3 b) { return v3(a.x * b.x, a.y * b.y, a.z * b.z); }
static inline vec3 v3_scale(vec3 a, float s) { return v3(a.x * s, a.y * s, a.z * s); }
static inline vec3 v3_madd(vec3 a, vec3 b, float s) { return v3(a.x + b.x * s, a.y + b.y * s, a.z + b.z * s); }
static inline float v3_dot(vec3 a, vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline vec3 v3_cross(vec3 a, vec3 b)
{
    return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static inline float v3_len(vec3 a) { return sqrtf(v3_dot(a, a)); }
static inline vec3 v3_norm(vec3 a)
{
    float l = v3_len(a);
    return l > 0 ? v3_scale(a, 1.0f / l) : v3(0, 0, 0);
}
static inline vec3 v3_min(vec3 a, vec3 b) { return v3(fminf(a.x, b.x), fminf(a.y, b.y), fminf(a.z, b.z)); }
static inline vec3 v3_max(vec3 a, vec3 b) { return v3(fmaxf(a.x, b.x), fmaxf(a.y, b.y), fmaxf(a.z, b.z)); }
static inline vec3 v3_load(const float *p) { return v3(p[0], p[1], p[2]); }
static inline void v3_store(float *p, vec3 a) { p[0] = a.x, p[1] = a.y, p[2] = a.z; }
static inline float v3_get(vec3 a, int i) { return i == 0 ? a.x : i == 1 ? a.y : a.z; }

// Any unit vector perpendicular to n, then the third: a right-handed frame (t, b, n).
// Duff et al. 2017, "Building an Orthonormal Basis, Revisited".
static inline void v3_frame(vec3 n, vec3 *t, vec3 *b)
{
    float s = copysignf(1.0f, n.z);
    float a = -1.0f / (s + n.z);
    float c = n.x * n.y * a;
    *t = v3(1.0f + s * n.x * n.x * a, s * c, -s * n.x);
    *b = v3(c, s + n.y * n.y * a, -n.y);
}

static inline mat4 m4_identity(void)
{
    mat4 r = {{0}};
    r.m[0] = r.m[5] = r.m[10] = r.m[15] = 1;
    return r;
}
static inline float m4_at(const mat4 *a, int row, int col) { return a->m[col * 4 + row]; }
static inline mat4 m4_mul(mat4 a, mat4 b)
{
    mat4 r;
    for (int c = 0; c < 4; c++)
        for (int rr = 0; rr < 4; rr++) {
            float s = 0;
            for (int k = 0; k < 4; k++) s += a.m[k * 4 + rr] * b.m[c * 4 + k];
            r.m[c * 4 + rr] = s;
        }
    return r;
}
static inline vec4 m4_mul_v4(mat4 a, vec4 v)
{
    const float *m = a.m;
    return (vec4){m[0] * v.x + m[4] * v.y + m[8] * v.z + m[12] * v.w, m[1] * v.x + m[5] * v.y + m[9] * v.z + m[13] * v.w,
                  m[2] * v.x + m[6] * v.y + m[10] * v.z + m[14] * v.w, m[3] * v.x + m[7] * v.y + m[11] * v.z + m[15] * v.w};
}
static inline vec3 m4_point(mat4 a, vec3 p)
{
    vec4 r = m4_mul_v4(a, (vec4){p.x, p.y, p.z, 1});
    return v3(r.x, r.y, r.z);
}
static inline vec3 m4_dir(mat4 a, vec3 d)
{
    vec4 r = m4_mul_v4(a, (vec4){d.x, d.y, d.z, 0});
    return v3(r.x, r.y, r.z);
}
static inline mat4 m4_transpose(mat4 a)
{
    mat4 r;
    for (int c = 0; c < 4; c++)
        for (int rr = 0; rr < 4; rr++) r.m[c * 4 + rr] = a.m[rr * 4 + c];
    return r;
}
static inline float m4_det3(mat4 a) // determinant of the upper-left 3x3 (sign tells a mirroring transform)
{
    const float *m = a.m;
    return m[0] * (m[5] * m[10] - m[9] * m[6]) - m[4] * (m[1] * m[10] - m[9] * m[2]) + m[8] * (m[1] * m[6] - m[5] * m[2]);
}
// General inverse (cofactors); returns false for a singular matrix.
bool m4_inverse(mat4 a, mat4 *out);
mat4 m4_translate(vec3 t);
mat4 m4_scale(vec3 s);
mat4 m4_from_quat(quat q); // glTF rotation (x, y, z, w), normalised first
mat4 m4_trs(vec3 t, quat r, vec3 s);
mat4 m4_rotate_axis(vec3 axis, float angle_rad);
// View matrix (world -> camera) looking from eye at target.
mat4 m4_look_at(vec3 eye, vec3 target, vec3 up);
// Perspective for Vulkan clip space; yfov in radians, aspect = width/height; zfar = 0 means infinite.
mat4 m4_perspective(float yfov, float aspect, float znear, float zfar);
// Orthographic for Vulkan clip space; half extents xmag, ymag.
mat4 m4_ortho(float xmag, float ymag, float znear, float zfar);
