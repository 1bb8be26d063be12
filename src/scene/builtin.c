// The built-in scenes, made with the scene builder. docs/scenes.md gives their dimensions and the reasoning
// behind every light intensity; scenes/<name>.gltf are their exports (tests/test_scene.c keeps them equal).
#include <math.h>
#include <string.h>

#include "scene/build.h"
#include "scene/scene.h"

#define DEG (M_PI / 180.0)

// --- Cornell box ----------------------------------------------------------------------------------------------
// The classic Cornell box (Cornell University Program of Computer Graphics, "Cornell Box Data", 1984/1998:
// 556 mm wide, 548.8 mm high, 559.2 mm deep, red wall on the left as seen from the open front) in metres:
// inner box x in [-1, 1], y in [0, 2], z in [-1, 1], open at z = +1, looked at from +Z.
// The two blocks keep the classic data's proportions at 1/278 m per mm (556 mm -> 2 m), mapped by
// x = (278 - X) / 278, z = (279.6 - Z) / 278 (a rotation by 180 degrees about Y, so the red wall stays on the
// left): the short block (165 mm cube) centred at X = 185.5, Z = 169 and turned by atan(48/160) = -16.7 degrees
// about +Y, the tall block (165 x 330 x 165 mm) centred at X = 368.5, Z = 351.25 and turned by
// atan(49/158) = +17.2 degrees. A spot light replaces the classic's area light (see below).
#define MM (1.0f / 278.0f)

static const float WHITE[3] = {0.725f, 0.71f, 0.68f};
static const float RED[3] = {0.63f, 0.065f, 0.05f};
static const float GREEN[3] = {0.14f, 0.45f, 0.091f};

// The spot light: 2 cm under the ceiling's centre, pointing straight down. On the floor right under it
// (distance d = 1.98 m) the irradiance is E = I / d^2; I = 20 cd gives E = 5.10 lux, and a white floor of
// albedo 0.725 then has radiance rho E / pi = 1.18, a well-exposed image at exposure 0. Cones: full intensity
// within 30 degrees of the axis (the floor out to 1.14 m from the centre), falling to zero at 55 degrees (the
// walls are lit below y = 1.98 - 1 / tan 55 = 1.28 m; the ceiling stays dark, as under the classic's light).
#define CORNELL_SPOT_Y 1.98f
#define CORNELL_SPOT_CD 20.0f
#define CORNELL_SPOT_INNER_DEG 30.0
#define CORNELL_SPOT_OUTER_DEG 55.0

static void cornell_common(scene_builder *b, bool ceiling)
{
    scene_material white = scene_material_diffuse("white", WHITE[0], WHITE[1], WHITE[2]);
    scene_material red = scene_material_diffuse("red", RED[0], RED[1], RED[2]);
    scene_material green = scene_material_diffuse("green", GREEN[0], GREEN[1], GREEN[2]);
    int w = scene_builder_add_material(b, &white), r = scene_builder_add_material(b, &red), g = scene_builder_add_material(b, &green);
    // Every wall faces into the box.
    scene_builder_add_quad(b, "floor", w, v3(-1, 0, 1), v3(2, 0, 0), v3(0, 0, -2), 1, 1);       // normal +Y
    if (ceiling) scene_builder_add_quad(b, "ceiling", w, v3(-1, 2, -1), v3(2, 0, 0), v3(0, 0, 2), 1, 1); // -Y
    scene_builder_add_quad(b, "back", w, v3(-1, 0, -1), v3(2, 0, 0), v3(0, 2, 0), 1, 1);        // +Z
    scene_builder_add_quad(b, "left", r, v3(-1, 0, 1), v3(0, 0, -2), v3(0, 2, 0), 1, 1);        // +X (red, x = -1)
    scene_builder_add_quad(b, "right", g, v3(1, 0, -1), v3(0, 0, 2), v3(0, 2, 0), 1, 1);        // -X (green, x = +1)

    float side = 165 * MM;
    mat4 short_box = m4_mul(m4_translate(v3((278 - 185.5f) * MM, 0.5f * side, (279.6f - 169.0f) * MM)),
                            m4_rotate_axis(v3(0, 1, 0), (float)-atan(48.0 / 160.0)));
    scene_builder_add_box(b, "short_box", w, short_box, v3(side, side, side));
    mat4 tall_box = m4_mul(m4_translate(v3((278 - 368.5f) * MM, 0.5f * 330 * MM, (279.6f - 351.25f) * MM)),
                           m4_rotate_axis(v3(0, 1, 0), (float)atan(49.0 / 158.0)));
    scene_builder_add_box(b, "tall_box", w, tall_box, v3(side, 330 * MM, side));

    scene_camera cam = scene_camera_look_at("front", v3(0, 1, 3.6f), v3(0, 1, 0), v3(0, 1, 0), (float)(40 * DEG), 0.05f, 50.0f);
    scene_builder_add_camera(b, &cam);
}

static void build_cornell(scene_builder *b)
{
    cornell_common(b, true);
    scene_light spot = scene_light_spot("spot", v3(0, CORNELL_SPOT_Y, 0), v3(0, -1, 0), CORNELL_SPOT_CD,
                                        (float)(CORNELL_SPOT_INNER_DEG * DEG), (float)(CORNELL_SPOT_OUTER_DEG * DEG), v3(1, 1, 1));
    scene_builder_add_light(b, &spot);
}

// The open variant: no ceiling; lit by the analytic sky without its sun disk (sun=0, so the sun is not counted
// twice) plus a directional "sun" along the same direction. envmap.h's convention: the direction towards a sun
// of elevation e and azimuth a (measured from -Z towards +X) is (cos e sin a, sin e, -cos e cos a); the light
// travels the opposite way. Illuminance 10 lux on a plane facing the sun: the default sun disk of the analytic
// sky (image/envmap.h, illum = 10), so this scene's sun matches the one prt-object sees in its "sky"; the open
// floor then receives 10 sin(50 deg) = 7.66 lux of direct sun, the order of the closed box's 5.10 lux.
#define OPEN_SKY "sky:sun=0,elev=50,azim=30"
#define OPEN_SUN_ELEV_DEG 50.0
#define OPEN_SUN_AZIM_DEG 30.0
#define OPEN_SUN_LUX 10.0f

static void build_cornell_open(scene_builder *b)
{
    cornell_common(b, false);
    double e = OPEN_SUN_ELEV_DEG * DEG, a = OPEN_SUN_AZIM_DEG * DEG;
    vec3 to_sun = v3((float)(cos(e) * sin(a)), (float)sin(e), (float)(-cos(e) * cos(a)));
    scene_light sun = scene_light_directional("sun", v3_scale(to_sun, -1), OPEN_SUN_LUX, v3(1, 1, 1));
    scene_builder_add_light(b, &sun);
    scene_builder_set_environment(b, OPEN_SKY);
}

// --- PRT test object --------------------------------------------------------------------------------------------
// A (2, 3) torus knot standing upright on a ground plane: its loops shadow each other and the ground, its
// crossings are concave. Spine radius up to 3 x 0.25 = 0.75 m, tube radius 0.1 m, centred 0.95 m above the ground
// (lowest point 0.1 m above it); 256 x 16 = 4096 vertices with exact tube normals. Ground: 6 x 6 m, 24 x 24 cells
// (625 vertices, so per-vertex transport can show its shadow without subdivision). Lit by the default analytic
// sky with its sun disk; no punctual lights.
static void build_prt_object(scene_builder *b)
{
    scene_material knot = scene_material_diffuse("knot", 0.8f, 0.8f, 0.8f);
    scene_material ground = scene_material_diffuse("ground", 0.5f, 0.5f, 0.5f);
    int k = scene_builder_add_material(b, &knot), g = scene_builder_add_material(b, &ground);
    scene_builder_add_quad(b, "ground", g, v3(-3, 0, 3), v3(6, 0, 0), v3(0, 0, -6), 24, 24);
    mat4 upright = m4_mul(m4_translate(v3(0, 0.95f, 0)), m4_rotate_axis(v3(1, 0, 0), (float)(90 * DEG)));
    scene_builder_add_torus_knot(b, "knot", k, upright, 2, 3, 0.25f, 0.1f, 256, 16);
    scene_camera cam = scene_camera_look_at("front", v3(0, 1.3f, 3.2f), v3(0, 0.85f, 0), v3(0, 1, 0), (float)(40 * DEG), 0.05f, 50.0f);
    scene_builder_add_camera(b, &cam);
    scene_builder_set_environment(b, "sky");
}

typedef struct builtin {
    const char *name, *description;
    void (*build)(scene_builder *);
} builtin;

static const builtin builtins[] = {
    {"cornell", "Cornell box, 2 m, red/green walls, two blocks, a 20 cd spot light under the ceiling", build_cornell},
    {"cornell-open", "the Cornell box without its ceiling, lit by the sky " OPEN_SKY " and a 10 lux directional sun", build_cornell_open},
    {"prt-object", "a (2,3) torus knot (4096 vertices) on a ground plane under the default sky with its sun", build_prt_object},
};
#define BUILTIN_COUNT (sizeof builtins / sizeof builtins[0])

const char *const *scene_builtin_names(void)
{
    static const char *names[BUILTIN_COUNT + 1];
    for (size_t i = 0; i < BUILTIN_COUNT; i++) names[i] = builtins[i].name;
    names[BUILTIN_COUNT] = NULL;
    return names;
}

const char *scene_builtin_description(const char *name)
{
    for (size_t i = 0; i < BUILTIN_COUNT; i++)
        if (strcmp(builtins[i].name, name) == 0) return builtins[i].description;
    return NULL;
}

bn_result scene_builtin(const char *name, scene *out)
{
    memset(out, 0, sizeof *out);
    for (size_t i = 0; i < BUILTIN_COUNT; i++)
        if (strcmp(builtins[i].name, name) == 0) {
            scene_builder b;
            scene_builder_init(&b, name);
            builtins[i].build(&b);
            scene_builder_finish(&b, out);
            return BN_OK;
        }
    log_error("%s: unknown built-in scene", name);
    return BN_EINPUT;
}
