// The tinygltf 2.7 shim: parse with tinygltf, expose the model as the plain C structs of gltf.h.
// This is the project's only C++ file. It checks nothing about the document's content (gltf_load.c does);
// it keeps tinygltf inside the scene's folder, away from undecoded image bytes, and keeps every C++ exception
// from crossing the extern "C" boundary.
#include "scene/gltf.h"

#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <new>
#include <string>
#include <vector>

#include <sys/stat.h>

// Debian's prebuilt libtinygltf: the header without TINYGLTF_IMPLEMENTATION and without config macros, so the
// declarations match the library.
#include <tiny_gltf.h>

// core/util.h (C only: log.h's _Noreturn): opens a path only if it is a regular file, never blocking on a FIFO.
extern "C" FILE *file_open_regular(const char *path, char *why, size_t cap);

namespace {

struct FsContext {
    std::string base;      // base_dir as tinygltf joins it ("dir" -> "dir/uri")
    std::string real_base; // realpath(base_dir)
    uint64_t max_bytes = 0;
    std::string problem;   // first refusal, reported instead of tinygltf's "File not found"
    bool fatal = false;    // the problem refuses the file even where tinygltf carries on (an escaping URI)
    tinygltf::Model *model = nullptr;
};

// Soft problems (an unsupported URI scheme, a missing uri) only explain a failure: tinygltf fails for buffers,
// and images without data are refused by the C side only if a material uses them.
void note(FsContext *c, const std::string &msg, bool fatal = false)
{
    if (fatal && !c->fatal) c->problem = msg, c->fatal = true;
    else if (c->problem.empty()) c->problem = msg;
}

std::string shorten(const std::string &s) { return s.size() <= 64 ? s : s.substr(0, 60) + "..."; }

// The part of `abs` below the scene's folder, or false when `abs` is not a path tinygltf built from base + uri
// (tinygltf also tries "./uri", which is never ours unless base is ".").
bool relative_part(const FsContext *c, const std::string &abs, std::string *rel)
{
    std::string prefix = c->base;
    if (prefix.empty() || prefix.back() != '/') prefix += '/';
    if (abs.compare(0, prefix.size(), prefix) != 0) return false;
    *rel = abs.substr(prefix.size());
    return true;
}

// URIs have been percent-decoded by tinygltf (dlib::urldecode) before they reach the callbacks. A relative URI is
// resolved lexically (RFC 3986 5.2.4, remove_dot_segments): "." and empty segments are dropped and ".." removes
// the segment before it, so "sub/../x.bin" names x.bin in the scene's folder (whether or not "sub" exists); a
// ".." with nothing left to remove leaves the folder and is refused. *norm receives the resolved path.
bool uri_stays_inside(FsContext *c, const std::string &rel, std::string *norm)
{
    if (rel.empty()) {
        note(c, "a buffer or image has no uri (its data is missing)");
        return false;
    }
    if (rel[0] == '/') {
        note(c, "URI '" + shorten(rel) + "' is an absolute path (only files inside the scene's folder may be referenced)", true);
        return false;
    }
    size_t colon = rel.find(':'), slash = rel.find('/');
    if (colon != std::string::npos && (slash == std::string::npos || colon < slash)) {
        note(c, "URI '" + shorten(rel) + "' is not a relative path (supported: relative paths and base64 data: URIs of "
                "application/octet-stream, application/gltf-buffer, image/png, image/jpeg)");
        return false;
    }
    std::vector<std::string> segments;
    size_t start = 0;
    while (start <= rel.size()) {
        size_t end = rel.find('/', start);
        if (end == std::string::npos) end = rel.size();
        std::string seg = rel.substr(start, end - start);
        if (seg == "..") {
            if (segments.empty()) {
                note(c, "URI '" + shorten(rel) + "' leaves the scene's folder ('..')", true);
                return false;
            }
            segments.pop_back();
        } else if (!seg.empty() && seg != ".") {
            segments.push_back(seg);
        }
        start = end + 1;
    }
    norm->clear();
    for (const std::string &seg : segments) *norm += (norm->empty() ? "" : "/") + seg;
    return true;
}

// The file a URI names: the scene's folder + the resolved URI.
std::string inside_path(const FsContext *c, const std::string &norm)
{
    std::string prefix = c->base;
    if (prefix.empty() || prefix.back() != '/') prefix += '/';
    return prefix + norm;
}

// A symbolic link may still lead out of the folder: compare real paths.
bool real_path_inside(FsContext *c, const std::string &abs, const std::string &rel)
{
    char *real = realpath(abs.c_str(), nullptr);
    if (!real) return false; // does not exist
    std::string r(real);
    free(real);
    std::string prefix = c->real_base;
    if (prefix.empty() || prefix.back() != '/') prefix += '/';
    if (r.compare(0, prefix.size(), prefix) != 0) {
        note(c, "URI '" + shorten(rel) + "' resolves (through a link) to a file outside the scene's folder", true);
        return false;
    }
    return true;
}

bool fs_file_exists(const std::string &abs, void *user)
{
    FsContext *c = static_cast<FsContext *>(user);
    std::string rel, norm;
    if (!relative_part(c, abs, &rel)) return false;
    if (!uri_stays_inside(c, rel, &norm)) return false;
    std::string path = inside_path(c, norm);
    struct stat st;
    if (stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return false;
    return real_path_inside(c, path, rel);
}

std::string fs_expand(const std::string &path, void *) { return path; } // never wordexp()

bool fs_read(std::vector<unsigned char> *out, std::string *err, const std::string &abs, void *user)
{
    FsContext *c = static_cast<FsContext *>(user);
    std::string rel, norm;
    if (!relative_part(c, abs, &rel) || !uri_stays_inside(c, rel, &norm) || !real_path_inside(c, inside_path(c, norm), rel)) {
        if (err) *err += "refused";
        return false;
    }
    char why[128];
    FILE *f = file_open_regular(inside_path(c, norm).c_str(), why, sizeof why); // never blocks on a named pipe
    if (!f) {
        note(c, "cannot open '" + rel + "': " + why);
        return false;
    }
    struct stat st;
    if (fstat(fileno(f), &st) != 0 || !S_ISREG(st.st_mode)) {
        fclose(f);
        note(c, "'" + rel + "' is not a regular file");
        return false;
    }
    if ((uint64_t)st.st_size > c->max_bytes) {
        fclose(f);
        note(c, "'" + rel + "' is too large (" + std::to_string((long long)st.st_size) + " bytes, limit " +
                    std::to_string((unsigned long long)c->max_bytes) + ")", true);
        return false;
    }
    out->resize((size_t)st.st_size);
    size_t got = st.st_size ? fread(out->data(), 1, out->size(), f) : 0;
    fclose(f);
    if (got != out->size()) {
        note(c, "cannot read '" + rel + "'");
        return false;
    }
    return true;
}

bool fs_write(std::string *err, const std::string &, const std::vector<unsigned char> &, void *)
{
    if (err) *err += "writing is disabled";
    return false;
}

// Keeps the encoded bytes; gltf_load.c decodes the images that materials use, after checking their size.
bool keep_image_bytes(tinygltf::Image *image, const int index, std::string *err, std::string *, int, int,
                      const unsigned char *bytes, int size, void *user)
{
    FsContext *c = static_cast<FsContext *>(user);
    if (image->bufferView >= 0) {
        // tinygltf has checked the view and buffer indices but not the range it passes us.
        const tinygltf::BufferView &v = c->model->bufferViews[(size_t)image->bufferView];
        const tinygltf::Buffer &b = c->model->buffers[(size_t)v.buffer];
        if (v.byteOffset > b.data.size() || v.byteLength > b.data.size() - v.byteOffset) {
            note(c, "image " + std::to_string(index) + ": bufferView " + std::to_string(image->bufferView) +
                        " runs past the end of buffer " + std::to_string(v.buffer));
            if (err) *err += "image view out of range\n";
            return false;
        }
        if (v.byteLength > c->max_bytes) {
            note(c, "image " + std::to_string(index) + " is too large", true);
            return false;
        }
        image->image.assign(b.data.begin() + (ptrdiff_t)v.byteOffset,
                            b.data.begin() + (ptrdiff_t)(v.byteOffset + v.byteLength));
    } else {
        if (size < 0 || (uint64_t)size > c->max_bytes) {
            note(c, "image " + std::to_string(index) + " is too large", true);
            return false;
        }
        image->image.assign(bytes, bytes + size);
    }
    image->as_is = true;
    return true;
}

// Everything the C structs point into.
struct Impl {
    tinygltf::Model model;
    std::vector<const char *> ext_used, ext_required;
    std::vector<gltf_buffer> buffers;
    std::vector<gltf_buffer_view> views;
    std::vector<gltf_accessor> accessors;
    std::vector<gltf_mesh> meshes;
    std::vector<std::vector<gltf_primitive>> primitives;
    std::vector<std::vector<gltf_attribute>> attributes;
    std::vector<std::vector<int>> target_accessors;
    std::vector<gltf_node> nodes;
    std::vector<gltf_scene> scenes;
    std::vector<gltf_material> materials;
    std::vector<std::vector<const char *>> material_extensions; // names point into extension_names
    std::deque<std::string> extension_names;
    std::vector<gltf_texture> textures;
    std::vector<gltf_sampler> samplers;
    std::vector<gltf_image> images;
    std::vector<gltf_camera> cameras;
    std::vector<gltf_light> lights;
};

gltf_type type_of(int t)
{
    switch (t) {
    case TINYGLTF_TYPE_SCALAR: return GLTF_SCALAR;
    case TINYGLTF_TYPE_VEC2: return GLTF_VEC2;
    case TINYGLTF_TYPE_VEC3: return GLTF_VEC3;
    case TINYGLTF_TYPE_VEC4: return GLTF_VEC4;
    case TINYGLTF_TYPE_MAT2: return GLTF_MAT2;
    case TINYGLTF_TYPE_MAT3: return GLTF_MAT3;
    case TINYGLTF_TYPE_MAT4: return GLTF_MAT4;
    default: return GLTF_TYPE_INVALID;
    }
}

template <size_t N> int copy_array(const std::vector<double> &v, double (&out)[N])
{
    for (size_t i = 0; i < N && i < v.size(); i++) out[i] = v[i];
    return v.size() > (size_t)INT_MAX ? INT_MAX : (int)v.size();
}

// KHR_texture_transform's object (glTF extension spec): offset [2], rotation, scale [2], texCoord; anything of
// another type or length marks the reference malformed.
void texture_transform(const tinygltf::ExtensionMap &ext, gltf_texture_ref *r)
{
    r->offset[0] = r->offset[1] = 0, r->rotation = 0, r->scale[0] = r->scale[1] = 1, r->texcoord_override = -1;
    auto it = ext.find("KHR_texture_transform");
    if (it == ext.end()) return;
    r->has_transform = true;
    const tinygltf::Value &e = it->second;
    if (!e.IsObject()) {
        r->bad_transform = true;
        return;
    }
    const char *pairs[2] = {"offset", "scale"};
    double *dst[2] = {r->offset, r->scale};
    for (int k = 0; k < 2; k++) {
        if (!e.Has(pairs[k])) continue;
        const tinygltf::Value &a = e.Get(pairs[k]);
        if (!a.IsArray() || a.ArrayLen() != 2 || !a.Get(0).IsNumber() || !a.Get(1).IsNumber()) {
            r->bad_transform = true;
            continue;
        }
        dst[k][0] = a.Get(0).GetNumberAsDouble(), dst[k][1] = a.Get(1).GetNumberAsDouble();
    }
    if (e.Has("rotation")) {
        if (e.Get("rotation").IsNumber()) r->rotation = e.Get("rotation").GetNumberAsDouble();
        else r->bad_transform = true;
    }
    if (e.Has("texCoord")) {
        if (e.Get("texCoord").IsInt()) r->texcoord_override = e.Get("texCoord").GetNumberAsInt();
        else r->bad_transform = true;
    }
}

gltf_texture_ref texture_ref(int index, int texcoord, double factor, const tinygltf::ExtensionMap &ext)
{
    gltf_texture_ref r{};
    r.index = index;
    r.texcoord = texcoord;
    r.factor = factor;
    texture_transform(ext, &r);
    return r;
}

gltf_texture_ref texture_ref(const tinygltf::TextureInfo &t) { return texture_ref(t.index, t.texCoord, 1.0, t.extensions); }

// A textureInfo held in an extension's JSON (tinygltf parses only the core ones): index, texCoord, extensions.
// *bad when it is not an object or its members have the wrong type.
gltf_texture_ref texture_ref_value(const tinygltf::Value &v, bool *bad)
{
    tinygltf::ExtensionMap ext;
    int index = -1, texcoord = 0;
    if (!v.IsObject()) {
        *bad = true;
        return texture_ref(-1, 0, 1.0, ext);
    }
    if (v.Has("index")) {
        if (v.Get("index").IsInt()) index = v.Get("index").GetNumberAsInt();
        else *bad = true;
    }
    if (v.Has("texCoord")) {
        if (v.Get("texCoord").IsInt()) texcoord = v.Get("texCoord").GetNumberAsInt();
        else *bad = true;
    }
    if (v.Has("extensions") && v.Get("extensions").IsObject()) {
        const tinygltf::Value &e = v.Get("extensions");
        for (const std::string &k : e.Keys()) ext[k] = e.Get(k);
    }
    return texture_ref(index, texcoord, 1.0, ext);
}

// KHR_materials_anisotropy: anisotropyStrength, anisotropyRotation, anisotropyTexture.
void anisotropy(const tinygltf::ExtensionMap &ext, gltf_material *c)
{
    c->anisotropy_texture = texture_ref(-1, 0, 1.0, tinygltf::ExtensionMap());
    auto it = ext.find("KHR_materials_anisotropy");
    if (it == ext.end()) return;
    c->has_anisotropy = true;
    const tinygltf::Value &e = it->second;
    if (!e.IsObject()) {
        c->bad_anisotropy = true;
        return;
    }
    const char *names[2] = {"anisotropyStrength", "anisotropyRotation"};
    double *dst[2] = {&c->anisotropy_strength, &c->anisotropy_rotation};
    for (int k = 0; k < 2; k++)
        if (e.Has(names[k])) {
            if (e.Get(names[k]).IsNumber()) *dst[k] = e.Get(names[k]).GetNumberAsDouble();
            else c->bad_anisotropy = true;
        }
    if (e.Has("anisotropyTexture")) c->anisotropy_texture = texture_ref_value(e.Get("anisotropyTexture"), &c->bad_anisotropy);
}

// The names of the extensions on a material and on its texture references (each once), copied into `store`
// (a deque: its elements never move) so that the C side can point at them.
void material_extension_names(const tinygltf::Material &mt, std::deque<std::string> *store, std::vector<const char *> *out)
{
    auto add = [store, out](const std::string &name) {
        for (const char *n : *out)
            if (name == n) return;
        store->push_back(name);
        out->push_back(store->back().c_str());
    };
    const tinygltf::ExtensionMap *maps[] = {&mt.extensions, &mt.pbrMetallicRoughness.baseColorTexture.extensions,
                                            &mt.pbrMetallicRoughness.metallicRoughnessTexture.extensions,
                                            &mt.normalTexture.extensions, &mt.occlusionTexture.extensions,
                                            &mt.emissiveTexture.extensions};
    for (const tinygltf::ExtensionMap *m : maps)
        for (const auto &kv : *m) add(kv.first);
    auto an = mt.extensions.find("KHR_materials_anisotropy");
    if (an != mt.extensions.end() && an->second.IsObject() && an->second.Has("anisotropyTexture")) {
        const tinygltf::Value &t = an->second.Get("anisotropyTexture");
        if (t.IsObject() && t.Has("extensions") && t.Get("extensions").IsObject())
            for (const std::string &k : t.Get("extensions").Keys()) add(k);
    }
}

// Buffers, views, accessors and meshes (primitives point into attributes and target_accessors).
void expose_geometry(Impl *m)
{
    tinygltf::Model &g = m->model;
    for (const tinygltf::Buffer &b : g.buffers) m->buffers.push_back({b.uri.c_str(), b.data.data(), b.data.size()});
    for (const tinygltf::BufferView &v : g.bufferViews)
        m->views.push_back({v.buffer, v.byteOffset, v.byteLength, v.byteStride, v.target});
    for (const tinygltf::Accessor &a : g.accessors) {
        gltf_accessor c{};
        c.view = a.bufferView, c.offset = a.byteOffset, c.component = a.componentType, c.normalized = a.normalized;
        c.count = a.count, c.type = type_of(a.type), c.sparse = a.sparse.isSparse;
        if (c.sparse) {
            c.sparse_count = a.sparse.count;
            c.sparse_indices_view = a.sparse.indices.bufferView;
            c.sparse_indices_offset = a.sparse.indices.byteOffset;
            c.sparse_indices_component = a.sparse.indices.componentType;
            c.sparse_values_view = a.sparse.values.bufferView;
            c.sparse_values_offset = a.sparse.values.byteOffset;
        }
        m->accessors.push_back(c);
    }
    m->primitives.resize(g.meshes.size());
    for (size_t i = 0; i < g.meshes.size(); i++)
        for (const tinygltf::Primitive &p : g.meshes[i].primitives) {
            m->attributes.emplace_back();
            std::vector<gltf_attribute> &attrs = m->attributes.back();
            for (const auto &kv : p.attributes) attrs.push_back({kv.first.c_str(), kv.second});
            m->target_accessors.emplace_back();
            for (const auto &t : p.targets)
                for (const auto &kv : t) m->target_accessors.back().push_back(kv.second);
            gltf_primitive c{};
            c.attribute_count = (int)attrs.size();
            c.indices = p.indices, c.material = p.material, c.mode = p.mode, c.target_count = (int)p.targets.size();
            m->primitives[i].push_back(c);
        }
    // Attribute arrays are final now: point the primitives at them.
    size_t next = 0;
    for (size_t i = 0; i < g.meshes.size(); i++) {
        for (gltf_primitive &p : m->primitives[i]) {
            p.target_accessors = m->target_accessors[next].data();
            p.target_accessor_count = (int)m->target_accessors[next].size();
            p.attributes = m->attributes[next++].data();
        }
        m->meshes.push_back({g.meshes[i].name.c_str(), m->primitives[i].data(), (int)m->primitives[i].size()});
    }
}

// Nodes (with their KHR_lights_punctual light) and scenes (with extras.bounce.environment).
void expose_nodes_scenes(Impl *m)
{
    tinygltf::Model &g = m->model;
    for (tinygltf::Node &n : g.nodes) {
        gltf_node c{};
        c.name = n.name.c_str();
        c.mesh = n.mesh, c.camera = n.camera, c.skin = n.skin, c.light = -1;
        auto it = n.extensions.find("KHR_lights_punctual");
        if (it != n.extensions.end()) {
            const tinygltf::Value &e = it->second;
            c.light = GLTF_BAD_INDEX;
            if (e.IsObject() && e.Has("light") && e.Get("light").IsInt()) c.light = e.Get("light").GetNumberAsInt();
        }
        c.children = n.children.data(), c.child_count = (int)n.children.size();
        c.matrix_len = copy_array(n.matrix, c.matrix);
        c.translation_len = copy_array(n.translation, c.translation);
        c.rotation_len = copy_array(n.rotation, c.rotation);
        c.scale_len = copy_array(n.scale, c.scale);
        m->nodes.push_back(c);
    }
    for (tinygltf::Scene &s : g.scenes) {
        gltf_scene c{};
        c.name = s.name.c_str();
        c.nodes = s.nodes.data(), c.node_count = (int)s.nodes.size();
        if (s.extras.IsObject() && s.extras.Has("bounce")) {
            const tinygltf::Value &b = s.extras.Get("bounce");
            if (b.IsObject() && b.Has("environment")) {
                const tinygltf::Value &e = b.Get("environment");
                if (e.IsString()) c.environment = e.Get<std::string>().c_str();
                else c.bad_environment = true;
            } else if (!b.IsObject()) {
                c.bad_environment = true;
            }
        }
        m->scenes.push_back(c);
    }
}

void expose_materials(Impl *m)
{
    tinygltf::Model &g = m->model;
    for (const tinygltf::Material &mt : g.materials) {
        gltf_material c{};
        c.name = mt.name.c_str();
        c.base_color_len = copy_array(mt.pbrMetallicRoughness.baseColorFactor, c.base_color);
        c.base_color_texture = texture_ref(mt.pbrMetallicRoughness.baseColorTexture);
        c.metallic = mt.pbrMetallicRoughness.metallicFactor;
        c.roughness = mt.pbrMetallicRoughness.roughnessFactor;
        c.emissive_len = copy_array(mt.emissiveFactor, c.emissive);
        c.emissive_texture = texture_ref(mt.emissiveTexture);
        c.metallic_roughness_texture = texture_ref(mt.pbrMetallicRoughness.metallicRoughnessTexture);
        c.normal_texture = texture_ref(mt.normalTexture.index, mt.normalTexture.texCoord, mt.normalTexture.scale, mt.normalTexture.extensions);
        c.occlusion_texture = texture_ref(mt.occlusionTexture.index, mt.occlusionTexture.texCoord, mt.occlusionTexture.strength,
                                          mt.occlusionTexture.extensions);
        anisotropy(mt.extensions, &c);
        c.emissive_strength = 1.0;
        auto es = mt.extensions.find("KHR_materials_emissive_strength");
        if (es != mt.extensions.end()) {
            const tinygltf::Value &e = es->second;
            if (!e.IsObject()) c.emissive_strength = NAN;
            else if (e.Has("emissiveStrength"))
                c.emissive_strength = e.Get("emissiveStrength").IsNumber() ? e.Get("emissiveStrength").GetNumberAsDouble() : NAN;
        }
        c.unlit = mt.extensions.count("KHR_materials_unlit") != 0;
        c.double_sided = mt.doubleSided;
        c.alpha_mode = mt.alphaMode.c_str();
        c.alpha_cutoff = mt.alphaCutoff;
        m->materials.push_back(c);
        m->material_extensions.emplace_back();
        material_extension_names(mt, &m->extension_names, &m->material_extensions.back());
    }
    for (size_t i = 0; i < m->materials.size(); i++) { // the name lists are final now
        m->materials[i].extensions = m->material_extensions[i].data();
        m->materials[i].extension_count = (int)m->material_extensions[i].size();
    }
}

// Textures, samplers, images, cameras and KHR_lights_punctual lights.
void expose_rest(Impl *m)
{
    tinygltf::Model &g = m->model;
    for (const tinygltf::Texture &t : g.textures) m->textures.push_back({t.source, t.sampler});
    for (const tinygltf::Sampler &s : g.samplers) m->samplers.push_back({s.magFilter, s.minFilter, s.wrapS, s.wrapT});
    for (const tinygltf::Image &im : g.images) {
        gltf_image c{};
        c.name = im.name.c_str(), c.uri = im.uri.c_str(), c.mime_type = im.mimeType.c_str(), c.view = im.bufferView;
        if (im.as_is && !im.image.empty()) c.data = im.image.data(), c.size = im.image.size();
        m->images.push_back(c);
    }
    for (const tinygltf::Camera &cm : g.cameras) {
        gltf_camera c{};
        c.name = cm.name.c_str();
        c.type = cm.type == "perspective" ? GLTF_CAMERA_PERSPECTIVE
                 : cm.type == "orthographic" ? GLTF_CAMERA_ORTHOGRAPHIC : GLTF_CAMERA_INVALID;
        c.yfov = cm.perspective.yfov, c.aspect = cm.perspective.aspectRatio;
        c.xmag = cm.orthographic.xmag, c.ymag = cm.orthographic.ymag;
        if (c.type == GLTF_CAMERA_ORTHOGRAPHIC) c.znear = cm.orthographic.znear, c.zfar = cm.orthographic.zfar;
        else c.znear = cm.perspective.znear, c.zfar = cm.perspective.zfar;
        m->cameras.push_back(c);
    }
    for (const tinygltf::Light &l : g.lights) {
        gltf_light c{};
        c.name = l.name.c_str();
        c.type = l.type == "directional" ? GLTF_LIGHT_DIRECTIONAL
                 : l.type == "point" ? GLTF_LIGHT_POINT : l.type == "spot" ? GLTF_LIGHT_SPOT : GLTF_LIGHT_INVALID;
        c.color_len = copy_array(l.color, c.color);
        c.intensity = l.intensity, c.range = l.range;
        c.inner_cone = l.spot.innerConeAngle, c.outer_cone = l.spot.outerConeAngle;
        m->lights.push_back(c);
    }
}

void expose(Impl *m, gltf_doc *d)
{
    tinygltf::Model &g = m->model;
    d->version = g.asset.version.c_str();
    d->min_version = g.asset.minVersion.c_str();
    for (const std::string &s : g.extensionsUsed) m->ext_used.push_back(s.c_str());
    for (const std::string &s : g.extensionsRequired) m->ext_required.push_back(s.c_str());
    d->extensions_used = m->ext_used.data(), d->extensions_used_count = (int)m->ext_used.size();
    d->extensions_required = m->ext_required.data(), d->extensions_required_count = (int)m->ext_required.size();
    d->default_scene = g.defaultScene;
    d->skin_count = (int)g.skins.size();

    expose_geometry(m);
    expose_nodes_scenes(m);
    expose_materials(m);
    expose_rest(m);
    d->buffers = m->buffers.data(), d->buffer_count = (int)m->buffers.size();
    d->views = m->views.data(), d->view_count = (int)m->views.size();
    d->accessors = m->accessors.data(), d->accessor_count = (int)m->accessors.size();
    d->meshes = m->meshes.data(), d->mesh_count = (int)m->meshes.size();
    d->nodes = m->nodes.data(), d->node_count = (int)m->nodes.size();
    d->scenes = m->scenes.data(), d->scene_count = (int)m->scenes.size();
    d->materials = m->materials.data(), d->material_count = (int)m->materials.size();
    d->textures = m->textures.data(), d->texture_count = (int)m->textures.size();
    d->samplers = m->samplers.data(), d->sampler_count = (int)m->samplers.size();
    d->images = m->images.data(), d->image_count = (int)m->images.size();
    d->cameras = m->cameras.data(), d->camera_count = (int)m->cameras.size();
    d->lights = m->lights.data(), d->light_count = (int)m->lights.size();
}

void put_u32(std::vector<unsigned char> &v, uint32_t x)
{
    for (int i = 0; i < 4; i++) v.push_back((unsigned char)(x >> (8 * i)));
}

// One of the shim's own messages (one line by construction, though a URI in it may hold any character: the log
// escapes them), at most 300 bytes.
void whole_message(std::string line, char *out, size_t cap)
{
    if (!out || !cap) return;
    if (line.size() > 300) line = line.substr(0, 296) + " ...";
    snprintf(out, cap, "%s", line.c_str());
}

// One line of tinygltf's (possibly multi-line) message.
void first_line(const std::string &s, char *out, size_t cap)
{
    size_t start = s.find_first_not_of(" \t\r\n");
    std::string line = start == std::string::npos ? std::string() : s.substr(start);
    size_t end = line.find_first_of("\r\n");
    if (end != std::string::npos) line.resize(end);
    whole_message(line, out, cap);
}

// The first extension in extensionsRequired that is not in `supported` (empty names are left to the C checks).
// tinygltf 2.7 reads extensionsRequired right after the JSON syntax and asset.version, before anything that can
// fail on an extension's data, so this holds even when the parse failed: a Draco-compressed file is refused by
// the extension's name, not by "accessor[0] invalid bufferView".
const std::string *first_unsupported(const tinygltf::Model &m, const char *const *supported)
{
    for (const std::string &e : m.extensionsRequired) {
        if (e.empty()) continue;
        bool known = false;
        for (const char *const *s = supported; s && *s && !known; s++) known = e == *s;
        if (!known) return &e;
    }
    return nullptr;
}

} // namespace

extern "C" bool gltf_doc_parse(const uint8_t *json, size_t json_size, bool binary, const uint8_t *bin,
                               size_t bin_size, const char *base_dir, uint64_t max_bytes,
                               const char *const *supported_extensions, gltf_doc *doc, char *err, size_t err_cap,
                               char *warn, size_t warn_cap, char *unsupported, size_t unsupported_cap)
{
    std::memset(doc, 0, sizeof *doc);
    if (err && err_cap) err[0] = 0;
    if (warn && warn_cap) warn[0] = 0;
    if (unsupported && unsupported_cap) unsupported[0] = 0;
    Impl *impl = nullptr;
    try {
        if (json_size + (uint64_t)bin_size + 64 > UINT_MAX) {
            first_line("document too large for tinygltf (4 GiB)", err, err_cap);
            return false;
        }
        impl = new Impl;
        FsContext ctx;
        ctx.base = base_dir;
        ctx.max_bytes = max_bytes;
        ctx.model = &impl->model;
        char *real = realpath(base_dir, nullptr);
        if (real) ctx.real_base = real, free(real);

        tinygltf::TinyGLTF loader;
        tinygltf::FsCallbacks fs{&fs_file_exists, &fs_expand, &fs_read, &fs_write, &ctx};
        loader.SetFsCallbacks(fs);
        loader.SetImageLoader(&keep_image_bytes, &ctx);

        std::string terr, twarn;
        bool ok;
        if (binary) {
            // A canonical GLB: header, JSON chunk (padded with spaces), BIN chunk; 8 zero bytes after the end
            // keep tinygltf's reads in bounds whatever it does with the chunk headers.
            std::vector<unsigned char> glb;
            size_t jpad = (4 - json_size % 4) % 4;
            glb.reserve(12 + 8 + json_size + jpad + (bin ? 8 + bin_size : 0) + 8);
            put_u32(glb, 0x46546C67u), put_u32(glb, 2), put_u32(glb, 0);
            put_u32(glb, (uint32_t)(json_size + jpad)), put_u32(glb, 0x4E4F534Au);
            glb.insert(glb.end(), json, json + json_size);
            glb.insert(glb.end(), jpad, ' ');
            if (bin) {
                put_u32(glb, (uint32_t)bin_size), put_u32(glb, 0x004E4942u);
                glb.insert(glb.end(), bin, bin + bin_size);
            }
            uint32_t total = (uint32_t)glb.size();
            std::memcpy(&glb[8], &total, 4);
            glb.insert(glb.end(), 8, 0);
            ok = loader.LoadBinaryFromMemory(&impl->model, &terr, &twarn, glb.data(), total, base_dir);
        } else {
            ok = loader.LoadASCIIFromString(&impl->model, &terr, &twarn, reinterpret_cast<const char *>(json),
                                            (unsigned int)json_size, base_dir);
        }
        if (const std::string *e = first_unsupported(impl->model, supported_extensions)) {
            if (unsupported && unsupported_cap) snprintf(unsupported, unsupported_cap, "%s", e->c_str());
            delete impl;
            return false;
        }
        if (!ok) {
            if (!ctx.problem.empty()) whole_message(ctx.problem, err, err_cap);
            else first_line(!terr.empty() ? "tinygltf: " + terr : std::string("tinygltf refused the file without giving a reason"),
                            err, err_cap);
            delete impl;
            return false;
        }
        if (ctx.fatal) {
            // An image URI leaving the folder (tinygltf only warns and carries on without its data): refused.
            whole_message(ctx.problem, err, err_cap);
            delete impl;
            return false;
        }
        first_line(twarn, warn, warn_cap);
        expose(impl, doc);
        doc->impl_ = impl;
        return true;
    } catch (const std::bad_alloc &) {
        first_line("out of memory while parsing (tinygltf threw std::bad_alloc)", err, err_cap);
    } catch (const std::exception &e) {
        first_line(std::string("tinygltf threw an exception: ") + e.what(), err, err_cap);
    } catch (...) {
        first_line("tinygltf threw an unknown exception", err, err_cap);
    }
    delete impl;
    std::memset(doc, 0, sizeof *doc);
    return false;
}

extern "C" void gltf_doc_free(gltf_doc *doc)
{
    if (!doc) return;
    delete static_cast<Impl *>(doc->impl_);
    std::memset(doc, 0, sizeof *doc);
}
