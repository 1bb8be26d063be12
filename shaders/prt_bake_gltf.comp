#version 460
#extension GL_GOOGLE_include_directive : require
// PRT bake, glossy transport of the glTF BRDF (src/passes/prt_gltf_bake.h; the derivation and the C code this is the
// twin of: src/prt/prt_glossy_gltf.{h,c}, prt_gltf_bake_vertex). One vertex per workgroup: for each of its S
// stratified directions w (prt_direction, any-hit rays), when the ray escapes, the world-frame Y_i(w) and the
// local-frame outgoing lobe G^P_q(w), G^Q_q(w) (the part without and the coefficient of the base colour) from the
// tables: node interpolation in mu = n.w, the vertex's roughness cell and metallic mix, the z-rotation by the
// azimuth of w. Directions are taken 64 at a time into shared memory; each lane then adds the batch into the entries
// it owns of A_P[q][i] = sum V Y_i G^P_q and A_Q (entry e = lane + 64 k), directions in order: deterministic. The
// host scales, adds the base colour and rotates to the world frame (prt_gltf_vertex_finish), in double.
// Vertex record: position, normal, albedo_exponent = (metallic, roughness cell k, weight w of table k + 1, 0).
// Anisotropic vertices (KHR_materials_anisotropy, prt_glossy_gltf.h "Anisotropy"; the twin prt_gltf_bake_vertex_aniso):
// position.w = k_s + w_s (the strength cell and weight; 0 = isotropic), normal.w = psi (the direction's angle in the
// bake frame); their lobe comes from the tables G'(mu, phi_a) of the four grid tables around (roughness, strength)
// (slots from the head of ALOBES), bilinear in (mu, phi_a = phi_w - psi, periodic), the pairs turned about z by phi_w.
#include "prt_bake.glsl"

layout(local_size_x = PRT_BAKE_LOCAL) in;
layout(std430, binding = PRT_BAKE_BIND_OUT) writeonly buffer Out { float out_a[]; };
layout(std430, binding = PRT_BAKE_BIND_GLTF_LOBES) readonly buffer Lobes { float lobes[]; };
layout(std430, binding = PRT_BAKE_BIND_GLTF_ALOBES) readonly buffer ALobes { float alobes[]; };

const uint MU = PRT_BAKE_GLTF_MU, NKMAX = PRT_BAKE_GLTF_NKMAX, PHI = PRT_BAKE_GLTF_PHI;
const uint NM = NK * NK;
const uint NE = 2u * NM;                 // A_P then A_Q, each [q][i]
const uint PER_LANE = (NE + PRT_BAKE_LOCAL - 1u) / PRT_BAKE_LOCAL;
shared float s_y[PRT_BAKE_LOCAL * NK];
shared float s_gp[PRT_BAKE_LOCAL * NK];
shared float s_gq[PRT_BAKE_LOCAL * NK];
float acc[PER_LANE];
uint g_k;
float g_w, g_mt;
uint g_slot[4]; // anisotropic: the four tables' slots and weights (prt_gltf_aniso_tables_of)
float g_tw[4];

// Corner c's table at mu node `node`, entry q, between the vertex's two grid roughnesses (prt_gltf_lobe_mix).
float corner(uint c, uint node, uint q)
{
    uint a = ((g_k * 4u + c) * MU + node) * NKMAX + q, b = (((g_k + 1u) * 4u + c) * MU + node) * NKMAX + q;
    return (1.0 - g_w) * lobes[a] + g_w * lobes[b];
}

// The C bake's P and Q (the metallic mix without and the coefficient of the base colour) at a node.
vec2 pq(uint node, uint q)
{
    float g0 = corner(0u, node, q), g1 = corner(1u, node, q), g2 = corner(2u, node, q), g3 = corner(3u, node, q);
    return vec2((1.0 - g_mt) * g0 + g_mt * g1, (1.0 - g_mt) * (g2 - g0) + g_mt * (g3 - g1));
}

// prt_glossy_gltf.c lobe_at: G^loc at mu, turned about z to the azimuth (cphi, sphi), into lane's shared rows.
void lobe_at(uint lane, float mu, float cphi, float sphi)
{
    float u = mu * float(MU) - 0.5;
    int k0 = clamp(int(floor(u)), 0, int(MU) - 2);
    float fr = clamp(u - float(k0), 0.0, 1.0);
    float cm = 1.0, sm = 0.0;
    for (uint m = 0u; m < ORDER; m++) {
        if (m > 0u) {
            float c2 = cm * cphi - sm * sphi;
            sm = sm * cphi + cm * sphi;
            cm = c2;
        }
        for (uint l = m; l < ORDER; l++) {
            uint q = l * (l + 1u) + m;
            vec2 g = (1.0 - fr) * pq(uint(k0), q) + fr * pq(uint(k0) + 1u, q);
            if (m == 0u) {
                s_gp[lane * NK + q] = g.x;
                s_gq[lane * NK + q] = g.y;
                continue;
            }
            uint qn = l * (l + 1u) - m;
            s_gp[lane * NK + q] = g.x * cm;
            s_gq[lane * NK + q] = g.y * cm;
            s_gp[lane * NK + qn] = g.x * sm;
            s_gq[lane * NK + qn] = g.y * sm;
        }
    }
}

// The anisotropic tables' P and Q (as pq) at mu node k, phi node j, entry q: the metallic mix of the four grid tables.
vec2 apq(uint k, uint j, uint q)
{
    vec2 r = vec2(0.0);
    for (uint t = 0u; t < 4u; t++) {
        if (g_tw[t] == 0.0) continue;
        uint cs = MU * PHI * NKMAX, a = PRT_BAKE_GLTF_ASLOT_FLOATS + g_slot[t] * 4u * cs + (k * PHI + j) * NKMAX + q;
        float g0 = alobes[a], g1 = alobes[a + cs], g2 = alobes[a + 2u * cs], g3 = alobes[a + 3u * cs];
        r += g_tw[t] * vec2((1.0 - g_mt) * g0 + g_mt * g1, (1.0 - g_mt) * (g2 - g0) + g_mt * (g3 - g1));
    }
    return r;
}

// prt_glossy_gltf_aniso.c lobe_at_aniso: G' bilinear in (mu, phi_a; u = phi_a PHI / pi), the pairs turned about z to
// the azimuth (cphi, sphi), into lane's shared rows.
void lobe_at_aniso(uint lane, float mu, float u, float cphi, float sphi)
{
    float tm = mu * float(MU) - 0.5;
    int k0 = clamp(int(floor(tm)), 0, int(MU) - 2);
    float fr = clamp(tm - float(k0), 0.0, 1.0);
    u -= float(PHI) * floor(u / float(PHI));
    int j0 = clamp(int(floor(u)), 0, int(PHI) - 1);
    uint j1 = (uint(j0) + 1u) % PHI;
    float fj = u - float(j0);
    for (uint q = 0u; q < NK; q++) {
        vec2 g = (1.0 - fr) * ((1.0 - fj) * apq(uint(k0), uint(j0), q) + fj * apq(uint(k0), j1, q)) +
                 fr * ((1.0 - fj) * apq(uint(k0) + 1u, uint(j0), q) + fj * apq(uint(k0) + 1u, j1, q));
        s_gp[lane * NK + q] = g.x;
        s_gq[lane * NK + q] = g.y;
    }
    float cm = 1.0, sm = 0.0;
    for (uint m = 1u; m < ORDER; m++) {
        float c2 = cm * cphi - sm * sphi;
        sm = sm * cphi + cm * sphi;
        cm = c2;
        for (uint l = m; l < ORDER; l++) {
            uint q = l * (l + 1u) + m, qn = l * (l + 1u) - m;
            vec2 p = vec2(s_gp[lane * NK + q], s_gp[lane * NK + qn]), g = vec2(s_gq[lane * NK + q], s_gq[lane * NK + qn]);
            s_gp[lane * NK + q] = p.x * cm - p.y * sm;
            s_gp[lane * NK + qn] = p.x * sm + p.y * cm;
            s_gq[lane * NK + q] = g.x * cm - g.y * sm;
            s_gq[lane * NK + qn] = g.x * sm + g.y * cm;
        }
    }
}

// prt_gltf_frame: t from the axis x (y when |n_x| > 0.9) made orthogonal to n, b = n x t.
void gltf_frame(vec3 n, out vec3 t, out vec3 b)
{
    vec3 a = abs(n.x) > 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    t = normalize(a - dot(a.xy, n.xy) * n);
    b = cross(n, t);
}

void main()
{
    uint lane = gl_LocalInvocationID.x, local_v = gl_WorkGroupID.x, v = pc.first_vertex + local_v;
    for (uint q = 0u; q < PER_LANE; q++) acc[q] = 0.0;
    vec3 p = verts[v].position.xyz, n = verts[v].normal.xyz;
    vec3 org = rt_offset_ray(p, n);
    g_mt = verts[v].albedo_exponent.x;
    g_k = uint(verts[v].albedo_exponent.y);
    g_w = verts[v].albedo_exponent.z;
    float ua = verts[v].position.w, psi = verts[v].normal.w;
    bool aniso = ua > 0.0;
    if (aniso) { // prt_gltf_aniso_tables_of: a weight of 0 reads one table
        uint ks = uint(floor(ua));
        float ws = ua - float(ks);
        uint kr1 = g_w > 0.0 ? g_k + 1u : g_k, ks1 = ws > 0.0 ? ks + 1u : ks, A = PRT_BAKE_GLTF_ASTEPS + 1u;
        g_slot[0] = uint(alobes[g_k * A + ks]), g_slot[1] = uint(alobes[kr1 * A + ks]);
        g_slot[2] = uint(alobes[g_k * A + ks1]), g_slot[3] = uint(alobes[kr1 * A + ks1]);
        g_tw[0] = (1.0 - g_w) * (1.0 - ws), g_tw[1] = g_w * (1.0 - ws), g_tw[2] = (1.0 - g_w) * ws, g_tw[3] = g_w * ws;
    }
    float cpsi = cos(psi), spsi = sin(psi);
    vec3 t, b;
    gltf_frame(n, t, b);
    for (uint base = 0u; base < pc.rays; base += PRT_BAKE_LOCAL) {
        uint s = base + lane;
        bool live = false;
        if (s < pc.rays) {
            vec3 w = prt_direction(v, s, n);
            float mu = dot(w, n);
            if (mu > 0.0 && prt_incident(org, w) == PRT_RAY_ESCAPED) {
                live = true;
                for (uint i = 0u; i < NK; i++) s_y[lane * NK + i] = prt_y[i];
                float x = dot(w, t), y = dot(w, b), r = sqrt(x * x + y * y);
                float cphi = r > 0.0 ? x / r : 1.0, sphi = r > 0.0 ? y / r : 0.0;
                if (aniso)
                    lobe_at_aniso(lane, mu, atan(sphi * cpsi - cphi * spsi, cphi * cpsi + sphi * spsi) * (float(PHI) / 3.14159265358979),
                                  cphi, sphi);
                else
                    lobe_at(lane, mu, cphi, sphi);
            }
        }
        if (!live)
            for (uint i = 0u; i < NK; i++) s_y[lane * NK + i] = 0.0, s_gp[lane * NK + i] = 0.0, s_gq[lane * NK + i] = 0.0;
        barrier();
        uint count = min(PRT_BAKE_LOCAL, pc.rays - base);
        for (uint k = 0u; k < PER_LANE; k++) {
            uint e = lane + k * PRT_BAKE_LOCAL;
            if (e >= NE) break;
            bool isq = e >= NM;
            uint rem = isq ? e - NM : e, q = rem / NK, i = rem - q * NK;
            float sum = 0.0;
            if (isq)
                for (uint d = 0u; d < count; d++) sum += s_gq[d * NK + q] * s_y[d * NK + i];
            else
                for (uint d = 0u; d < count; d++) sum += s_gp[d * NK + q] * s_y[d * NK + i];
            acc[k] += sum;
        }
        barrier();
    }
    for (uint k = 0u; k < PER_LANE; k++) {
        uint e = lane + k * PRT_BAKE_LOCAL;
        if (e >= NE) break;
        out_a[local_v * NE + e] = acc[k];
    }
}
