#include "passes/camera.h"

void camera_update(render_camera *c)
{
    c->view_proj = m4_mul(c->proj, c->view);
    if (!m4_inverse(c->view_proj, &c->inv_view_proj)) c->inv_view_proj = m4_identity();
    mat4 inv_view;
    if (m4_inverse(c->view, &inv_view)) {
        c->position = m4_point(inv_view, v3(0, 0, 0));
        c->forward = v3_norm(m4_dir(inv_view, v3(0, 0, -1)));
    }
}

void camera_look_at(render_camera *c, vec3 eye, vec3 target, float yfov, uint32_t width, uint32_t height, float znear,
                    float zfar)
{
    c->width = width;
    c->height = height;
    c->ortho = false;
    c->yfov = yfov;
    c->znear = znear;
    c->zfar = zfar;
    c->view = m4_look_at(eye, target, v3(0, 1, 0));
    c->proj = m4_perspective(yfov, (float)width / (float)height, znear, zfar);
    camera_update(c);
}

static float bounds_radius(const scene *s, vec3 *centre)
{
    vec3 lo = v3_load(s->bounds_min), hi = v3_load(s->bounds_max);
    if (!(lo.x <= hi.x)) lo = hi = v3(0, 0, 0);
    *centre = v3_scale(v3_add(lo, hi), 0.5f);
    float r = 0.5f * v3_len(v3_sub(hi, lo));
    return r > 0 ? r : 1.0f;
}

bn_result camera_from_scene(const scene *s, int index, uint32_t width, uint32_t height, render_camera *out)
{
    vec3 centre;
    float radius = bounds_radius(s, &centre);
    if (index >= (int)s->camera_count || index < -1) {
        log_error("%s: --camera %d: the scene has %u camera%s", s->name, index, s->camera_count,
                  s->camera_count == 1 ? "" : "s");
        return BN_EINPUT;
    }
    if (index < 0 && s->camera_count == 0) {
        // Default: look at the bounds' centre from the +Z side, a little above, far enough to see the whole
        // bounding sphere with a 45 degree field of view.
        float yfov = 45.0f * (float)M_PI / 180.0f;
        float aspect = (float)width / (float)height;
        float fit = radius / sinf(0.5f * (aspect < 1 ? yfov * aspect : yfov));
        vec3 eye = v3_add(centre, v3_scale(v3_norm(v3(0.0f, 0.35f, 1.0f)), fit * 1.05f));
        camera_look_at(out, eye, centre, yfov, width, height, 0.01f * fit, 4.0f * fit + radius);
        return BN_OK;
    }
    const scene_camera *sc = &s->cameras[index < 0 ? 0 : index];
    out->width = width;
    out->height = height;
    mat4 view;
    if (!m4_inverse(sc->world_from_camera, &view)) view = m4_identity();
    out->view = view;
    out->znear = sc->znear > 0 ? sc->znear : 0.01f * radius;
    out->zfar = sc->zfar;
    if (sc->type == SCENE_CAMERA_ORTHOGRAPHIC) {
        out->ortho = true;
        out->yfov = 0;
        float ymag = sc->ymag, xmag = ymag * (float)width / (float)height;
        float far = sc->zfar > sc->znear ? sc->zfar : out->znear + 4 * radius;
        out->proj = m4_ortho(xmag, ymag, sc->znear, far);
        out->zfar = far;
    } else {
        out->ortho = false;
        out->yfov = sc->yfov;
        // The image's aspect ratio wins: stretching the picture would be worse than a wider view.
        out->proj = m4_perspective(sc->yfov, (float)width / (float)height, out->znear, sc->zfar);
    }
    camera_update(out);
    return BN_OK;
}

void camera_pixel_ray(const render_camera *c, float px, float py, vec3 *org, vec3 *dir)
{
    float nx = (px + 0.5f) / (float)c->width * 2 - 1, ny = (py + 0.5f) / (float)c->height * 2 - 1;
    vec4 a = m4_mul_v4(c->inv_view_proj, (vec4){nx, ny, 0, 1});
    vec4 b = m4_mul_v4(c->inv_view_proj, (vec4){nx, ny, 0.5f, 1});
    vec3 pa = v3(a.x / a.w, a.y / a.w, a.z / a.w), pb = v3(b.x / b.w, b.y / b.w, b.z / b.w);
    *org = pa;
    *dir = v3_norm(v3_sub(pb, pa));
}
