/* The 2D overlay: alpha-blended triangles in pixels over the mesh, with an R8 coverage atlas (its cached layer: overlay_layer.c). */
#include "render/render_internal.h"

#include <stdlib.h>
#include <string.h>

#include "core/log.h"

/* Push constant of shaders/overlay.vert. */
typedef struct overlay_push {
    float size[2]; /* target size in pixels */
} overlay_push_t;

/* ---- coverage images -------------------------------------------------------- */

/* Copies `w`×`h` bytes (rows top to bottom, tightly packed) into the R8 image
 * `img` through a staging buffer, leaves it SHADER_READ_ONLY_OPTIMAL and
 * waits (load time only). */
typedef struct image_copy {
    VkImage image;
    uint32_t w, h;
} image_copy_t;

static void record_image_copy(VkCommandBuffer cmd, VkBuffer staging, void *user)
{
    const image_copy_t *c = user;
    VkImageMemoryBarrier bar = {
        .sType = VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER,
        .srcAccessMask = 0,
        .dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT,
        .oldLayout = VK_IMAGE_LAYOUT_UNDEFINED,
        .newLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
        .srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
        .dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
        .image = c->image,
        .subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1},
    };
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0,
                         0, NULL, 0, NULL, 1, &bar);
    VkBufferImageCopy region = {
        .bufferOffset = 0,
        .bufferRowLength = 0, /* tightly packed: w bytes per row */
        .imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1},
        .imageExtent = {c->w, c->h, 1},
    };
    vkCmdCopyBufferToImage(cmd, staging, c->image, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
    /* Later submissions on this queue (the frames) sample it in the fragment
     * shader: the barrier's second scope covers them. */
    bar.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    bar.dstAccessMask = VK_ACCESS_SHADER_READ_BIT;
    bar.oldLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
    bar.newLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT, 0, 0, NULL, 0, NULL, 1, &bar);
}

/* Copies `w`×`h` bytes (rows top to bottom, tightly packed) into the R8 image
 * `img` through a staging buffer, leaves it SHADER_READ_ONLY_OPTIMAL and
 * waits (load time only). */
static int image_upload(render_t *r, render_image_t *img, const uint8_t *data, uint32_t w,
                        uint32_t h, mt_diag_t *d)
{
    image_copy_t c = {img->image, w, h};
    return render__staged_upload(r, data, (VkDeviceSize)w * h, "atlas upload", record_image_copy, &c, d);
}

/* An R8_UNORM image the shader samples, filled from `data`. R8_UNORM with
 * SAMPLED_IMAGE and linear filtering is mandatory in Vulkan, so there is no
 * format query. */
static int coverage_image_create(render_t *r, const uint8_t *data, uint32_t w, uint32_t h,
                                 render_image_t *img, const char *what, mt_diag_t *d)
{
    int err = render__image_create(r, (VkExtent2D){w, h}, VK_FORMAT_R8_UNORM,
                                   VK_SAMPLE_COUNT_1_BIT,
                                   VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT,
                                   VK_IMAGE_ASPECT_COLOR_BIT, img, what, d);
    if (!err)
        err = image_upload(r, img, data, w, h, d);
    if (err)
        render__image_destroy(r, img);
    return err;
}

static void bind_coverage(render_t *r, VkImageView view)
{
    VkDescriptorImageInfo ii = {
        .sampler = r->overlay.sampler,
        .imageView = view,
        .imageLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
    };
    VkWriteDescriptorSet w = {
        .sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET,
        .dstSet = r->overlay.set,
        .dstBinding = 0,
        .descriptorCount = 1,
        .descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
        .pImageInfo = &ii,
    };
    vkUpdateDescriptorSets(r->device, 1, &w, 0, NULL);
}

/* ---- pipeline ------------------------------------------------------------------ */

static int layouts_create(render_t *r, mt_diag_t *d)
{
    render_overlay_t *o = &r->overlay;
    VkDescriptorSetLayoutBinding b = {
        .binding = 0,
        .descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
        .descriptorCount = 1,
        .stageFlags = VK_SHADER_STAGE_FRAGMENT_BIT,
    };
    VkDescriptorSetLayoutCreateInfo lci = {
        .sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO,
        .bindingCount = 1,
        .pBindings = &b,
    };
    VkResult res = vkCreateDescriptorSetLayout(r->device, &lci, NULL, &o->set_layout);
    if (res != VK_SUCCESS) {
        o->set_layout = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateDescriptorSetLayout", res, "overlay atlas");
    }
    /* One set for all slots: it changes only in render_set_overlay_atlas,
     * after the device is idle. */
    VkDescriptorPoolSize ps = {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1};
    VkDescriptorPoolCreateInfo pci = {
        .sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO,
        .maxSets = 1,
        .poolSizeCount = 1,
        .pPoolSizes = &ps,
    };
    res = vkCreateDescriptorPool(r->device, &pci, NULL, &o->desc_pool);
    if (res != VK_SUCCESS) {
        o->desc_pool = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateDescriptorPool", res, "overlay atlas");
    }
    VkDescriptorSetAllocateInfo dai = {
        .sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO,
        .descriptorPool = o->desc_pool,
        .descriptorSetCount = 1,
        .pSetLayouts = &o->set_layout,
    };
    res = vkAllocateDescriptorSets(r->device, &dai, &o->set);
    if (res != VK_SUCCESS) {
        o->set = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkAllocateDescriptorSets", res, "overlay atlas");
    }
    VkPushConstantRange pcr = {VK_SHADER_STAGE_VERTEX_BIT, 0, sizeof(overlay_push_t)};
    VkPipelineLayoutCreateInfo plci = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO,
        .setLayoutCount = 1,
        .pSetLayouts = &o->set_layout,
        .pushConstantRangeCount = 1,
        .pPushConstantRanges = &pcr,
    };
    res = vkCreatePipelineLayout(r->device, &plci, NULL, &o->layout);
    if (res != VK_SUCCESS) {
        o->layout = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreatePipelineLayout", res, "overlay");
    }
    return 0;
}

int render__overlay_pipeline(render_t *r, VkRenderPass pass, VkSampleCountFlagBits samples, const char *label,
                             VkPipeline *out, mt_diag_t *d)
{
    /* One interleaved stream, exactly render_overlay_vertex_t. */
    VkVertexInputBindingDescription bind = {0, sizeof(render_overlay_vertex_t),
                                            VK_VERTEX_INPUT_RATE_VERTEX};
    VkVertexInputAttributeDescription attr[3] = {
        {0, 0, VK_FORMAT_R32G32_SFLOAT, offsetof(render_overlay_vertex_t, x)},
        {1, 0, VK_FORMAT_R32G32_SFLOAT, offsetof(render_overlay_vertex_t, u)},
        {2, 0, VK_FORMAT_R8G8B8A8_UNORM, offsetof(render_overlay_vertex_t, rgba)},
    };
    VkPipelineVertexInputStateCreateInfo vi = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO,
        .vertexBindingDescriptionCount = 1,
        .pVertexBindingDescriptions = &bind,
        .vertexAttributeDescriptionCount = 3,
        .pVertexAttributeDescriptions = attr,
    };
    /* Drawn over everything: depth neither tested nor written; blended. */
    render_pipeline_desc_t pd = {
        .label = label,
        .vert = mt_shader_overlay_vert, .vert_size = mt_shader_overlay_vert_size, .vert_name = "overlay.vert",
        .frag = mt_shader_overlay_frag, .frag_size = mt_shader_overlay_frag_size, .frag_name = "overlay.frag",
        .vertex_input = &vi,
        .blend = true,
        .layout = r->overlay.layout,
        .pass = pass,
        .samples = samples,
    };
    return render__graphics_pipeline(r, &pd, out, d);
}

/* ---- lifetime ---------------------------------------------------------------- */

int render__overlay_create(render_t *r, mt_diag_t *d)
{
    render_overlay_t *o = &r->overlay;
    /* The whole CPU array up front: render_set_overlay never allocates. */
    o->verts = malloc(RENDER_OVERLAY_MAX_VERTICES * sizeof *o->verts);
    if (!o->verts)
        return mt_diag_set(d, MT_ERR_NOMEM, "overlay vertices (%u)", RENDER_OVERLAY_MAX_VERTICES);
    int err = layouts_create(r, d);
    if (!err)
        err = render__overlay_pipeline(r, VK_NULL_HANDLE, 0, "overlay", &o->pipeline, d);
    if (err)
        return err;

    VkSamplerCreateInfo sci = {
        .sType = VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO,
        .magFilter = VK_FILTER_LINEAR,
        .minFilter = VK_FILTER_LINEAR,
        .mipmapMode = VK_SAMPLER_MIPMAP_MODE_NEAREST,
        .addressModeU = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE,
        .addressModeV = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE,
        .addressModeW = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE,
        .maxLod = 0.0f,
    };
    VkResult res = vkCreateSampler(r->device, &sci, NULL, &o->sampler);
    if (res != VK_SUCCESS) {
        o->sampler = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateSampler", res, "overlay atlas");
    }
    static const uint8_t white = 255;
    err = coverage_image_create(r, &white, 1, 1, &o->white, "overlay white texel", d);
    if (err)
        return err;
    bind_coverage(r, o->white.view);

    for (uint32_t i = 0; i < RENDER_FRAMES_IN_FLIGHT; i++) {
        render_slot_t *s = &r->slots[i];
        err = render__buffer_create(r,
                                    (VkDeviceSize)RENDER_OVERLAY_MAX_VERTICES *
                                        sizeof(render_overlay_vertex_t),
                                    VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, true, &s->overlay,
                                    "overlay vertex buffer", d);
        if (err)
            return err;
        s->overlay_gen = o->gen;
        s->overlay_count = 0;
    }
    return render__layer_create(r, d);
}

void render__overlay_destroy(render_t *r)
{
    render_overlay_t *o = &r->overlay;
    render__layer_destroy(r);
    for (uint32_t i = 0; i < RENDER_FRAMES_IN_FLIGHT; i++) {
        render__buffer_destroy(r, &r->slots[i].overlay);
        r->slots[i].overlay_count = 0;
    }
    render__image_destroy(r, &o->atlas);
    render__image_destroy(r, &o->white);
    if (r->device) {
        if (o->sampler)
            vkDestroySampler(r->device, o->sampler, NULL);
        if (o->pipeline)
            vkDestroyPipeline(r->device, o->pipeline, NULL);
        if (o->layout)
            vkDestroyPipelineLayout(r->device, o->layout, NULL);
        if (o->desc_pool) /* frees the set too */
            vkDestroyDescriptorPool(r->device, o->desc_pool, NULL);
        if (o->set_layout)
            vkDestroyDescriptorSetLayout(r->device, o->set_layout, NULL);
    }
    free(o->verts);
    *o = (render_overlay_t){0};
}

/* ---- public API ---------------------------------------------------------------- */

int render_set_overlay_atlas(render_t *r, const uint8_t *alpha, uint32_t width, uint32_t height,
                             mt_diag_t *d)
{
    if (!r)
        return mt_diag_set(d, MT_ERR_INVALID, "render_set_overlay_atlas: r is NULL");
    if (!alpha || width == 0 || height == 0)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "render_set_overlay_atlas: %s (expected width*height bytes, "
                           "width and height >= 1)",
                           !alpha ? "alpha is NULL" : "the size is 0");
    uint32_t max = r->props.limits.maxImageDimension2D;
    if (width > max || height > max)
        return mt_diag_set(d, MT_ERR_LIMIT,
                           "render_set_overlay_atlas: %ux%u exceeds maxImageDimension2D %u of %s",
                           width, height, max, r->props.deviceName);

    /* Build the new image first, so a failure leaves the old atlas in use. */
    render_image_t img;
    int err = coverage_image_create(r, alpha, width, height, &img, "overlay atlas", d);
    if (err)
        return err;
    /* Frames in flight may sample the old atlas through the one set. */
    VkResult res = vkDeviceWaitIdle(r->device);
    if (res != VK_SUCCESS) {
        render__image_destroy(r, &img);
        return render__vk_fail(d, "vkDeviceWaitIdle", res, "render_set_overlay_atlas");
    }
    render__image_destroy(r, &r->overlay.atlas);
    r->overlay.atlas = img;
    bind_coverage(r, img.view);
    return 0;
}

int render_set_overlay(render_t *r, const render_overlay_vertex_t *v, uint32_t count)
{
    return render_set_overlay_split(r, v, count, count);
}

int render_set_overlay_split(render_t *r, const render_overlay_vertex_t *v, uint32_t count, uint32_t layer_first)
{
    if (!r)
        return MT_ERR_INVALID;
    int err = 0;
    if (layer_first > count || layer_first % 3 != 0) {
        MT_ERROR("render", "render_set_overlay_split: layer_first %u is not a triangle boundary within %u vertices; "
                           "the overlay is cleared", layer_first, count);
        err = MT_ERR_INVALID;
    } else if (count > RENDER_OVERLAY_MAX_VERTICES) {
        MT_ERROR("render", "render_set_overlay: %u vertices exceed RENDER_OVERLAY_MAX_VERTICES "
                           "(%u); the overlay is cleared",
                 count, RENDER_OVERLAY_MAX_VERTICES);
        err = MT_ERR_LIMIT;
    } else if (count % 3 != 0 || (count && !v)) {
        MT_ERROR("render", "render_set_overlay: %s (count %u); the overlay is cleared",
                 count % 3 ? "count is not a multiple of 3 (triangles)" : "v is NULL", count);
        err = MT_ERR_INVALID;
    }
    /* A rejected overlay draws nothing rather than a stale one. */
    render_overlay_t *o = &r->overlay;
    o->count = err ? 0 : layer_first;
    if (o->count)
        memcpy(o->verts, v, (size_t)o->count * sizeof *v);
    o->layer_count = err ? 0 : count - layer_first;
    if (o->layer_count)
        memcpy(o->layer_verts, v + layer_first, (size_t)o->layer_count * sizeof *v);
    o->gen++;
    return err;
}

/* ---- per frame ------------------------------------------------------------------- */

void render__overlay_record(render_t *r, render_slot_t *s)
{
    const render_overlay_t *o = &r->overlay;
    if (s->overlay_gen != o->gen) {
        if (o->count)
            memcpy(s->overlay.map, o->verts, (size_t)o->count * sizeof *o->verts);
        s->overlay_count = o->count;
        s->overlay_gen = o->gen;
    }
    if (s->overlay_count == 0)
        return;
    VkCommandBuffer cmd = s->cmd;
    overlay_push_t pc = {{(float)r->target.extent.width, (float)r->target.extent.height}};
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, o->pipeline);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, o->layout, 0, 1, &o->set, 0,
                            NULL);
    vkCmdPushConstants(cmd, o->layout, VK_SHADER_STAGE_VERTEX_BIT, 0, sizeof pc, &pc);
    VkDeviceSize off = 0;
    vkCmdBindVertexBuffers(cmd, 0, 1, &s->overlay.buf, &off);
    vkCmdDraw(cmd, s->overlay_count, 1, 0, 0);
}
