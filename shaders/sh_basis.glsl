// Real SH basis in GLSL, in bounce's convention (docs/conventions.md; src/sh/sh.h is the CPU reference):
// no Condon-Shortley phase, index l(l+1)+m, world direction (x, y, z), Y_1,-1 = +0.488603 y.
#ifndef SH_BASIS_GLSL
#define SH_BASIS_GLSL

// Order 3 (9 coefficients), closed forms (formulas.md 3.1; sh_eval_closed_d). n must be unit length.
void sh_eval_order3(vec3 n, out float y[9])
{
    float x = n.x, yy = n.y, z = n.z;
    y[0] = 0.282094792;
    y[1] = 0.488602512 * yy;
    y[2] = 0.488602512 * z;
    y[3] = 0.488602512 * x;
    y[4] = 1.092548431 * x * yy;
    y[5] = 1.092548431 * yy * z;
    y[6] = 0.315391565 * (3.0 * z * z - 1.0);
    y[7] = 1.092548431 * x * z;
    y[8] = 0.546274215 * (x * x - yy * yy);
}
#endif
