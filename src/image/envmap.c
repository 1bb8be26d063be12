#include "image/envmap.h"

#include <math.h>

// Lat-long convention (DEVELOPERS.md, docs/conventions.md):
//   u = 0.5 + atan2(x, -z) / (2 pi),  v = acos(y) / pi
// inverted: phi = 2 pi (u - 0.5), theta = pi v,  dir = (sin theta sin phi, cos theta, -sin theta cos phi).
// Check: u = 0.5 -> phi = 0 -> (0, ., -1) = -Z;  u = 0.75 -> phi = pi/2 -> +X;  v = 0 -> +Y.
void envmap_dir_d(double u, double v, double dir[3])
{
    double phi = 2.0 * M_PI * (u - 0.5), theta = M_PI * v;
    double st = sin(theta);
    dir[0] = st * sin(phi);
    dir[1] = cos(theta);
    dir[2] = -st * cos(phi);
}

void envmap_uv_d(const double dir[3], double *u, double *v)
{
    double len = sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    double y = len > 0 ? dir[1] / len : 1.0;
    if (y > 1) y = 1;
    if (y < -1) y = -1;
    double uu = 0.5 + atan2(dir[0], -dir[2]) / (2.0 * M_PI);
    *u = uu >= 1.0 ? uu - 1.0 : uu;
    *v = acos(y) / M_PI;
}

vec3 envmap_dir(float u, float v)
{
    double d[3];
    envmap_dir_d(u, v, d);
    return v3((float)d[0], (float)d[1], (float)d[2]);
}

void envmap_uv(vec3 dir, float *u, float *v)
{
    double d[3] = {dir.x, dir.y, dir.z}, uu, vv;
    envmap_uv_d(d, &uu, &vv);
    *u = (float)uu;
    *v = (float)vv;
}
