// The glTF material at one surface point (issue 13), one source read by C (tests/test_path_gltf.c, the C twin)
// and by GLSL (path_trace.glsl): what turns the interpolated vertex attributes and the texels a hit point reads
// into the bg_material and the local frame of brdf_gltf.h. Texture sampling itself (wrap, bilinear, sRGB decode)
// is the caller's; these functions take the texels already decoded. Needs brdf_gltf.h first (bg_v3, BG_FN).
//
//  - mg_uv: a texture slot's UV, KHR_texture_transform as two affine rows (r0, r1) applied to (u, v, 1) of the
//    slot's TEXCOORD set: u' = r0.x u + r0.y v + r0.z, v' = r1.x u + r1.y v + r1.z (scene_uv_apply's closed form,
//    expanded as gpu_scene.c's uv_rows does).
//  - mg_normal_map: glTF's normal map, (2 rgb - 1) * (scale, scale, 1) in the frame T (the tangent Gram-Schmidt
//    against n), B = w n x T, n; scene_normal_map (src/scene/tangent.c) is the loader's double-precision version.
//  - mg_tangent: the tangent of the frame the BRDF works in, Gram-Schmidt of the vertex tangent against the
//    (normal-mapped) shading normal, so that anisotropy follows the file's tangents.
//  - mg_material: metallic = factor x B, roughness = factor x G of the metallic-roughness texel (linear);
//    KHR_materials_anisotropy: direction = R(rotation) (2 rg - 1) of the anisotropy texel (default (1, 0)),
//    strength = factor x its B, in the (T, B) frame, as the extension's reference shader computes them.
#ifndef BOUNCE_MATERIAL_GLTF_H
#define BOUNCE_MATERIAL_GLTF_H

BG_FN bg_v3 mg_cross(bg_v3 a, bg_v3 b) { return BG_V3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x); }

// (u', v') of a slot with transform rows r0 = (a, b, c), r1 = (d, e, f) at (u, v): returned as (u', v', 0).
BG_FN bg_v3 mg_uv(bg_v3 r0, bg_v3 r1, float u, float v)
{
    return BG_V3(r0.x * u + r0.y * v + r0.z, r1.x * u + r1.y * v + r1.z, 0.0f);
}

// The unit tangent t (any length, any angle to n) made orthogonal to the unit n; `fallback` where t is (nearly)
// parallel to n.
BG_FN bg_v3 mg_tangent(bg_v3 n, bg_v3 t, bg_v3 fallback)
{
    bg_v3 tt = bg_add(t, bg_scale(n, -bg_dot(n, t)));
    float l2 = bg_dot(tt, tt);
    return l2 > 1e-12f ? bg_scale(tt, 1.0f / bg_sqrt(l2)) : fallback;
}

// The normal-mapped unit normal: n unit, t the vertex tangent (xyz; w = handedness sign), rgb the linear texel.
BG_FN bg_v3 mg_normal_map(bg_v3 n, bg_v3 t, float w, bg_v3 rgb, float scale, bg_v3 fallback_t)
{
    bg_v3 tt = mg_tangent(n, t, fallback_t);
    bg_v3 b = bg_scale(mg_cross(n, tt), w < 0.0f ? -1.0f : 1.0f);
    float x = (2.0f * rgb.x - 1.0f) * scale, y = (2.0f * rgb.y - 1.0f) * scale, z = 2.0f * rgb.z - 1.0f;
    bg_v3 p = bg_add(bg_add(bg_scale(tt, x), bg_scale(b, y)), bg_scale(n, z));
    float l2 = bg_dot(p, p);
    return l2 > 0.0f ? bg_scale(p, 1.0f / bg_sqrt(l2)) : n;
}

// The material from the factors and the linear texels: mr = metallic-roughness texel (1, 1, 1 when none),
// an = anisotropy texel (0.5 + 0.5 (1, 0), i.e. (1, 0.5, 1) when none). anisotropy.x strength, .y rotation.
BG_FN bg_material mg_material(bg_v3 base, float metallic, float roughness, bg_v3 mr, float aniso_strength,
                              float aniso_rotation, bg_v3 an)
{
    float dx = 2.0f * an.x - 1.0f, dy = 2.0f * an.y - 1.0f;
    float c = bg_cos(aniso_rotation), s = bg_sin(aniso_rotation);
    float ex = c * dx - s * dy, ey = s * dx + c * dy;
    float l = bg_sqrt(ex * ex + ey * ey);
    float strength = aniso_strength * an.z;
    bg_material m;
    m.base = base;
    m.metallic = bg_min(bg_max(metallic * mr.z, 0.0f), 1.0f);
    m.roughness = bg_min(bg_max(roughness * mr.y, 0.0f), 1.0f);
    // A zero direction texel (rg = 0.5) has no direction: isotropic there.
    m.anisotropy = l > 1e-6f ? bg_min(bg_max(strength, 0.0f), 1.0f) : 0.0f;
    m.aniso_cos = l > 1e-6f ? ex / l : 1.0f;
    m.aniso_sin = l > 1e-6f ? ey / l : 0.0f;
    return m;
}

#endif
