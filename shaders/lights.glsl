// Punctual lights with glTF's units and falloffs, and shadow-map lookups (passes/lighting.c mirrors the
// irradiance formula in lighting_irradiance_cpu() for the tests).
#ifndef LIGHTS_GLSL
#define LIGHTS_GLSL
#include "shared.h"

// Irradiance (lux) that light l delivers at point p with normal n, without shadowing, and the unit vector
// towards the light. KHR_lights_punctual:
//   point/spot: E = I cos(theta) / d^2 * window(d)       (I in candela)
//   directional: E = E_perp cos(theta)                    (E_perp in lux)
//   spot cone: a = clamp(cos(angle) * scale + offset, 0, 1)^2 with scale = 1 / max(0.001, cos(inner) - cos(outer)),
//              offset = -cos(outer) * scale (the spec's recommended smooth falloff)
//   range window: clamp(1 - (d / range)^4, 0, 1)^2 (the spec's recommendation, Karis 2013)
vec3 light_irradiance(gpu_light l, vec3 p, vec3 n, out vec3 to_light, out float dist)
{
    int type = int(l.direction_type.w);
    float atten;
    if (type == LIGHT_DIRECTIONAL) {
        to_light = -l.direction_type.xyz;
        dist = 1e30;
        atten = 1.0;
    } else {
        vec3 d = l.position_range.xyz - p;
        float d2 = max(dot(d, d), 1e-8);
        dist = sqrt(d2);
        to_light = d / dist;
        atten = 1.0 / d2;
        float range = l.position_range.w;
        if (range > 0.0) {
            float r = dist / range;
            float w = clamp(1.0 - r * r * r * r, 0.0, 1.0);
            atten *= w * w;
        }
        if (type == LIGHT_SPOT) {
            float cd = dot(l.direction_type.xyz, -to_light);
            float a = clamp(cd * l.spot.x + l.spot.y, 0.0, 1.0);
            atten *= a * a;
        }
    }
    return l.color.rgb * atten * max(dot(n, to_light), 0.0);
}

// Index of the cube face (+X,-X,+Y,-Y,+Z,-Z) a direction from a point light falls on.
int cube_face(vec3 v)
{
    vec3 a = abs(v);
    if (a.x >= a.y && a.x >= a.z) return v.x >= 0.0 ? 0 : 1;
    if (a.y >= a.z) return v.y >= 0.0 ? 2 : 3;
    return v.z >= 0.0 ? 4 : 5;
}
#endif
