/* The overlay's cached layer: rarely changing triangles baked into a premultiplied float image, composited with one quad per frame. */
#include "render/render_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/log.h"

/* Push constant of shaders/overlay_layer.vert. */
typedef struct layer_push {
    float box[4];  /* x0, y0, x1, y1 pixels */
    float size[2]; /* target */
    float pad[2];
} layer_push_t;

/* Push constant of shaders/overlay.vert (as overlay.c). */
typedef struct bake_push {
    float size[2];
} bake_push_t;

#define LAYER_FORMAT VK_FORMAT_R16G16B16A16_SFLOAT

/* The bake pass: clears the layer's box and draws the triangles into it; the
 * image is then sampled by the frame's fragment shader. Its contents outside
 * the box never matter (initial layout UNDEFINED). */
static int layer_pass_create(render_t *r, mt_diag_t *d)
{
    VkAttachmentDescription att = {
        .format = LAYER_FORMAT,
        .samples = VK_SAMPLE_COUNT_1_BIT,
        .loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR,
        .storeOp = VK_ATTACHMENT_STORE_OP_STORE,
        .stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE,
        .stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE,
        .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED,
        .finalLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
    };
    VkAttachmentReference ref = {0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkSubpassDescription sub = {.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS, .colorAttachmentCount = 1,
                                .pColorAttachments = &ref};
    VkSubpassDependency deps[2] = {
        /* The frames before sampled the layer (in their fragment shaders):
         * the bake writes it only after them (a WAR execution dependency). */
        {.srcSubpass = VK_SUBPASS_EXTERNAL,
         .dstSubpass = 0,
         .srcStageMask = VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT,
         .dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
         .srcAccessMask = 0,
         .dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_COLOR_ATTACHMENT_READ_BIT},
        /* The frame's composite reads what the bake wrote. */
        {.srcSubpass = 0,
         .dstSubpass = VK_SUBPASS_EXTERNAL,
         .srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
         .dstStageMask = VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT,
         .srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT,
         .dstAccessMask = VK_ACCESS_SHADER_READ_BIT},
    };
    VkRenderPassCreateInfo ci = {.sType = VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO, .attachmentCount = 1,
                                 .pAttachments = &att, .subpassCount = 1, .pSubpasses = &sub,
                                 .dependencyCount = 2, .pDependencies = deps};
    VkResult res = vkCreateRenderPass(r->device, &ci, NULL, &r->overlay.layer_pass);
    if (res != VK_SUCCESS) {
        r->overlay.layer_pass = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateRenderPass", res, "overlay layer");
    }
    return 0;
}

static int layer_descriptors_create(render_t *r, mt_diag_t *d)
{
    render_overlay_t *o = &r->overlay;
    VkDescriptorSetLayoutBinding b = {.binding = 0, .descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                                      .descriptorCount = 1, .stageFlags = VK_SHADER_STAGE_FRAGMENT_BIT};
    VkDescriptorSetLayoutCreateInfo lci = {.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO,
                                           .bindingCount = 1, .pBindings = &b};
    VkResult res = vkCreateDescriptorSetLayout(r->device, &lci, NULL, &o->layer_set_layout);
    if (res != VK_SUCCESS) {
        o->layer_set_layout = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateDescriptorSetLayout", res, "overlay layer");
    }
    VkDescriptorPoolSize ps = {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1};
    VkDescriptorPoolCreateInfo pci = {.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO, .maxSets = 1,
                                      .poolSizeCount = 1, .pPoolSizes = &ps};
    res = vkCreateDescriptorPool(r->device, &pci, NULL, &o->layer_pool);
    if (res != VK_SUCCESS) {
        o->layer_pool = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateDescriptorPool", res, "overlay layer");
    }
    VkDescriptorSetAllocateInfo dai = {.sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO,
                                       .descriptorPool = o->layer_pool, .descriptorSetCount = 1,
                                       .pSetLayouts = &o->layer_set_layout};
    if ((res = vkAllocateDescriptorSets(r->device, &dai, &o->layer_set)) != VK_SUCCESS) {
        o->layer_set = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkAllocateDescriptorSets", res, "overlay layer");
    }
    VkPushConstantRange pcr = {VK_SHADER_STAGE_VERTEX_BIT, 0, sizeof(layer_push_t)};
    VkPipelineLayoutCreateInfo plci = {.sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO,
                                       .setLayoutCount = 1, .pSetLayouts = &o->layer_set_layout,
                                       .pushConstantRangeCount = 1, .pPushConstantRanges = &pcr};
    if ((res = vkCreatePipelineLayout(r->device, &plci, NULL, &o->composite_layout)) != VK_SUCCESS) {
        o->composite_layout = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreatePipelineLayout", res, "overlay layer");
    }
    return 0;
}

static int layer_pipelines_create(render_t *r, mt_diag_t *d)
{
    render_overlay_t *o = &r->overlay;
    /* Baking: the overlay's own shaders and blending, into the float layer.
     * Straight-alpha "over" from transparent black accumulates
     * premultiplied colour (rgb·a + dst·(1−a)) and the coverage
     * (a + dst·(1−a)), in linear light as the overlay itself blends. */
    int err = render__overlay_pipeline(r, o->layer_pass, VK_SAMPLE_COUNT_1_BIT, "overlay layer bake",
                                       &o->bake_pipeline, d);
    if (err)
        return err;
    VkPipelineVertexInputStateCreateInfo none = {.sType = VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO};
    render_pipeline_desc_t comp = {
        .label = "overlay layer",
        .vert = mt_shader_overlay_layer_vert, .vert_size = mt_shader_overlay_layer_vert_size,
        .vert_name = "overlay_layer.vert",
        .frag = mt_shader_overlay_layer_frag, .frag_size = mt_shader_overlay_layer_frag_size,
        .frag_name = "overlay_layer.frag",
        .vertex_input = &none,
        .blend = true,
        .premultiplied = true,
        .layout = o->composite_layout,
    };
    return render__graphics_pipeline(r, &comp, &o->composite_pipeline, d);
}

int render__layer_create(render_t *r, mt_diag_t *d)
{
    render_overlay_t *o = &r->overlay;
    o->layer_verts = malloc(RENDER_OVERLAY_MAX_VERTICES * sizeof *o->layer_verts);
    o->baked_verts = malloc(RENDER_OVERLAY_MAX_VERTICES * sizeof *o->baked_verts);
    if (!o->layer_verts || !o->baked_verts)
        return mt_diag_set(d, MT_ERR_NOMEM, "overlay layer vertices");
    int err = layer_pass_create(r, d);
    if (!err)
        err = layer_descriptors_create(r, d);
    if (!err)
        err = layer_pipelines_create(r, d);
    for (uint32_t i = 0; !err && i < RENDER_FRAMES_IN_FLIGHT; i++)
        err = render__buffer_create(r, (VkDeviceSize)RENDER_OVERLAY_MAX_VERTICES * sizeof(render_overlay_vertex_t),
                                    VK_BUFFER_USAGE_VERTEX_BUFFER_BIT, true, &r->slots[i].layer_vbuf,
                                    "overlay layer vertex buffer", d);
    return err;
}

static void layer_image_destroy(render_t *r)
{
    render_overlay_t *o = &r->overlay;
    if (r->device && o->layer_fb)
        vkDestroyFramebuffer(r->device, o->layer_fb, NULL);
    o->layer_fb = VK_NULL_HANDLE;
    render__image_destroy(r, &o->layer);
    o->layer_extent = (VkExtent2D){0, 0};
    o->baked = false;
}

void render__layer_destroy(render_t *r)
{
    render_overlay_t *o = &r->overlay;
    layer_image_destroy(r);
    for (uint32_t i = 0; i < RENDER_FRAMES_IN_FLIGHT; i++)
        render__buffer_destroy(r, &r->slots[i].layer_vbuf);
    if (r->device) {
        if (o->composite_pipeline)
            vkDestroyPipeline(r->device, o->composite_pipeline, NULL);
        if (o->bake_pipeline)
            vkDestroyPipeline(r->device, o->bake_pipeline, NULL);
        if (o->composite_layout)
            vkDestroyPipelineLayout(r->device, o->composite_layout, NULL);
        if (o->layer_pool) /* frees the set too */
            vkDestroyDescriptorPool(r->device, o->layer_pool, NULL);
        if (o->layer_set_layout)
            vkDestroyDescriptorSetLayout(r->device, o->layer_set_layout, NULL);
        if (o->layer_pass)
            vkDestroyRenderPass(r->device, o->layer_pass, NULL);
    }
    free(o->layer_verts);
    free(o->baked_verts);
    o->layer_verts = o->baked_verts = NULL;
    o->composite_pipeline = o->bake_pipeline = VK_NULL_HANDLE;
    o->composite_layout = VK_NULL_HANDLE;
    o->layer_pool = VK_NULL_HANDLE;
    o->layer_set = VK_NULL_HANDLE;
    o->layer_set_layout = VK_NULL_HANDLE;
    o->layer_pass = VK_NULL_HANDLE;
    o->layer_count = o->baked_count = 0;
}

/* The layer image at the target's size (made again after a resize; the
 * frames in flight may still sample the old one, so the device is idle first). */
static int layer_image_fit(render_t *r, mt_diag_t *d)
{
    render_overlay_t *o = &r->overlay;
    VkExtent2D e = r->target.extent;
    if (o->layer.image && o->layer_extent.width == e.width && o->layer_extent.height == e.height)
        return 0;
    if (o->layer.image) {
        VkResult res = vkDeviceWaitIdle(r->device);
        if (res != VK_SUCCESS)
            return render__vk_fail(d, "vkDeviceWaitIdle", res, "overlay layer resize");
    }
    layer_image_destroy(r);
    int err = render__image_create(r, e, LAYER_FORMAT, VK_SAMPLE_COUNT_1_BIT,
                                   VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT,
                                   VK_IMAGE_ASPECT_COLOR_BIT, &o->layer, "overlay layer", d);
    if (err)
        return err;
    VkFramebufferCreateInfo fci = {.sType = VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO, .renderPass = o->layer_pass,
                                   .attachmentCount = 1, .pAttachments = &o->layer.view, .width = e.width,
                                   .height = e.height, .layers = 1};
    VkResult res = vkCreateFramebuffer(r->device, &fci, NULL, &o->layer_fb);
    if (res != VK_SUCCESS) {
        o->layer_fb = VK_NULL_HANDLE;
        layer_image_destroy(r);
        return render__vk_fail(d, "vkCreateFramebuffer", res, "overlay layer %ux%u", e.width, e.height);
    }
    VkDescriptorImageInfo ii = {.sampler = o->sampler, .imageView = o->layer.view,
                                .imageLayout = VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
    VkWriteDescriptorSet w = {.sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET, .dstSet = o->layer_set,
                              .descriptorCount = 1, .descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
                              .pImageInfo = &ii};
    vkUpdateDescriptorSets(r->device, 1, &w, 0, NULL);
    o->layer_extent = e;
    return 0;
}

/* The whole pixels the layer's triangles touch, clamped to the target. */
static void layer_box(render_t *r)
{
    render_overlay_t *o = &r->overlay;
    float x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (uint32_t i = 0; i < o->layer_count; i++) {
        const render_overlay_vertex_t *v = &o->layer_verts[i];
        x0 = fminf(x0, v->x), y0 = fminf(y0, v->y), x1 = fmaxf(x1, v->x), y1 = fmaxf(y1, v->y);
    }
    int32_t w = (int32_t)r->target.extent.width, h = (int32_t)r->target.extent.height;
    int32_t b[4] = {(int32_t)floorf(fmaxf(x0, 0.0f)), (int32_t)floorf(fmaxf(y0, 0.0f)),
                    (int32_t)ceilf(fminf(x1, (float)w)), (int32_t)ceilf(fminf(y1, (float)h))};
    if (!(x0 <= x1) || b[2] <= b[0] || b[3] <= b[1])
        b[0] = b[1] = b[2] = b[3] = 0;
    memcpy(o->layer_box, b, sizeof b);
}

int render__layer_prepare(render_t *r, render_slot_t *s)
{
    render_overlay_t *o = &r->overlay;
    if (!o->layer_count)
        return 0;
    if (o->baked && o->baked_count == o->layer_count && o->layer_extent.width == r->target.extent.width &&
        o->layer_extent.height == r->target.extent.height &&
        !memcmp(o->baked_verts, o->layer_verts, (size_t)o->layer_count * sizeof *o->layer_verts))
        return 0; /* as baked: the common case, nothing to do */
    mt_diag_t d = {{0}};
    int err = layer_image_fit(r, &d);
    if (err) {
        MT_ERROR("render", "%s", d.msg);
        return err;
    }
    layer_box(r);
    const int32_t *b = o->layer_box;
    memcpy(s->layer_vbuf.map, o->layer_verts, (size_t)o->layer_count * sizeof *o->layer_verts);
    memcpy(o->baked_verts, o->layer_verts, (size_t)o->layer_count * sizeof *o->layer_verts);
    o->baked_count = o->layer_count;
    o->baked = true;
    if (b[2] <= b[0])
        return 0; /* nothing on the target: the composite is skipped */
    VkClearValue clear = {{{0.0f, 0.0f, 0.0f, 0.0f}}};
    VkRect2D area = {{b[0], b[1]}, {(uint32_t)(b[2] - b[0]), (uint32_t)(b[3] - b[1])}};
    VkRenderPassBeginInfo rp = {.sType = VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO, .renderPass = o->layer_pass,
                                .framebuffer = o->layer_fb, .renderArea = area, .clearValueCount = 1,
                                .pClearValues = &clear};
    VkCommandBuffer cmd = s->cmd;
    vkCmdBeginRenderPass(cmd, &rp, VK_SUBPASS_CONTENTS_INLINE);
    VkViewport vp = {0.0f, 0.0f, (float)r->target.extent.width, (float)r->target.extent.height, 0.0f, 1.0f};
    vkCmdSetViewport(cmd, 0, 1, &vp);
    vkCmdSetScissor(cmd, 0, 1, &area);
    bake_push_t pc = {{(float)r->target.extent.width, (float)r->target.extent.height}};
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, o->bake_pipeline);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, o->layout, 0, 1, &o->set, 0, NULL);
    vkCmdPushConstants(cmd, o->layout, VK_SHADER_STAGE_VERTEX_BIT, 0, sizeof pc, &pc);
    VkDeviceSize off = 0;
    vkCmdBindVertexBuffers(cmd, 0, 1, &s->layer_vbuf.buf, &off);
    vkCmdDraw(cmd, o->layer_count, 1, 0, 0);
    vkCmdEndRenderPass(cmd);
    return 0;
}

void render__layer_record(render_t *r, render_slot_t *s)
{
    const render_overlay_t *o = &r->overlay;
    const int32_t *b = o->layer_box;
    if (!o->layer_count || !o->baked || b[2] <= b[0] || o->layer_extent.width != r->target.extent.width ||
        o->layer_extent.height != r->target.extent.height)
        return;
    layer_push_t pc = {{(float)b[0], (float)b[1], (float)b[2], (float)b[3]},
                       {(float)r->target.extent.width, (float)r->target.extent.height},
                       {0.0f, 0.0f}};
    VkCommandBuffer cmd = s->cmd;
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, o->composite_pipeline);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, o->composite_layout, 0, 1, &o->layer_set, 0,
                            NULL);
    vkCmdPushConstants(cmd, o->composite_layout, VK_SHADER_STAGE_VERTEX_BIT, 0, sizeof pc, &pc);
    vkCmdDraw(cmd, 6, 1, 0, 0);
}
