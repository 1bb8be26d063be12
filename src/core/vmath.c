#include "core/vmath.h"

bool m4_inverse(mat4 a, mat4 *out)
{
    const float *m = a.m;
    float inv[16];
    inv[0] = m[5] * m[10] * m[15] - m[5] * m[11] * m[14] - m[9] * m[6] * m[15] + m[9] * m[7] * m[14] + m[13] * m[6] * m[11] - m[13] * m[7] * m[10];
    inv[4] = -m[4] * m[10] * m[15] + m[4] * m[11] * m[14] + m[8] * m[6] * m[15] - m[8] * m[7] * m[14] - m[12] * m[6] * m[11] + m[12] * m[7] * m[10];
    inv[8] = m[4] * m[9] * m[15] - m[4] * m[11] * m[13] - m[8] * m[5] * m[15] + m[8] * m[7] * m[13] + m[12] * m[5] * m[11] - m[12] * m[7] * m[9];
    inv[12] = -m[4] * m[9] * m[14] + m[4] * m[10] * m[13] + m[8] * m[5] * m[14] - m[8] * m[6] * m[13] - m[12] * m[5] * m[10] + m[12] * m[6] * m[9];
    inv[1] = -m[1] * m[10] * m[15] + m[1] * m[11] * m[14] + m[9] * m[2] * m[15] - m[9] * m[3] * m[14] - m[13] * m[2] * m[11] + m[13] * m[3] * m[10];
    inv[5] = m[0] * m[10] * m[15] - m[0] * m[11] * m[14] - m[8] * m[2] * m[15] + m[8] * m[3] * m[14] + m[12] * m[2] * m[11] - m[12] * m[3] * m[10];
    inv[9] = -m[0] * m[9] * m[15] + m[0] * m[11] * m[13] + m[8] * m[1] * m[15] - m[8] * m[3] * m[13] - m[12] * m[1] * m[11] + m[12] * m[3] * m[9];
    inv[13] = m[0] * m[9] * m[14] - m[0] * m[10] * m[13] - m[8] * m[1] * m[14] + m[8] * m[2] * m[13] + m[12] * m[1] * m[10] - m[12] * m[2] * m[9];
    inv[2] = m[1] * m[6] * m[15] - m[1] * m[7] * m[14] - m[5] * m[2] * m[15] + m[5] * m[3] * m[14] + m[13] * m[2] * m[7] - m[13] * m[3] * m[6];
    inv[6] = -m[0] * m[6] * m[15] + m[0] * m[7] * m[14] + m[4] * m[2] * m[15] - m[4] * m[3] * m[14] - m[12] * m[2] * m[7] + m[12] * m[3] * m[6];
    inv[10] = m[0] * m[5] * m[15] - m[0] * m[7] * m[13] - m[4] * m[1] * m[15] + m[4] * m[3] * m[13] + m[12] * m[1] * m[7] - m[12] * m[3] * m[5];
    inv[14] = -m[0] * m[5] * m[14] + m[0] * m[6] * m[13] + m[4] * m[1] * m[14] - m[4] * m[2] * m[13] - m[12] * m[1] * m[6] + m[12] * m[2] * m[5];
    inv[3] = -m[1] * m[6] * m[11] + m[1] * m[7] * m[10] + m[5] * m[2] * m[11] - m[5] * m[3] * m[10] - m[9] * m[2] * m[7] + m[9] * m[3] * m[6];
    inv[7] = m[0] * m[6] * m[11] - m[0] * m[7] * m[10] - m[4] * m[2] * m[11] + m[4] * m[3] * m[10] + m[8] * m[2] * m[7] - m[8] * m[3] * m[6];
    inv[11] = -m[0] * m[5] * m[11] + m[0] * m[7] * m[9] + m[4] * m[1] * m[11] - m[4] * m[3] * m[9] - m[8] * m[1] * m[7] + m[8] * m[3] * m[5];
    inv[15] = m[0] * m[5] * m[10] - m[0] * m[6] * m[9] - m[4] * m[1] * m[10] + m[4] * m[2] * m[9] + m[8] * m[1] * m[6] - m[8] * m[2] * m[5];
    double det = (double)m[0] * inv[0] + (double)m[1] * inv[4] + (double)m[2] * inv[8] + (double)m[3] * inv[12];
    if (det == 0 || !isfinite(det)) return false;
    float s = (float)(1.0 / det);
    for (int i = 0; i < 16; i++) out->m[i] = inv[i] * s;
    return true;
}

mat4 m4_translate(vec3 t)
{
    mat4 r = m4_identity();
    r.m[12] = t.x, r.m[13] = t.y, r.m[14] = t.z;
    return r;
}

mat4 m4_scale(vec3 s)
{
    mat4 r = m4_identity();
    r.m[0] = s.x, r.m[5] = s.y, r.m[10] = s.z;
    return r;
}

mat4 m4_from_quat(quat q)
{
    float n = sqrtf(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
    if (n > 0) q.x /= n, q.y /= n, q.z /= n, q.w /= n;
    else q = (quat){0, 0, 0, 1};
    float x = q.x, y = q.y, z = q.z, w = q.w;
    mat4 r = m4_identity();
    r.m[0] = 1 - 2 * (y * y + z * z), r.m[1] = 2 * (x * y + z * w), r.m[2] = 2 * (x * z - y * w);
    r.m[4] = 2 * (x * y - z * w), r.m[5] = 1 - 2 * (x * x + z * z), r.m[6] = 2 * (y * z + x * w);
    r.m[8] = 2 * (x * z + y * w), r.m[9] = 2 * (y * z - x * w), r.m[10] = 1 - 2 * (x * x + y * y);
    return r;
}

mat4 m4_trs(vec3 t, quat r, vec3 s) { return m4_mul(m4_translate(t), m4_mul(m4_from_quat(r), m4_scale(s))); }

mat4 m4_rotate_axis(vec3 axis, float a)
{
    vec3 u = v3_norm(axis);
    float s = sinf(a * 0.5f);
    return m4_from_quat((quat){u.x * s, u.y * s, u.z * s, cosf(a * 0.5f)});
}

mat4 m4_look_at(vec3 eye, vec3 target, vec3 up)
{
    vec3 f = v3_norm(v3_sub(target, eye));
    vec3 s = v3_norm(v3_cross(f, up));
    if (v3_len(s) == 0) s = v3_norm(v3_cross(f, v3(0, 0, 1)));
    vec3 u = v3_cross(s, f);
    mat4 r = m4_identity();
    r.m[0] = s.x, r.m[4] = s.y, r.m[8] = s.z;
    r.m[1] = u.x, r.m[5] = u.y, r.m[9] = u.z;
    r.m[2] = -f.x, r.m[6] = -f.y, r.m[10] = -f.z;
    r.m[12] = -v3_dot(s, eye), r.m[13] = -v3_dot(u, eye), r.m[14] = v3_dot(f, eye);
    return r;
}

// Camera space (right-handed, looking down -z, y up) to Vulkan clip (y down, depth 0..1).
mat4 m4_perspective(float yfov, float aspect, float n, float f)
{
    float t = 1.0f / tanf(0.5f * yfov);
    mat4 r = {{0}};
    r.m[0] = t / aspect;
    r.m[5] = -t;
    r.m[11] = -1;
    if (f > 0) {
        r.m[10] = f / (n - f);
        r.m[14] = n * f / (n - f);
    } else {
        r.m[10] = -1;
        r.m[14] = -n;
    }
    return r;
}

mat4 m4_ortho(float xmag, float ymag, float n, float f)
{
    mat4 r = m4_identity();
    r.m[0] = 1.0f / xmag;
    r.m[5] = -1.0f / ymag;
    r.m[10] = 1.0f / (n - f);
    r.m[14] = n / (n - f);
    return r;
}
