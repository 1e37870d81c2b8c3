// Test helper: reads an exported .glb back with tinygltf (an independent parser) into flat arrays; see export_gltf_reader.h.
#include "export_gltf_reader.h"

#include <tiny_gltf.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace
{

bool no_image(tinygltf::Image *, const int, std::string *, std::string *, int, int, const unsigned char *, int,
              void *)
{
    return true;
}

struct Bad : std::runtime_error {
    using std::runtime_error::runtime_error;
};

size_t comps_of(int type)
{
    switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    default: throw Bad("unexpected accessor type");
    }
}

const unsigned char *view_bytes(const tinygltf::Model &m, int view, size_t offset, size_t need)
{
    if (view < 0 || size_t(view) >= m.bufferViews.size())
        throw Bad("bad bufferView index");
    const tinygltf::BufferView &bv = m.bufferViews[size_t(view)];
    if (bv.buffer < 0 || size_t(bv.buffer) >= m.buffers.size())
        throw Bad("bad buffer index");
    const std::vector<unsigned char> &b = m.buffers[size_t(bv.buffer)].data;
    if (offset + need > bv.byteLength || bv.byteOffset + bv.byteLength > b.size())
        throw Bad("accessor outside its bufferView");
    return b.data() + bv.byteOffset + offset;
}

uint32_t read_index(const unsigned char *p, int ctype)
{
    if (ctype == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE)
        return p[0];
    if (ctype == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
        uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
    }
    if (ctype == TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
        uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
    }
    throw Bad("unexpected index component type");
}

size_t index_size(int ctype)
{
    return ctype == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ? 1 : ctype == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT ? 2 : 4;
}

// A FLOAT accessor as dense floats (sparse substitution applied).
std::vector<float> read_floats(const tinygltf::Model &m, int index, uint32_t *sparse_count = nullptr,
                               int *has_view = nullptr)
{
    if (index < 0 || size_t(index) >= m.accessors.size())
        throw Bad("bad accessor index");
    const tinygltf::Accessor &a = m.accessors[size_t(index)];
    if (a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT)
        throw Bad("accessor is not FLOAT");
    size_t nc = comps_of(a.type);
    std::vector<float> out(a.count * nc, 0.0f);
    if (has_view)
        *has_view = a.bufferView >= 0;
    if (a.bufferView >= 0) {
        const tinygltf::BufferView &bv = m.bufferViews[size_t(a.bufferView)];
        size_t stride = bv.byteStride ? bv.byteStride : nc * 4;
        for (size_t i = 0; i < a.count; i++) {
            const unsigned char *p = view_bytes(m, a.bufferView, a.byteOffset + i * stride, nc * 4);
            std::memcpy(&out[i * nc], p, nc * 4);
        }
    }
    if (sparse_count)
        *sparse_count = 0;
    if (a.sparse.isSparse) {
        size_t n = size_t(a.sparse.count);
        int ict = a.sparse.indices.componentType;
        const unsigned char *ip = view_bytes(m, a.sparse.indices.bufferView, size_t(a.sparse.indices.byteOffset),
                                             n * index_size(ict));
        const unsigned char *vp = view_bytes(m, a.sparse.values.bufferView, size_t(a.sparse.values.byteOffset), n * nc * 4);
        uint32_t prev = 0;
        for (size_t i = 0; i < n; i++) {
            uint32_t v = read_index(ip + i * index_size(ict), ict);
            if (v >= a.count || (i > 0 && v <= prev))
                throw Bad("sparse indices out of range or not increasing");
            prev = v;
            std::memcpy(&out[v * nc], vp + i * nc * 4, nc * 4);
        }
        if (sparse_count)
            *sparse_count = uint32_t(n);
    }
    return out;
}

template <typename T> T *dup(const std::vector<T> &v)
{
    T *p = static_cast<T *>(std::malloc(sizeof(T) * (v.size() ? v.size() : 1)));
    if (!p)
        throw std::bad_alloc();
    if (!v.empty())
        std::memcpy(p, v.data(), sizeof(T) * v.size());
    return p;
}

void read_appearance(const tinygltf::Model &m, exp_gltf_t *g)
{
    std::string used;
    for (const auto &e : m.extensionsUsed)
        used += (used.empty() ? "" : ",") + e;
    std::snprintf(g->extensions_used, sizeof g->extensions_used, "%s", used.c_str());
    std::vector<exp_material_t> mats;
    for (const auto &mt : m.materials) {
        exp_material_t e{};
        for (int c = 0; c < 4; c++)
            e.base_color[c] = float(mt.pbrMetallicRoughness.baseColorFactor.at(size_t(c)));
        e.image = -1;
        int ti = mt.pbrMetallicRoughness.baseColorTexture.index;
        if (ti >= 0) {
            const tinygltf::Texture &t = m.textures.at(size_t(ti));
            e.image = t.source;
            if (t.sampler >= 0) {
                e.wrap_s = m.samplers.at(size_t(t.sampler)).wrapS;
                e.wrap_t = m.samplers.at(size_t(t.sampler)).wrapT;
            }
        }
        std::snprintf(e.alpha_mode, sizeof e.alpha_mode, "%s", mt.alphaMode.c_str());
        e.unlit = mt.extensions.count("KHR_materials_unlit") ? 1 : 0;
        e.double_sided = mt.doubleSided ? 1 : 0;
        e.metallic = float(mt.pbrMetallicRoughness.metallicFactor);
        e.roughness = float(mt.pbrMetallicRoughness.roughnessFactor);
        mats.push_back(e);
    }
    g->material_count = uint32_t(mats.size());
    g->materials = dup(mats);
    std::vector<exp_image_t> imgs;
    for (const auto &im : m.images) {
        exp_image_t e{};
        std::snprintf(e.mime, sizeof e.mime, "%s", im.mimeType.c_str());
        if (im.bufferView < 0)
            throw Bad("an image that is not embedded");
        const tinygltf::BufferView &bv = m.bufferViews.at(size_t(im.bufferView));
        const unsigned char *p = view_bytes(m, im.bufferView, 0, bv.byteLength);
        e.data = static_cast<unsigned char *>(std::malloc(bv.byteLength));
        if (!e.data)
            throw std::bad_alloc();
        std::memcpy(e.data, p, bv.byteLength);
        e.size = bv.byteLength;
        imgs.push_back(e);
    }
    g->image_count = uint32_t(imgs.size());
    g->images = dup(imgs);
}

void read_model(const tinygltf::Model &m, exp_gltf_t *g)
{
    std::snprintf(g->generator, sizeof g->generator, "%s", m.asset.generator.c_str());
    if (m.meshes.size() != 1 || m.meshes[0].primitives.empty() || m.meshes[0].primitives.size() > EXP_MAX_PRIMS)
        throw Bad("expected one mesh with 1..16 primitives");
    const tinygltf::Primitive &pr = m.meshes[0].primitives[0];
    auto pos = pr.attributes.find("POSITION");
    if (pos == pr.attributes.end())
        throw Bad("no POSITION");
    std::vector<float> rest = read_floats(m, pos->second);
    g->vertex_count = uint32_t(rest.size() / 3);
    g->rest = dup(rest);
    auto nrm = pr.attributes.find("NORMAL");
    if (nrm != pr.attributes.end())
        g->normals = dup(read_floats(m, nrm->second));
    auto uv = pr.attributes.find("TEXCOORD_0");
    if (uv != pr.attributes.end())
        g->uv = dup(read_floats(m, uv->second));
    auto col = pr.attributes.find("COLOR_0");
    if (col != pr.attributes.end())
        g->colors = dup(read_floats(m, col->second));
    std::vector<uint32_t> idx;
    g->primitive_count = uint32_t(m.meshes[0].primitives.size());
    for (size_t p = 0; p < m.meshes[0].primitives.size(); p++) {
        const tinygltf::Primitive &q = m.meshes[0].primitives[p];
        // One vertex set for the whole mesh: every primitive names the same accessors.
        if (q.attributes != pr.attributes || q.targets != pr.targets)
            throw Bad("primitives with different attributes or targets");
        const tinygltf::Accessor &ia = m.accessors.at(size_t(q.indices));
        size_t isz = index_size(ia.componentType);
        const unsigned char *ip = view_bytes(m, ia.bufferView, ia.byteOffset, ia.count * isz);
        for (size_t i = 0; i < ia.count; i++) {
            idx.push_back(read_index(ip + i * isz, ia.componentType));
            if (idx.back() >= g->vertex_count)
                throw Bad("an index out of range");
        }
        g->prim_material[p] = q.material;
        g->prim_triangles[p] = uint32_t(ia.count / 3);
    }
    g->indices = dup(idx);
    g->triangle_count = uint32_t(idx.size() / 3);
    read_appearance(m, g);

    g->target_count = uint32_t(pr.targets.size());
    std::vector<float> targets;
    std::vector<uint32_t> counts;
    std::vector<int> views;
    for (const auto &t : pr.targets) {
        auto tp = t.find("POSITION");
        if (tp == t.end())
            throw Bad("a target without POSITION");
        uint32_t sc = 0;
        int hv = 0;
        std::vector<float> d = read_floats(m, tp->second, &sc, &hv);
        if (d.size() != rest.size())
            throw Bad("target size differs from POSITION");
        targets.insert(targets.end(), d.begin(), d.end());
        counts.push_back(sc);
        views.push_back(hv);
    }
    g->targets = dup(targets);
    g->sparse_count = dup(counts);
    g->sparse_has_view = dup(views);
    const tinygltf::Value &ex = m.meshes[0].extras;
    if (ex.IsObject() && ex.Has("targetNames") && ex.Get("targetNames").IsArray())
        g->target_name_count = uint32_t(ex.Get("targetNames").ArrayLen());

    if (m.nodes.size() != 1)
        throw Bad("expected one node");
    const tinygltf::Node &n = m.nodes[0];
    g->node_s[0] = g->node_s[1] = g->node_s[2] = 1.0f;
    g->node_r[3] = 1.0f;
    for (size_t i = 0; i < n.translation.size() && i < 3; i++)
        g->node_t[i] = float(n.translation[i]);
    for (size_t i = 0; i < n.rotation.size() && i < 4; i++)
        g->node_r[i] = float(n.rotation[i]);
    for (size_t i = 0; i < n.scale.size() && i < 3; i++)
        g->node_s[i] = float(n.scale[i]);

    g->animation_count = uint32_t(m.animations.size());
    if (m.animations.empty())
        return;
    const tinygltf::Animation &an = m.animations[0];
    for (const auto &ch : an.channels) {
        int path = ch.target_path == "weights"       ? EXP_PATH_WEIGHTS
                   : ch.target_path == "translation" ? EXP_PATH_TRANSLATION
                   : ch.target_path == "rotation"    ? EXP_PATH_ROTATION
                   : ch.target_path == "scale"       ? EXP_PATH_SCALE
                                                     : -1;
        if (path < 0 || ch.target_node != 0)
            throw Bad("unexpected channel");
        const tinygltf::AnimationSampler &s = an.samplers.at(size_t(ch.sampler));
        exp_sampler_t *es = &g->sampler[path];
        std::vector<float> in = read_floats(m, s.input), out = read_floats(m, s.output);
        if (in.empty() || out.size() % in.size())
            throw Bad("sampler output is not a multiple of its input");
        es->present = 1;
        es->count = uint32_t(in.size());
        es->comps = uint32_t(out.size() / in.size());
        es->times = dup(in);
        es->values = dup(out);
        std::snprintf(es->interpolation, sizeof es->interpolation, "%s", s.interpolation.c_str());
    }
}

} // namespace

extern "C" int exp_gltf_read(const char *path, exp_gltf_t *out, char *err, size_t err_len)
{
    std::memset(out, 0, sizeof *out);
    try {
        tinygltf::TinyGLTF loader;
        loader.SetImageLoader(no_image, nullptr);
        tinygltf::Model m;
        std::string e, w;
        if (!loader.LoadBinaryFromFile(&m, &e, &w, path))
            throw Bad("tinygltf: " + e);
        read_model(m, out);
        return 0;
    } catch (const std::exception &ex) {
        exp_gltf_free(out);
        if (err_len)
            std::snprintf(err, err_len, "%s: %s", path, ex.what());
        return -1;
    }
}

extern "C" void exp_gltf_free(exp_gltf_t *g)
{
    if (!g)
        return;
    std::free(g->rest);
    std::free(g->normals);
    std::free(g->uv);
    std::free(g->colors);
    std::free(g->indices);
    std::free(g->materials);
    for (uint32_t i = 0; g->images && i < g->image_count; i++)
        std::free(g->images[i].data);
    std::free(g->images);
    std::free(g->targets);
    std::free(g->sparse_count);
    std::free(g->sparse_has_view);
    for (auto &s : g->sampler) {
        std::free(s.times);
        std::free(s.values);
    }
    std::memset(g, 0, sizeof *g);
}

extern "C" void exp_sampler_eval(const exp_sampler_t *s, int is_rotation, double t, double *out)
{
    uint32_t n = s->count, c = s->comps;
    if (t <= s->times[0] || n == 1) {
        for (uint32_t k = 0; k < c; k++)
            out[k] = s->values[k];
        return;
    }
    if (t >= s->times[n - 1]) {
        for (uint32_t k = 0; k < c; k++)
            out[k] = s->values[(size_t)(n - 1) * c + k];
        return;
    }
    uint32_t j = 0;
    while (j + 1 < n && s->times[j + 1] < t)
        j++;
    double t0 = s->times[j], t1 = s->times[j + 1];
    double u = (t - t0) / (t1 - t0);
    const float *a = s->values + (size_t)j * c, *b = a + c;
    if (!is_rotation) {
        for (uint32_t k = 0; k < c; k++)
            out[k] = a[k] + u * (double(b[k]) - a[k]);
        return;
    }
    // glTF 2.0 Appendix C: slerp on the shorter arc.
    double dot = 0.0;
    for (int k = 0; k < 4; k++)
        dot += double(a[k]) * b[k];
    double sgn = dot < 0 ? -1.0 : 1.0, ad = std::fabs(dot), wa, wb;
    if (ad > 0.9999995) {
        wa = 1.0 - u;
        wb = u;
    } else {
        double th = std::acos(ad);
        wa = std::sin((1.0 - u) * th) / std::sin(th);
        wb = std::sin(u * th) / std::sin(th);
    }
    double nn = 0.0;
    for (int k = 0; k < 4; k++) {
        out[k] = wa * a[k] + sgn * wb * b[k];
        nn += out[k] * out[k];
    }
    nn = std::sqrt(nn);
    for (int k = 0; k < 4; k++)
        out[k] /= nn;
}
