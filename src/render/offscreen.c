/* Render-target images: MSAA colour, depth, and the headless resolve image with its readback. */
#include "render/render_internal.h"

#include <stdlib.h>

int render__image_create(render_t *r, VkExtent2D extent, VkFormat format,
                         VkSampleCountFlagBits samples, VkImageUsageFlags usage,
                         VkImageAspectFlags aspect, render_image_t *img, const char *what,
                         mt_diag_t *d)
{
    *img = (render_image_t){0};
    VkImageCreateInfo ci = {
        .sType = VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO,
        .imageType = VK_IMAGE_TYPE_2D,
        .format = format,
        .extent = {extent.width, extent.height, 1},
        .mipLevels = 1,
        .arrayLayers = 1,
        .samples = samples,
        .tiling = VK_IMAGE_TILING_OPTIMAL,
        .usage = usage,
        .sharingMode = VK_SHARING_MODE_EXCLUSIVE,
        .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED,
    };
    VkResult res = vkCreateImage(r->device, &ci, NULL, &img->image);
    if (res != VK_SUCCESS) {
        img->image = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateImage", res, "%s %ux%u, %u samples", what,
                               extent.width, extent.height, (unsigned)samples);
    }
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(r->device, img->image, &req);
    /* Transient attachments prefer lazily allocated memory on tilers. */
    VkMemoryPropertyFlags pref = (usage & VK_IMAGE_USAGE_TRANSIENT_ATTACHMENT_BIT)
                                     ? VK_MEMORY_PROPERTY_LAZILY_ALLOCATED_BIT
                                     : 0;
    int type = render__memory_type(r, req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT,
                                   pref);
    if (type < 0)
        type = render__memory_type(r, req.memoryTypeBits, 0, 0);
    if (type < 0) {
        render__image_destroy(r, img);
        return mt_diag_set(d, MT_ERR_UNSUPPORTED, "no memory type for %s on %s", what,
                           r->props.deviceName);
    }
    VkMemoryAllocateInfo ai = {
        .sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO,
        .allocationSize = req.size,
        .memoryTypeIndex = (uint32_t)type,
    };
    res = vkAllocateMemory(r->device, &ai, NULL, &img->mem);
    if (res != VK_SUCCESS) {
        img->mem = VK_NULL_HANDLE;
        render__image_destroy(r, img);
        return render__vk_fail(d, "vkAllocateMemory", res, "%s %ux%u (%llu bytes)", what,
                               extent.width, extent.height, (unsigned long long)req.size);
    }
    res = vkBindImageMemory(r->device, img->image, img->mem, 0);
    if (res != VK_SUCCESS) {
        render__image_destroy(r, img);
        return render__vk_fail(d, "vkBindImageMemory", res, "%s", what);
    }
    VkImageViewCreateInfo vci = {
        .sType = VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO,
        .image = img->image,
        .viewType = VK_IMAGE_VIEW_TYPE_2D,
        .format = format,
        .subresourceRange = {aspect, 0, 1, 0, 1},
    };
    res = vkCreateImageView(r->device, &vci, NULL, &img->view);
    if (res != VK_SUCCESS) {
        img->view = VK_NULL_HANDLE;
        render__image_destroy(r, img);
        return render__vk_fail(d, "vkCreateImageView", res, "%s", what);
    }
    return 0;
}

void render__image_destroy(render_t *r, render_image_t *img)
{
    if (r->device) {
        if (img->view)
            vkDestroyImageView(r->device, img->view, NULL);
        if (img->image)
            vkDestroyImage(r->device, img->image, NULL);
        if (img->mem)
            vkFreeMemory(r->device, img->mem, NULL);
    }
    *img = (render_image_t){0};
}

int render__target_create(render_t *r, VkExtent2D extent, mt_diag_t *d)
{
    render_target_t *t = &r->target;
    int err;
    t->extent = extent;
    if (r->samples > 1) {
        err = render__image_create(r, extent, r->color_format, r->samples,
                                   VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT |
                                       VK_IMAGE_USAGE_TRANSIENT_ATTACHMENT_BIT,
                                   VK_IMAGE_ASPECT_COLOR_BIT, &t->msaa, "MSAA colour image", d);
        if (err)
            return err;
    }
    err = render__image_create(r, extent, r->depth_format, r->samples,
                               VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT |
                                   VK_IMAGE_USAGE_TRANSIENT_ATTACHMENT_BIT,
                               VK_IMAGE_ASPECT_DEPTH_BIT, &t->depth, "depth image", d);
    if (err)
        return err;
    if (!r->headless)
        return 0;

    err = render__image_create(r, extent, r->color_format, VK_SAMPLE_COUNT_1_BIT,
                               VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT |
                                   VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
                               VK_IMAGE_ASPECT_COLOR_BIT, &t->resolve, "offscreen colour image",
                               d);
    if (err)
        return err;
    /* Attachment order matches pipeline.c's render pass. */
    VkImageView views[3];
    uint32_t n = 0;
    if (r->samples > 1) {
        views[n++] = t->msaa.view;
        views[n++] = t->depth.view;
        views[n++] = t->resolve.view;
    } else {
        views[n++] = t->resolve.view;
        views[n++] = t->depth.view;
    }
    VkFramebufferCreateInfo fci = {
        .sType = VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO,
        .renderPass = r->render_pass,
        .attachmentCount = n,
        .pAttachments = views,
        .width = extent.width,
        .height = extent.height,
        .layers = 1,
    };
    VkResult res = vkCreateFramebuffer(r->device, &fci, NULL, &t->framebuffer);
    if (res != VK_SUCCESS) {
        t->framebuffer = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateFramebuffer", res, "offscreen %ux%u", extent.width,
                               extent.height);
    }
    /* Tightly packed rows: the copy chooses the buffer layout, so the row
     * pitch is width*4 (capture.c still reads through an explicit pitch). */
    VkDeviceSize bytes = (VkDeviceSize)extent.width * extent.height * 4;
    err = render__buffer_create(r, bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, true, &t->readback,
                                "readback buffer", d);
    if (err)
        return err;
    t->png_rgb = malloc((size_t)extent.width * extent.height * 3);
    if (!t->png_rgb)
        return mt_diag_set(d, MT_ERR_NOMEM, "PNG scratch for %ux%u", extent.width,
                           extent.height);
    r->have_frame = false;
    return 0;
}

void render__target_destroy(render_t *r)
{
    render_target_t *t = &r->target;
    free(t->png_rgb);
    render__buffer_destroy(r, &t->readback);
    if (r->device && t->framebuffer)
        vkDestroyFramebuffer(r->device, t->framebuffer, NULL);
    render__image_destroy(r, &t->resolve);
    render__image_destroy(r, &t->depth);
    render__image_destroy(r, &t->msaa);
    *t = (render_target_t){0};
}
