/* Headless capture: resolved image -> host-visible buffer -> RGBA or an atomically written PNG. */
#include "render/render_internal.h"

#include "core/atomic_file.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "stb_image_write.h"

int render__capture_create(render_t *r, mt_diag_t *d)
{
    VkCommandBufferAllocateInfo ai = {
        .sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO,
        .commandPool = r->cmd_pool,
        .level = VK_COMMAND_BUFFER_LEVEL_PRIMARY,
        .commandBufferCount = 1,
    };
    VkResult res = vkAllocateCommandBuffers(r->device, &ai, &r->capture_cmd);
    if (res != VK_SUCCESS) {
        r->capture_cmd = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkAllocateCommandBuffers", res, "capture");
    }
    VkFenceCreateInfo fci = {.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    res = vkCreateFence(r->device, &fci, NULL, &r->capture_fence);
    if (res != VK_SUCCESS) {
        r->capture_fence = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateFence", res, "capture");
    }
    return 0;
}

void render__capture_destroy(render_t *r)
{
    if (!r->device)
        return;
    if (r->capture_fence)
        vkDestroyFence(r->device, r->capture_fence, NULL);
    if (r->capture_cmd)
        vkFreeCommandBuffers(r->device, r->cmd_pool, 1, &r->capture_cmd);
    r->capture_fence = VK_NULL_HANDLE;
    r->capture_cmd = VK_NULL_HANDLE;
}

/* Copies the last frame into the readback buffer and waits for it. Submitted
 * after the frame on the same queue; the render pass' outgoing dependency
 * (COLOR_ATTACHMENT_OUTPUT -> TRANSFER) orders the copy after the resolve. */
static int readback(render_t *r, mt_diag_t *d)
{
    if (!r->headless)
        return mt_diag_set(d, MT_ERR_USAGE, "frame capture works on a headless renderer only "
                                            "(render_desc_t.headless)");
    if (!r->have_frame)
        return mt_diag_set(d, MT_ERR_USAGE, "nothing to capture: call render_frame first");
    render_target_t *t = &r->target;
    VkCommandBuffer cmd = r->capture_cmd;
    VkResult res = vkResetCommandBuffer(cmd, 0);
    if (res != VK_SUCCESS)
        return render__vk_fail(d, "vkResetCommandBuffer", res, "capture");
    VkCommandBufferBeginInfo bi = {
        .sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO,
        .flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT,
    };
    res = vkBeginCommandBuffer(cmd, &bi);
    if (res != VK_SUCCESS)
        return render__vk_fail(d, "vkBeginCommandBuffer", res, "capture");
    VkBufferImageCopy region = {
        .bufferOffset = 0,
        .bufferRowLength = t->extent.width, /* in texels; the pitch below */
        .bufferImageHeight = t->extent.height,
        .imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1},
        .imageExtent = {t->extent.width, t->extent.height, 1},
    };
    vkCmdCopyImageToBuffer(cmd, t->resolve.image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                           t->readback.buf, 1, &region);
    VkBufferMemoryBarrier bar = {
        .sType = VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER,
        .srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT,
        .dstAccessMask = VK_ACCESS_HOST_READ_BIT,
        .srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
        .dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
        .buffer = t->readback.buf,
        .size = VK_WHOLE_SIZE,
    };
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 0,
                         NULL, 1, &bar, 0, NULL);
    res = vkEndCommandBuffer(cmd);
    if (res != VK_SUCCESS)
        return render__vk_fail(d, "vkEndCommandBuffer", res, "capture");
    VkSubmitInfo si = {
        .sType = VK_STRUCTURE_TYPE_SUBMIT_INFO,
        .commandBufferCount = 1,
        .pCommandBuffers = &cmd,
    };
    res = vkQueueSubmit(r->queue, 1, &si, r->capture_fence);
    if (res != VK_SUCCESS)
        return render__vk_fail(d, "vkQueueSubmit", res, "capture");
    res = vkWaitForFences(r->device, 1, &r->capture_fence, VK_TRUE, RENDER_FENCE_TIMEOUT_NS);
    if (res != VK_SUCCESS)
        return render__vk_fail(d, "vkWaitForFences", res, "capture");
    res = vkResetFences(r->device, 1, &r->capture_fence);
    if (res != VK_SUCCESS)
        return render__vk_fail(d, "vkResetFences", res, "capture");
    return 0;
}

/* Converts the readback buffer (rows `pitch` bytes apart, RGBA or BGRA) to
 * `comps` (3 or 4) bytes per pixel with alpha forced opaque. */
static void convert(const render_t *r, uint8_t *dst, size_t dst_stride, int comps)
{
    const render_target_t *t = &r->target;
    const size_t pitch = (size_t)t->extent.width * 4;
    const uint8_t *src = t->readback.map;
    const int ri = r->color_bgra ? 2 : 0, bi = r->color_bgra ? 0 : 2;
    for (uint32_t y = 0; y < t->extent.height; y++) {
        const uint8_t *s = src + y * pitch;
        uint8_t *o = dst + y * dst_stride;
        for (uint32_t x = 0; x < t->extent.width; x++, s += 4, o += comps) {
            o[0] = s[ri];
            o[1] = s[1];
            o[2] = s[bi];
            if (comps == 4)
                o[3] = 255;
        }
    }
}

int render_capture_rgba(render_t *r, uint8_t *rgba, size_t stride, mt_diag_t *d)
{
    if (!r || !rgba)
        return mt_diag_set(d, MT_ERR_INVALID, "render_capture_rgba: NULL %s", r ? "rgba" : "r");
    if (stride == 0)
        stride = (size_t)r->target.extent.width * 4;
    if (r->headless && stride < (size_t)r->target.extent.width * 4)
        return mt_diag_set(d, MT_ERR_INVALID, "render_capture_rgba: stride %zu < width*4 = %u",
                           stride, r->target.extent.width * 4);
    int err = readback(r, d);
    if (err)
        return err;
    convert(r, rgba, stride, 4);
    return 0;
}

typedef struct png_sink {
    FILE *f;
    int failed;
} png_sink_t;

static void png_write(void *ctx, void *data, int size)
{
    png_sink_t *s = ctx;
    if (!s->failed && fwrite(data, 1, (size_t)size, s->f) != (size_t)size)
        s->failed = errno ? errno : EIO;
}

int render_capture_png(render_t *r, const char *path, mt_diag_t *d)
{
    if (!r || !path || !*path)
        return mt_diag_set(d, MT_ERR_INVALID, "render_capture_png: %s",
                           r ? "empty path" : "NULL renderer");
    int err = readback(r, d);
    if (err)
        return err;
    const render_target_t *t = &r->target;
    convert(r, t->png_rgb, (size_t)t->extent.width * 3, 3);

    /* All or nothing (core/atomic_file): a reader never sees a half-written PNG. */
    atomic_file_t af;
    if (atomic_file_open(&af, path, d))
        return MT_ERR_IO; /* render.h: any file failure is MT_ERR_IO (d has the reason) */
    png_sink_t sink = {af.f, 0};
    errno = 0;
    int ok = stbi_write_png_to_func(png_write, &sink, (int)t->extent.width, (int)t->extent.height,
                                    3, t->png_rgb, (int)t->extent.width * 3);
    if (!ok || sink.failed) {
        atomic_file_abort(&af);
        return mt_diag_set(d, MT_ERR_IO, "%s: writing the PNG failed: %s", path,
                           sink.failed ? strerror(sink.failed) : "encoder error");
    }
    if (atomic_file_commit(&af, d))
        return MT_ERR_IO;
    return 0;
}
