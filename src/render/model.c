/* The drawn mesh: vertex streams, incremental normals, tint, textures with mipmaps, materials and their draws. */
#include "render/render_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/log.h"
#include "mesh/mesh.h"
#include "mesh/vcache.h"

/* Vertex bindings of the mesh pipelines (pipeline.c builds them in this order). */
enum { BIND_POS, BIND_NORMAL, BIND_TINT, BIND_UV, BIND_COLOR, BIND_COUNT };

static VkDeviceSize align_up(VkDeviceSize v, VkDeviceSize a) { return (v + a - 1) / a * a; }

/* ---- textures ----------------------------------------------------------------- */

/* sRGB <-> linear for the mip chain: averaging sRGB bytes directly would
 * darken every minified edge (a black/white checker must fade to mid grey in
 * light, 0.5 linear = sRGB 188, not to sRGB 128). */
static float srgb_lut[256];
static uint8_t linear_lut[4096];

static void luts_init(void)
{
    if (srgb_lut[255] == 1.0f)
        return;
    for (int i = 0; i < 256; i++) {
        float c = (float)i / 255.0f;
        srgb_lut[i] = c <= 0.04045f ? c / 12.92f : powf((c + 0.055f) / 1.055f, 2.4f);
    }
    for (int i = 0; i < 4096; i++) {
        float l = (float)i / 4095.0f;
        float c = l <= 0.0031308f ? 12.92f * l : 1.055f * powf(l, 1.0f / 2.4f) - 0.055f;
        int b = (int)(c * 255.0f + 0.5f);
        linear_lut[i] = (uint8_t)(b < 0 ? 0 : b > 255 ? 255 : b);
    }
}

/* One box-filtered level from the one above (2×2 texels, the last row or
 * column repeated for odd sizes), colour in linear light, alpha as it is. */
static void halve(const uint8_t *src, uint32_t sw, uint32_t sh, uint8_t *dst, uint32_t dw, uint32_t dh)
{
    for (uint32_t y = 0; y < dh; y++) {
        uint32_t y0 = 2 * y < sh ? 2 * y : sh - 1, y1 = 2 * y + 1 < sh ? 2 * y + 1 : sh - 1;
        for (uint32_t x = 0; x < dw; x++) {
            uint32_t x0 = 2 * x < sw ? 2 * x : sw - 1, x1 = 2 * x + 1 < sw ? 2 * x + 1 : sw - 1;
            const uint8_t *p[4] = {src + 4 * ((size_t)y0 * sw + x0), src + 4 * ((size_t)y0 * sw + x1),
                                   src + 4 * ((size_t)y1 * sw + x0), src + 4 * ((size_t)y1 * sw + x1)};
            uint8_t *o = dst + 4 * ((size_t)y * dw + x);
            for (int c = 0; c < 3; c++) {
                float l = 0.25f * (srgb_lut[p[0][c]] + srgb_lut[p[1][c]] + srgb_lut[p[2][c]] + srgb_lut[p[3][c]]);
                o[c] = linear_lut[(int)(l * 4095.0f + 0.5f)];
            }
            o[3] = (uint8_t)((p[0][3] + p[1][3] + p[2][3] + p[3][3] + 2) / 4);
        }
    }
}

typedef struct mip_upload {
    VkImage image;
    uint32_t levels;
    VkBufferImageCopy regions[16];
} mip_upload_t;

static void record_mips(VkCommandBuffer cmd, VkBuffer staging, void *user)
{
    const mip_upload_t *u = user;
    VkImageMemoryBarrier bar = {
        .sType = VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER,
        .dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT,
        .oldLayout = VK_IMAGE_LAYOUT_UNDEFINED,
        .newLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
        .srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
        .dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
        .image = u->image,
        .subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, u->levels, 0, 1},
    };
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, NULL, 0,
                         NULL, 1, &bar);
    vkCmdCopyBufferToImage(cmd, staging, u->image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, u->levels, u->regions);
    /* The frames that follow on this queue sample it in the fragment shader. */
    bar.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    bar.dstAccessMask = VK_ACCESS_SHADER_READ_BIT;
    bar.oldLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
    bar.newLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT, 0, 0, NULL, 0,
                         NULL, 1, &bar);
}

/* An R8G8B8A8_SRGB texture with its full mip chain from `rgba` (w×h). Levels
 * larger than the device's maxImageDimension2D are skipped (the image is
 * drawn from the first level that fits). */
static int texture_create(render_t *r, const uint8_t *rgba, uint32_t w, uint32_t h, render_texture_t *t,
                          const char *what, mt_diag_t *d)
{
    memset(t, 0, sizeof *t);
    luts_init();
    uint32_t lw[16], lh[16], levels = 0;
    size_t off[16], total = 0;
    for (uint32_t x = w, y = h; levels < 16; levels++) {
        lw[levels] = x;
        lh[levels] = y;
        off[levels] = total;
        total += (size_t)x * y * 4;
        if (x == 1 && y == 1)
            break;
        x = x > 1 ? x / 2 : 1;
        y = y > 1 ? y / 2 : 1;
    }
    if (levels < 16)
        levels++;
    uint8_t *chain = malloc(total);
    if (!chain)
        return mt_diag_set(d, MT_ERR_NOMEM, "%s: out of memory for %ux%u texels and their mipmaps", what, w, h);
    memcpy(chain, rgba, (size_t)w * h * 4);
    for (uint32_t i = 1; i < levels; i++)
        halve(chain + off[i - 1], lw[i - 1], lh[i - 1], chain + off[i], lw[i], lh[i]);
    uint32_t maxdim = r->props.limits.maxImageDimension2D, first = 0;
    while (first + 1 < levels && (lw[first] > maxdim || lh[first] > maxdim))
        first++;
    t->levels = levels - first;
    VkImageCreateInfo ci = {
        .sType = VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO,
        .imageType = VK_IMAGE_TYPE_2D,
        .format = VK_FORMAT_R8G8B8A8_SRGB,
        .extent = {lw[first], lh[first], 1},
        .mipLevels = t->levels,
        .arrayLayers = 1,
        .samples = VK_SAMPLE_COUNT_1_BIT,
        .tiling = VK_IMAGE_TILING_OPTIMAL,
        .usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT,
        .sharingMode = VK_SHARING_MODE_EXCLUSIVE,
        .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED,
    };
    int err = 0;
    VkResult res = vkCreateImage(r->device, &ci, NULL, &t->image);
    if (res != VK_SUCCESS) {
        t->image = VK_NULL_HANDLE;
        err = render__vk_fail(d, "vkCreateImage", res, "%s %ux%u", what, lw[first], lh[first]);
        goto out;
    }
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(r->device, t->image, &req);
    int type = render__memory_type(r, req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT, 0);
    if (type < 0)
        type = render__memory_type(r, req.memoryTypeBits, 0, 0);
    VkMemoryAllocateInfo ai = {.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO, .allocationSize = req.size,
                               .memoryTypeIndex = (uint32_t)(type < 0 ? 0 : type)};
    if (type < 0) {
        err = mt_diag_set(d, MT_ERR_UNSUPPORTED, "no memory type for %s on %s", what, r->props.deviceName);
        goto out;
    }
    res = vkAllocateMemory(r->device, &ai, NULL, &t->mem);
    if (res != VK_SUCCESS) {
        t->mem = VK_NULL_HANDLE;
        err = render__vk_fail(d, "vkAllocateMemory", res, "%s (%llu bytes)", what, (unsigned long long)req.size);
        goto out;
    }
    if ((res = vkBindImageMemory(r->device, t->image, t->mem, 0)) != VK_SUCCESS) {
        err = render__vk_fail(d, "vkBindImageMemory", res, "%s", what);
        goto out;
    }
    VkImageViewCreateInfo vci = {
        .sType = VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO,
        .image = t->image,
        .viewType = VK_IMAGE_VIEW_TYPE_2D,
        .format = VK_FORMAT_R8G8B8A8_SRGB,
        .subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, t->levels, 0, 1},
    };
    if ((res = vkCreateImageView(r->device, &vci, NULL, &t->view)) != VK_SUCCESS) {
        t->view = VK_NULL_HANDLE;
        err = render__vk_fail(d, "vkCreateImageView", res, "%s", what);
        goto out;
    }
    mip_upload_t u = {.image = t->image, .levels = t->levels};
    for (uint32_t i = 0; i < t->levels; i++)
        u.regions[i] = (VkBufferImageCopy){
            .bufferOffset = off[first + i] - off[first],
            .imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, i, 0, 1},
            .imageExtent = {lw[first + i], lh[first + i], 1},
        };
    err = render__staged_upload(r, chain + off[first], total - off[first], what, record_mips, &u, d);
out:
    free(chain);
    if (err)
        render__textures_destroy(r, t, 1);
    return err;
}

void render__textures_destroy(render_t *r, render_texture_t *t, uint32_t n)
{
    for (uint32_t i = 0; t && i < n; i++) {
        if (r->device) {
            if (t[i].view)
                vkDestroyImageView(r->device, t[i].view, NULL);
            if (t[i].image)
                vkDestroyImage(r->device, t[i].image, NULL);
            if (t[i].mem)
                vkFreeMemory(r->device, t[i].mem, NULL);
        }
        memset(&t[i], 0, sizeof t[i]);
    }
}

int render__white_create(render_t *r, mt_diag_t *d)
{
    static const uint8_t white[4] = {255, 255, 255, 255};
    return texture_create(r, white, 1, 1, &r->white, "white texture", d);
}

/* ---- lifetime -------------------------------------------------------------------- */

void render__model_release(render_t *r)
{
    for (uint32_t i = 0; i < RENDER_FRAMES_IN_FLIGHT; i++) {
        render__buffer_destroy(r, &r->slots[i].verts);
        free(r->slots[i].stale);
        r->slots[i].stale = NULL;
    }
    render__buffer_destroy(r, &r->index_buf);
    render__buffer_destroy(r, &r->static_buf);
    render__buffer_destroy(r, &r->dummy);
    render__textures_destroy(r, r->textures, r->texture_count);
    if (r->device && r->mat_pool)
        vkDestroyDescriptorPool(r->device, r->mat_pool, NULL); /* frees the materials' sets */
    r->mat_pool = VK_NULL_HANDLE;
    free(r->textures);
    free(r->mats);
    free(r->draws);
    free(r->src_of);
    free(r->src_pos);
    free(r->draw_pos);
    free(r->draw_nrm);
    free(r->tint);
    free(r->faces_src);
    free(r->group_nrm);
    free(r->moved);
    free(r->gd_offset);
    free(r->gd);
    mesh_normal_cache_free(&r->ncache);
    mesh_normal_groups_free(&r->groups);
    r->textures = NULL;
    r->mats = NULL;
    r->draws = NULL;
    r->src_of = r->faces_src = r->moved = r->gd_offset = r->gd = NULL;
    r->src_pos = r->draw_pos = r->draw_nrm = r->tint = r->group_nrm = NULL;
    r->stale_words = 0;
    r->texture_count = r->mat_count = r->draw_count = 0;
    r->nsrc = r->nv = r->nf = 0;
    r->has_uv = r->has_color = r->tint_on = false;
    r->plain_mat = (render_material_gpu_t){0};
}

/* ---- set the mesh ----------------------------------------------------------------- */

static int check_desc(const render_mesh_desc_t *m, uint32_t nv, mt_diag_t *d)
{
    uint32_t ns = m->source_count;
    if (ns > MESH_MAX_VERTICES || nv > MESH_MAX_VERTICES || m->face_count > MESH_MAX_FACES)
        return mt_diag_set(d, MT_ERR_LIMIT, "render_set_mesh: %u/%u vertices, %u faces exceed %u / %u", ns, nv,
                           m->face_count, MESH_MAX_VERTICES, MESH_MAX_FACES);
    if ((ns && !m->positions) || (m->face_count && !m->faces) || (m->face_count && !nv))
        return mt_diag_set(d, MT_ERR_INVALID, "render_set_mesh: %u vertices, %u faces with %s NULL", ns,
                           m->face_count, !m->positions ? "positions" : "faces");
    if (!m->source && nv != ns)
        return mt_diag_set(d, MT_ERR_INVALID, "render_set_mesh: vertex_count %u != source_count %u without a source map",
                           nv, ns);
    for (uint32_t i = 0; m->source && i < nv; i++)
        if (m->source[i] >= ns)
            return mt_diag_set(d, MT_ERR_INVALID, "render_set_mesh: source[%u] = %u, not below %u", i, m->source[i], ns);
    for (uint64_t i = 0; i < (uint64_t)m->face_count * 3; i++)
        if (m->faces[i] >= nv)
            return mt_diag_set(d, MT_ERR_INVALID, "render_set_mesh: face %llu uses vertex %u, mesh has %u",
                               (unsigned long long)(i / 3), m->faces[i], nv);
    for (uint32_t i = 0; m->face_material && i < m->face_count; i++)
        if (m->face_material[i] >= (m->material_count ? m->material_count : 1))
            return mt_diag_set(d, MT_ERR_INVALID, "render_set_mesh: face %u uses material %u of %u", i,
                               m->face_material[i], m->material_count);
    for (uint32_t i = 0; i < m->material_count; i++)
        if (m->materials[i].image >= (int32_t)m->image_count)
            return mt_diag_set(d, MT_ERR_INVALID, "render_set_mesh: material %u uses image %d of %u", i,
                               m->materials[i].image, m->image_count);
    for (uint32_t i = 0; i < m->image_count; i++)
        if (!m->images[i].rgba || !m->images[i].width || !m->images[i].height)
            return mt_diag_set(d, MT_ERR_INVALID, "render_set_mesh: image %u has no pixels", i);
    return 0;
}

static void write_material_set(render_t *r, VkDescriptorSet set, VkImageView view, VkSampler sampler)
{
    VkDescriptorImageInfo ii = {.sampler = sampler, .imageView = view,
                                .imageLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
    VkWriteDescriptorSet w = {
        .sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET,
        .dstSet = set,
        .descriptorCount = 1,
        .descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
        .pImageInfo = &ii,
    };
    vkUpdateDescriptorSets(r->device, 1, &w, 0, NULL);
}

/* Textures, descriptor sets, push constants, pipeline keys and pipelines of
 * the materials (and of the plain view), made at load time so that a frame
 * never compiles one. */
static int materials_create(render_t *r, const render_mesh_desc_t *m, mt_diag_t *d)
{
    static const mesh_material_t fallback = {.base_color = {1, 1, 1, 1}, .image = -1, .alpha_cutoff = 0.5f,
                                             .double_sided = true};
    const mesh_material_t *mats = m->material_count ? m->materials : &fallback;
    uint32_t nm = m->material_count ? m->material_count : 1;
    r->mats = calloc(nm, sizeof *r->mats);
    r->textures = calloc(m->image_count ? m->image_count : 1, sizeof *r->textures);
    if (!r->mats || !r->textures)
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for %u materials", nm);
    r->mat_count = nm;
    /* Only the images some material samples are uploaded. */
    for (uint32_t i = 0; i < m->image_count; i++) {
        bool used = false;
        for (uint32_t k = 0; k < nm && !used; k++)
            used = mats[k].image == (int32_t)i && r->has_uv;
        if (!used)
            continue;
        char what[96];
        snprintf(what, sizeof what, "texture %u (%s)", i, m->images[i].name);
        int err = texture_create(r, m->images[i].rgba, m->images[i].width, m->images[i].height, &r->textures[i],
                                 what, d);
        r->texture_count = i + 1;
        if (err)
            return err;
    }
    VkDescriptorPoolSize ps = {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, nm + 1};
    VkDescriptorPoolCreateInfo pci = {.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO, .maxSets = nm + 1,
                                      .poolSizeCount = 1, .pPoolSizes = &ps};
    VkResult res = vkCreateDescriptorPool(r->device, &pci, NULL, &r->mat_pool);
    if (res != VK_SUCCESS) {
        r->mat_pool = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateDescriptorPool", res, "%u materials", nm);
    }
    uint32_t cull_closed = m->outward_closed ? RENDER_KEY_CULL : 0;
    for (uint32_t k = 0; k <= nm; k++) {
        render_material_gpu_t *g = k < nm ? &r->mats[k] : &r->plain_mat;
        VkDescriptorSetAllocateInfo dai = {.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO,
                                           .descriptorPool = r->mat_pool, .descriptorSetCount = 1,
                                           .pSetLayouts = &r->material_layout};
        if ((res = vkAllocateDescriptorSets(r->device, &dai, &g->set)) != VK_SUCCESS)
            return render__vk_fail(d, "vkAllocateDescriptorSets", res, "material %u", k);
        const mesh_material_t *mt = k < nm ? &mats[k] : &fallback;
        bool textured = k < nm && mt->image >= 0 && r->has_uv && r->textures[mt->image].view;
        VkSampler sampler;
        int err = render__sampler(r, mt->wrap_s, mt->wrap_t, mt->nearest, !mt->no_mipmaps, &sampler, d);
        if (err)
            return err;
        write_material_set(r, g->set, textured ? r->textures[mt->image].view : r->white.view, sampler);
        memcpy(g->push.base_color, k < nm ? mt->base_color : fallback.base_color, sizeof g->push.base_color);
        g->push.alpha_cutoff = mt->alpha_cutoff;
        g->key = (textured ? RENDER_KEY_TEXTURED : 0) | (k < nm && r->has_color ? RENDER_KEY_VCOLOR : 0) |
                 (mt->unlit && k < nm ? RENDER_KEY_UNLIT : 0) |
                 (k < nm && mt->alpha_mode == MESH_ALPHA_MASK ? RENDER_KEY_MASK : 0) |
                 (k < nm && mt->alpha_mode == MESH_ALPHA_BLEND ? RENDER_KEY_BLEND : 0) |
                 (k < nm && !mt->double_sided ? RENDER_KEY_CULL : cull_closed);
        VkPipeline p;
        if ((err = render__mesh_pipeline(r, g->key, &p, d)) != 0 ||
            (err = render__mesh_pipeline(r, g->key | RENDER_KEY_TINT, &p, d)) != 0)
            return err;
    }
    return 0;
}

/* The index buffer sorted into one run per material: opaque and masked
 * materials first, blended ones last (drawn over what is behind them). */
static int draws_create(render_t *r, const render_mesh_desc_t *m, uint32_t **sorted, mt_diag_t *d)
{
    uint32_t nm = r->mat_count, nf = m->face_count;
    uint32_t *count = calloc(nm, sizeof *count), *start = calloc(nm, sizeof *start);
    *sorted = malloc(sizeof(uint32_t) * 3 * (size_t)(nf ? nf : 1));
    r->draws = calloc(nm, sizeof *r->draws);
    if (!count || !start || !*sorted || !r->draws) {
        free(count);
        free(start);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for %u faces", nf);
    }
    for (uint32_t f = 0; f < nf; f++)
        count[m->face_material ? m->face_material[f] : 0]++;
    uint32_t at = 0;
    for (int blend = 0; blend < 2; blend++)
        for (uint32_t k = 0; k < nm; k++) {
            if (!count[k] || (bool)(r->mats[k].key & RENDER_KEY_BLEND) != (bool)blend)
                continue;
            start[k] = at;
            r->draws[r->draw_count++] = (render_draw_t){3 * at, 3 * count[k], k};
            at += count[k];
        }
    for (uint32_t f = 0; f < nf; f++) {
        uint32_t k = m->face_material ? m->face_material[f] : 0;
        memcpy(*sorted + 3 * (size_t)start[k]++, m->faces + 3 * (size_t)f, 3 * sizeof(uint32_t));
    }
    free(count);
    free(start);
    return 0;
}

/* The draw order: each opaque or masked run's triangles reordered for the
 * vertex cache (Tipsify, mesh/vcache.h; blended runs keep the caller's
 * order, which they are composited in), then the drawn vertices numbered by
 * first use, so that the indices of nearby triangles are near one another
 * too (lavapipe's vertex cache is indexed by the index modulo its size:
 * Mesa's draw module, vsplit). `sorted` is remapped in place; old_of[new]
 * is the caller's drawn vertex. The opaque picture is the same: the depth
 * test decides which triangle shows, whatever the order. Armadillo's bare
 * frame on llvmpipe: 168–188 -> 117 ms of CPU (README, "The floor of the
 * frame"). */
static int draw_order(render_t *r, uint32_t *sorted, uint32_t **old_of, mt_diag_t *d)
{
    uint32_t nv = r->nv;
    uint32_t *new_of = malloc(sizeof(uint32_t) * nv);
    uint32_t *run = malloc(sizeof(uint32_t) * 3 * (size_t)r->nf), *order = malloc(sizeof(uint32_t) * r->nf);
    *old_of = malloc(sizeof(uint32_t) * nv);
    int err = new_of && run && order && *old_of ? 0 : MT_ERR_NOMEM;
    for (uint32_t i = 0; !err && i < r->draw_count; i++) {
        const render_draw_t *dr = &r->draws[i];
        if (r->mats[dr->material].key & RENDER_KEY_BLEND)
            continue;
        uint32_t *tri = sorted + dr->first, nt = dr->count / 3;
        if ((err = mesh_vcache_order(tri, nt, nv, RENDER_VCACHE_SIZE, order)) != 0)
            break;
        for (uint32_t t = 0; t < nt; t++)
            memcpy(run + 3 * (size_t)t, tri + 3 * (size_t)order[t], 3 * sizeof(uint32_t));
        memcpy(tri, run, sizeof(uint32_t) * 3 * (size_t)nt);
    }
    if (!err) {
        memset(new_of, 0xff, sizeof(uint32_t) * nv);
        uint32_t n = 0;
        for (size_t i = 0; i < 3 * (size_t)r->nf; i++) {
            uint32_t v = sorted[i];
            if (new_of[v] == UINT32_MAX) {
                new_of[v] = n;
                (*old_of)[n++] = v;
            }
            sorted[i] = new_of[v];
        }
        for (uint32_t v = 0; v < nv; v++) /* drawn by no triangle: last */
            if (new_of[v] == UINT32_MAX)
                (*old_of)[n++] = v;
    }
    free(new_of);
    free(run);
    free(order);
    if (err)
        return mt_diag_set(d, err, "render_set_mesh: ordering %u triangles: %s", r->nf, mt_strerror(err));
    return 0;
}

/* Device-local uv | colour streams of the drawn vertices. */
static int static_streams_create(render_t *r, const render_mesh_desc_t *m, const uint32_t *old_of, mt_diag_t *d)
{
    VkDeviceSize uv_bytes = r->has_uv ? align_up((VkDeviceSize)r->nv * 8, 256) : 0;
    VkDeviceSize col_bytes = r->has_color ? (VkDeviceSize)r->nv * 16 : 0;
    if (!uv_bytes && !col_bytes)
        return 0;
    r->uv_offset = 0;
    r->color_offset = uv_bytes;
    uint8_t *data = calloc(1, (size_t)(uv_bytes + col_bytes));
    if (!data)
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for the vertex streams");
    for (uint32_t i = 0; r->has_uv && i < r->nv; i++)
        memcpy(data + 8 * (size_t)i, m->uv + 2 * (size_t)old_of[i], 8);
    for (uint32_t i = 0; r->has_color && i < r->nv; i++)
        memcpy(data + uv_bytes + 16 * (size_t)i, m->color + 4 * (size_t)r->src_of[i], 16);
    int err = render__buffer_create(r, uv_bytes + col_bytes,
                                    VK_BUFFER_USAGE_VERTEX_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT, false,
                                    &r->static_buf, "vertex streams", d);
    if (!err)
        err = render__buffer_upload(r, &r->static_buf, data, uv_bytes + col_bytes, d);
    free(data);
    return err;
}

static void mark_all_dirty(render_t *r)
{
    uint32_t nblk = (r->nv + RENDER_STALE_BLOCK - 1) >> RENDER_STALE_SHIFT;
    for (uint32_t i = 0; i < RENDER_FRAMES_IN_FLIGHT; i++) {
        for (uint32_t b = 0; b < nblk; b++)
            r->slots[i].stale[b >> 6] |= 1ull << (b & 63u);
        r->slots[i].tint_gen = 0;
    }
    r->tint_gen++;
}

/* The CSR group -> drawn vertices (ascending), for the per-frame update. */
static int group_drawn_create(render_t *r)
{
    uint32_t ng = r->groups.count;
    r->gd_offset = calloc((size_t)ng + 1, sizeof(uint32_t));
    r->gd = malloc(sizeof(uint32_t) * r->nv);
    if (!r->gd_offset || !r->gd)
        return MT_ERR_NOMEM;
    for (uint32_t i = 0; i < r->nv; i++)
        r->gd_offset[r->groups.of_vertex[r->src_of[i]] + 1]++;
    for (uint32_t k = 0; k < ng; k++)
        r->gd_offset[k + 1] += r->gd_offset[k];
    for (uint32_t i = 0; i < r->nv; i++)
        r->gd[r->gd_offset[r->groups.of_vertex[r->src_of[i]]]++] = i;
    for (uint32_t k = ng; k > 0; k--)
        r->gd_offset[k] = r->gd_offset[k - 1];
    r->gd_offset[0] = 0;
    return 0;
}

int render_set_mesh_desc(render_t *r, const render_mesh_desc_t *m, mt_diag_t *d)
{
    if (!r || !m)
        return mt_diag_set(d, MT_ERR_INVALID, "render_set_mesh: NULL renderer or desc");
    uint32_t nv = m->vertex_count ? m->vertex_count : m->source_count;
    int err = check_desc(m, nv, d);
    if (err)
        return err;
    /* The old buffers may be in use by frames in flight. */
    VkResult res = vkDeviceWaitIdle(r->device);
    if (res != VK_SUCCESS)
        return render__vk_fail(d, "vkDeviceWaitIdle", res, "render_set_mesh");
    render__model_release(r);
    if (m->face_count == 0 || nv == 0)
        return 0;

    uint32_t ns = m->source_count, nf = m->face_count;
    r->nsrc = ns;
    r->nv = nv;
    r->nf = nf;
    r->has_uv = m->uv != NULL;
    r->has_color = m->color != NULL;
    /* The materials and the index buffer first: the drawn vertices are
     * numbered in the order the triangles draw them. */
    uint32_t *sorted = NULL, *old_of = NULL;
    if ((err = materials_create(r, m, d)) || (err = draws_create(r, m, &sorted, d)) ||
        (err = draw_order(r, sorted, &old_of, d)))
        goto fail;
    r->src_of = malloc(sizeof(uint32_t) * nv);
    r->src_pos = malloc(sizeof(float) * 3 * ns);
    r->draw_pos = malloc(sizeof(float) * 3 * nv);
    r->draw_nrm = malloc(sizeof(float) * 3 * nv);
    r->tint = calloc((size_t)nv * 4, sizeof(float));
    r->faces_src = malloc(sizeof(uint32_t) * 3 * (size_t)nf);
    if (!r->src_of || !r->src_pos || !r->draw_pos || !r->draw_nrm || !r->tint || !r->faces_src) {
        err = mt_diag_set(d, MT_ERR_NOMEM, "render_set_mesh: out of memory for %u vertices", nv);
        goto fail;
    }
    for (uint32_t i = 0; i < nv; i++)
        r->src_of[i] = m->source ? m->source[old_of[i]] : old_of[i];
    memcpy(r->src_pos, m->positions, sizeof(float) * 3 * ns);
    /* The normals' faces in the caller's order (their sums do not depend on
     * how the triangles are drawn). */
    for (size_t i = 0; i < 3 * (size_t)nf; i++)
        r->faces_src[i] = m->source ? m->source[m->faces[i]] : m->faces[i];
    if ((err = mesh_normal_groups_from(m->normal_group, ns, m->group_count, r->faces_src, nf, &r->groups)) != 0) {
        mt_diag_set(d, err, "render_set_mesh: %s", err == MT_ERR_INVALID ? "a normal group is out of range"
                                                                          : mt_strerror(err));
        goto fail;
    }
    uint32_t ng = r->groups.count;
    r->group_nrm = malloc(sizeof(float) * 3 * (ng ? ng : 1));
    r->moved = malloc(sizeof(uint32_t) * ns);
    r->stale_words = (nv + 64 * RENDER_STALE_BLOCK - 1) / (64 * RENDER_STALE_BLOCK);
    for (uint32_t i = 0; i < RENDER_FRAMES_IN_FLIGHT; i++)
        r->slots[i].stale = calloc(r->stale_words, sizeof(uint64_t));
    bool slots_ok = true;
    for (uint32_t i = 0; i < RENDER_FRAMES_IN_FLIGHT; i++)
        slots_ok = slots_ok && r->slots[i].stale;
    if (!r->group_nrm || !r->moved || !slots_ok || group_drawn_create(r) ||
        mesh_normal_cache_build(&r->groups, r->faces_src, nf, r->src_pos, &r->ncache, r->group_nrm)) {
        err = mt_diag_set(d, MT_ERR_NOMEM, "render_set_mesh: out of memory for %u normal groups", ng);
        goto fail;
    }
    for (uint32_t i = 0; i < nv; i++) {
        uint32_t s = r->src_of[i];
        memcpy(r->draw_pos + 3 * (size_t)i, r->src_pos + 3 * (size_t)s, sizeof(float) * 3);
        memcpy(r->draw_nrm + 3 * (size_t)i, r->group_nrm + 3 * (size_t)r->groups.of_vertex[s], sizeof(float) * 3);
    }

    VkDeviceSize isize = (VkDeviceSize)nf * 3 * sizeof(uint32_t);
    err = render__buffer_create(r, isize, VK_BUFFER_USAGE_INDEX_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT,
                                false, &r->index_buf, "index buffer", d);
    if (!err)
        err = render__buffer_upload(r, &r->index_buf, sorted, isize, d);
    if (err || (err = static_streams_create(r, m, old_of, d)))
        goto fail;
    if ((err = render__buffer_create(r, 64, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, true, &r->dummy, "dummy stream", d)))
        goto fail;
    memset(r->dummy.map, 0, 64);

    /* One host-visible buffer per slot: positions, normals (nv×3 floats
     * each), tint (nv×4), each stream at an offset aligned for any format. */
    VkDeviceSize stream = align_up((VkDeviceSize)nv * 3 * sizeof(float), 256);
    r->verts_normal_offset = stream;
    r->verts_tint_offset = 2 * stream;
    for (uint32_t i = 0; i < RENDER_FRAMES_IN_FLIGHT; i++)
        if ((err = render__buffer_create(r, 2 * stream + (VkDeviceSize)nv * 16, VK_BUFFER_USAGE_VERTEX_BUFFER_BIT,
                                         true, &r->slots[i].verts, "vertex buffer", d)))
            goto fail;
    mark_all_dirty(r);
    free(sorted);
    free(old_of);
    return 0;
fail:
    free(sorted);
    free(old_of);
    render__model_release(r);
    return err;
}

int render_set_mesh(render_t *r, const float *positions, const uint32_t *faces, uint32_t nv, uint32_t nf)
{
    if (!r)
        return MT_ERR_INVALID;
    mt_diag_t d = {{0}};
    render_mesh_desc_t m = {.positions = positions, .source_count = nv, .faces = faces, .face_count = nf};
    int err = render_set_mesh_desc(r, &m, &d);
    if (err)
        MT_ERROR("render", "%s", d.msg);
    return err;
}

int render_set_model(render_t *r, const mesh_t *m, const mesh_topology_t *t, const float *positions, mt_diag_t *d)
{
    if (!r || !m || !t || !positions)
        return mt_diag_set(d, MT_ERR_INVALID, "render_set_model: NULL argument");
    mesh_split_t split = {0};
    mesh_normal_groups_t groups = {0};
    int err = mesh_split_build(m, &split);
    if (!err)
        err = mesh_normal_groups_build(m, t, &groups);
    if (err) {
        mt_diag_set(d, err, "render_set_model: %s", mt_strerror(err));
    } else {
        const mesh_appearance_t *a = &m->look;
        render_mesh_desc_t desc = {
            .positions = positions,
            .source_count = m->vertex_count,
            .source = split.source,
            .vertex_count = split.count,
            .faces = split.faces,
            .face_count = m->face_count,
            .uv = split.uv,
            .color = a->color,
            .normal_group = groups.of_vertex,
            .group_count = groups.count,
            .face_material = a->face_material,
            .materials = a->materials,
            .material_count = a->material_count,
            .images = a->images,
            .image_count = a->image_count,
            .outward_closed = mesh_topology_outward_closed(t, m->positions),
        };
        err = render_set_mesh_desc(r, &desc, d);
    }
    mesh_split_free(&split);
    mesh_normal_groups_free(&groups);
    return err;
}

/* ---- per frame -------------------------------------------------------------------- */

int render_update_positions(render_t *r, const float *p)
{
    if (!r || !p)
        return MT_ERR_INVALID;
    if (r->nsrc == 0)
        return MT_ERR_USAGE;
    /* 1. The vertices that moved: compared with what was last given, so
     * every writer of the positions (the solve, the volume correction,
     * playback, undo) is caught and an unchanged vertex costs one compare. */
    uint32_t n = 0;
    for (uint32_t s = 0; s < r->nsrc; s++) {
        float *q = r->src_pos + 3 * (size_t)s;
        const float *in = p + 3 * (size_t)s;
        if (memcmp(q, in, sizeof(float) * 3) == 0)
            continue;
        memcpy(q, in, sizeof(float) * 3);
        r->moved[n++] = s;
    }
    if (n == 0)
        return 0;
    /* 2. The normals they change (their faces' groups), exactly as a full
     * recomputation would give them. */
    const uint32_t *changed;
    uint32_t ng = mesh_normal_cache_update(&r->ncache, &r->groups, r->faces_src, r->src_pos, r->moved, n,
                                           r->group_nrm, &changed);
    /* 3. The drawn copies of those groups (a moved vertex's group is among
     * them), marked stale in every slot: a slot still in flight catches up
     * when it is next recorded. */
    uint64_t *stale[RENDER_FRAMES_IN_FLIGHT];
    for (uint32_t i = 0; i < RENDER_FRAMES_IN_FLIGHT; i++)
        stale[i] = r->slots[i].stale;
    for (uint32_t k = 0; k < ng; k++) {
        uint32_t gi = changed[k];
        const float *nrm = r->group_nrm + 3 * (size_t)gi;
        for (uint32_t j = r->gd_offset[gi]; j < r->gd_offset[gi + 1]; j++) {
            uint32_t i = r->gd[j];
            memcpy(r->draw_pos + 3 * (size_t)i, r->src_pos + 3 * (size_t)r->src_of[i], sizeof(float) * 3);
            memcpy(r->draw_nrm + 3 * (size_t)i, nrm, sizeof(float) * 3);
            uint32_t blk = i >> RENDER_STALE_SHIFT;
            uint64_t bit = 1ull << (blk & 63u);
            for (uint32_t sl = 0; sl < RENDER_FRAMES_IN_FLIGHT; sl++)
                stale[sl][blk >> 6] |= bit;
        }
    }
    return 0;
}

int render_set_tint(render_t *r, const float *rgba)
{
    if (!r)
        return MT_ERR_INVALID;
    if (r->nsrc == 0)
        return MT_ERR_USAGE;
    bool on = false;
    for (uint32_t i = 0; i < r->nv; i++) {
        float *t = r->tint + 4 * (size_t)i;
        if (rgba) {
            memcpy(t, rgba + 4 * (size_t)r->src_of[i], sizeof(float) * 4);
            on = on || t[3] > 0.0f;
        } else {
            t[0] = t[1] = t[2] = t[3] = 0.0f;
        }
    }
    r->tint_on = on;
    r->tint_gen++;
    return 0;
}

int render_set_colors(render_t *r, const float *rgb)
{
    if (!r)
        return MT_ERR_INVALID;
    if (r->nsrc == 0)
        return MT_ERR_USAGE;
    for (uint32_t i = 0; i < r->nv; i++) {
        float *t = r->tint + 4 * (size_t)i;
        if (rgb)
            memcpy(t, rgb + 3 * (size_t)r->src_of[i], sizeof(float) * 3);
        else
            t[0] = t[1] = t[2] = 0.0f;
        t[3] = rgb ? 1.0f : 0.0f;
    }
    r->tint_on = rgb != NULL;
    r->tint_gen++;
    return 0;
}

void render_set_plain(render_t *r, bool plain)
{
    if (r)
        r->plain = plain;
}

void render__model_upload(render_t *r, render_slot_t *s)
{
    if (r->nv == 0 || !s->verts.map)
        return;
    uint8_t *base = s->verts.map;
    /* The stale blocks, copied as runs of consecutive blocks. */
    uint32_t nblk = (r->nv + RENDER_STALE_BLOCK - 1) >> RENDER_STALE_SHIFT;
    for (uint32_t w = 0; w < r->stale_words; w++) {
        while (s->stale[w]) {
            uint32_t first = 64 * w + (uint32_t)__builtin_ctzll(s->stale[w]), last = first;
            /* Extend the run through the following set bits, across words. */
            while (last + 1 < nblk && (s->stale[(last + 1) >> 6] >> ((last + 1) & 63u) & 1u))
                last++;
            for (uint32_t b = first; b <= last; b++)
                s->stale[b >> 6] &= ~(1ull << (b & 63u));
            uint32_t lo = first << RENDER_STALE_SHIFT, hi = (last + 1) << RENDER_STALE_SHIFT;
            hi = hi < r->nv ? hi : r->nv;
            size_t at = (size_t)lo * 3 * sizeof(float), bytes = (size_t)(hi - lo) * 3 * sizeof(float);
            memcpy(base + at, (uint8_t *)r->draw_pos + at, bytes);
            memcpy(base + r->verts_normal_offset + at, (uint8_t *)r->draw_nrm + at, bytes);
        }
    }
    if (s->tint_gen != r->tint_gen) {
        memcpy(base + r->verts_tint_offset, r->tint, (size_t)r->nv * 4 * sizeof(float));
        s->tint_gen = r->tint_gen;
    }
}

uint32_t render_frames_in_flight(void) { return RENDER_FRAMES_IN_FLIGHT; }

uint32_t render_slot_vertices(const render_t *r, uint32_t slot, const float **positions, const float **normals,
                              const uint32_t **source)
{
    *positions = *normals = NULL;
    if (source)
        *source = NULL;
    if (!r || slot >= RENDER_FRAMES_IN_FLIGHT || !r->nv || !r->slots[slot].verts.map)
        return 0;
    if (source)
        *source = r->src_of;
    const uint8_t *base = r->slots[slot].verts.map;
    *positions = (const float *)base;
    *normals = (const float *)(base + r->verts_normal_offset);
    return r->nv;
}

void render__model_record(render_t *r, render_slot_t *s)
{
    if (!r->nv || !r->nf)
        return;
    VkBuffer bufs[BIND_COUNT] = {s->verts.buf, s->verts.buf, s->verts.buf,
                                 r->has_uv ? r->static_buf.buf : r->dummy.buf,
                                 r->has_color ? r->static_buf.buf : r->dummy.buf};
    VkDeviceSize offs[BIND_COUNT] = {0, r->verts_normal_offset, r->verts_tint_offset,
                                     r->has_uv ? r->uv_offset : 0, r->has_color ? r->color_offset : 0};
    vkCmdBindVertexBuffers(s->cmd, 0, BIND_COUNT, bufs, offs);
    vkCmdBindIndexBuffer(s->cmd, r->index_buf.buf, 0, VK_INDEX_TYPE_UINT32);
    vkCmdBindDescriptorSets(s->cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, r->pipeline_layout, 0, 1, &s->set, 0, NULL);
    uint32_t tint = r->tint_on ? RENDER_KEY_TINT : 0;
    VkPipeline bound = VK_NULL_HANDLE;
    for (uint32_t i = 0; i < r->draw_count; i++) {
        const render_draw_t *dr = &r->draws[i];
        const render_material_gpu_t *g = r->plain ? &r->plain_mat : &r->mats[dr->material];
        VkPipeline p = r->pipelines[g->key | tint];
        if (!p)
            continue; /* made at load time; absent only after a failed creation */
        if (p != bound) {
            vkCmdBindPipeline(s->cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, p);
            bound = p;
        }
        vkCmdBindDescriptorSets(s->cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, r->pipeline_layout, 1, 1, &g->set, 0, NULL);
        vkCmdPushConstants(s->cmd, r->pipeline_layout, VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0,
                           sizeof g->push, &g->push);
        vkCmdDrawIndexed(s->cmd, dr->count, 1, dr->first, 0, 0);
    }
}
