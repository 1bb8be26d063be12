// Helpers shared by many shaders. Mirrors of the CPU code are named in each comment.
#ifndef COMMON_GLSL
#define COMMON_GLSL

const float PI = 3.14159265358979323846;

// Tone curve of the PNG previews and the viewer (image/image.h, tonemap_pixel): exposure 2^ev, then the ACES
// filmic fit of Narkowicz (2015), then the sRGB transfer function (IEC 61966-2-1).
vec3 tonemap_aces(vec3 x)
{
    return clamp(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}
vec3 srgb_encode(vec3 c)
{
    return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, greaterThan(c, vec3(0.0031308)));
}
vec3 srgb_decode(vec3 c)
{
    return mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), greaterThan(c, vec3(0.04045)));
}
vec3 display_encode(vec3 hdr, float exposure_ev)
{
    if (any(isnan(hdr)) || any(isinf(hdr))) return vec3(1.0, 0.0, 1.0); // non-finite shows magenta
    return srgb_encode(tonemap_aces(max(hdr, vec3(0.0)) * exp2(exposure_ev)));
}

// Lat-long convention (image/envmap.c): u = 0.5 + atan2(x, -z) / 2pi, v = acos(y) / pi.
vec2 latlong_uv(vec3 d)
{
    d = normalize(d);
    return vec2(0.5 + atan(d.x, -d.z) / (2.0 * PI), acos(clamp(d.y, -1.0, 1.0)) / PI);
}
vec3 latlong_dir(vec2 uv)
{
    float phi = 2.0 * PI * (uv.x - 0.5), theta = PI * uv.y;
    float s = sin(theta);
    return vec3(s * sin(phi), cos(theta), -s * cos(phi));
}

#endif
