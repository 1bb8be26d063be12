// PRT relighting, shared by prt_shade.comp and the prt_vertex / prt_pixel draws (src/passes/prt_render.h): the
// specialization constants, the parameter block, the SH basis from the uploaded recurrence table, and the surface
// response. Outgoing radiance (src/prt/prt.h): diffuse transports  L = a D,  D = sum_k l_k T_k;  glossy
// L = rho_d D + rho_s S,  S = sum_j c_j Y_j(o),  c_j = sum_i M_ji l_i, with a = base colour (factor * texture *
// vertex colour) and rho_d, rho_s from scene/brdf.h. Include only.
#ifndef PRT_RENDER_GLSL
#define PRT_RENDER_GLSL
#include "shared.h"
#include "brdf.glsl"

layout(constant_id = 0) const uint ORDER = 3;
layout(constant_id = 1) const uint CHANNELS = 1;
layout(constant_id = 2) const uint GLOSSY = 0; // 1: Phong glossy (brdf.glsl), 2: glTF BRDF (prt_render_settings.gltf)
layout(constant_id = 3) const uint DATA_ORDER = 3; // order of the uploaded transport (its layout); ORDER <= DATA_ORDER
layout(constant_id = 4) const uint LIGHT_ONLY = 0; // 1: the environment's light only (no emission, unlit surfaces black)
// > 0: K coefficients of another basis (prt/prt_dense.h: PC, SG), relit by the same dot product; ORDER and
// DATA_ORDER are then 0 and the transport is diffuse, one channel.
layout(constant_id = 5) const uint TERMS = 0;
const uint NK = ORDER * ORDER + TERMS;
const uint DNK = DATA_ORDER * DATA_ORDER + TERMS;
const uint DND = DNK * CHANNELS;                   // floats of diffuse transport per vertex
const uint STRIDE = GLOSSY != 0u ? 2u + DNK : 2u;  // PRT_SHADED_STRIDE(GLOSSY, DATA_ORDER)

layout(std140, binding = PRT_BIND_PARAMS) uniform Params { prt_render_params prm; };
layout(std430, binding = PRT_BIND_SH) readonly buffer ShTable { float sh_c[]; };

// sh.h sh_eval_f on the uploaded float tables (offsets PRT_SH_*), into g_y.
float g_y[NK];
void prt_sh_eval(vec3 d)
{
    float c = 1.0, s = 0.0;
    for (uint m = 0u; m < ORDER; m++) {
        if (m > 0u) {
            float cn = d.x * c - d.y * s;
            s = d.x * s + d.y * c;
            c = cn;
        }
        float p2 = 0.0, p1 = sh_c[PRT_SH_NMM + m];
        for (uint l = m; l < ORDER; l++) {
            float p = p1;
            if (l > m) {
                p = sh_c[PRT_SH_A + 10u * l + m] * (d.z * p1 - sh_c[PRT_SH_B + 10u * l + m] * p2);
                p2 = p1;
                p1 = p;
            }
            uint i = l * (l + 1u);
            if (m == 0u) {
                g_y[i] = p;
            } else {
                g_y[i + m] = p * c;
                g_y[i - m] = p * s;
            }
        }
    }
}

// The surface's response to D and S (see the header), plus emission; unlit materials show their base colour.
// LIGHT_ONLY: the response alone (the image another method adds to its own, which has the emission).
vec3 prt_surface(gpu_material m, vec3 base, vec3 emissive, vec3 D, vec3 S)
{
    if (LIGHT_ONLY != 0u) emissive = vec3(0.0);
    if ((m.flags.x & MATERIAL_UNLIT) != 0u) return LIGHT_ONLY != 0u ? vec3(0.0) : base + emissive;
    if (GLOSSY == 2u) return S + emissive; // glTF BRDF: base colour, Fresnel and both lobes are in the matrix
    if (GLOSSY != 0u) {
        brdf_params p = brdf_from_material(base, m.params.x, m.params.y);
        return p.diffuse * D + p.specular * S + emissive;
    }
    return base * D + emissive;
}

#endif
