/* Buffers: memory types, create/destroy, staging upload, per-frame slots and the mesh buffers. */
#include "render/render_internal.h"

#include <string.h>

#include "core/log.h"

int render__memory_type(const render_t *r, uint32_t type_bits, VkMemoryPropertyFlags required,
                        VkMemoryPropertyFlags preferred)
{
    const VkPhysicalDeviceMemoryProperties *mp = &r->mem_props;
    for (int pass = 0; pass < 2; pass++) {
        VkMemoryPropertyFlags want = pass == 0 ? (required | preferred) : required;
        for (uint32_t i = 0; i < mp->memoryTypeCount; i++)
            if ((type_bits & (1u << i)) && (mp->memoryTypes[i].propertyFlags & want) == want)
                return (int)i;
    }
    return -1;
}

int render__buffer_create(render_t *r, VkDeviceSize size, VkBufferUsageFlags usage,
                          bool host_visible, render_buffer_t *b, const char *what, mt_diag_t *d)
{
    *b = (render_buffer_t){0};
    VkBufferCreateInfo ci = {
        .sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO,
        .size = size,
        .usage = usage,
        .sharingMode = VK_SHARING_MODE_EXCLUSIVE,
    };
    VkResult res = vkCreateBuffer(r->device, &ci, NULL, &b->buf);
    if (res != VK_SUCCESS) {
        b->buf = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateBuffer", res, "%s (%llu bytes)", what,
                               (unsigned long long)size);
    }
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(r->device, b->buf, &req);
    /* Host-visible buffers are written every frame: coherent so no flush is
     * needed, device-local when the device offers such a heap (ReBAR, UMA). */
    VkMemoryPropertyFlags need = host_visible ? (VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT |
                                                 VK_MEMORY_PROPERTY_HOST_COHERENT_BIT)
                                              : VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
    VkMemoryPropertyFlags pref = host_visible ? VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT : 0;
    int type = render__memory_type(r, req.memoryTypeBits, need, pref);
    if (type < 0) {
        render__buffer_destroy(r, b);
        return mt_diag_set(d, MT_ERR_UNSUPPORTED, "no %s memory type for %s on %s",
                           host_visible ? "host-visible coherent" : "device-local", what,
                           r->props.deviceName);
    }
    VkMemoryAllocateInfo ai = {
        .sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO,
        .allocationSize = req.size,
        .memoryTypeIndex = (uint32_t)type,
    };
    res = vkAllocateMemory(r->device, &ai, NULL, &b->mem);
    if (res != VK_SUCCESS) {
        b->mem = VK_NULL_HANDLE;
        render__buffer_destroy(r, b);
        return render__vk_fail(d, "vkAllocateMemory", res, "%s (%llu bytes)", what,
                               (unsigned long long)req.size);
    }
    res = vkBindBufferMemory(r->device, b->buf, b->mem, 0);
    if (res != VK_SUCCESS) {
        render__buffer_destroy(r, b);
        return render__vk_fail(d, "vkBindBufferMemory", res, "%s", what);
    }
    if (host_visible) {
        res = vkMapMemory(r->device, b->mem, 0, VK_WHOLE_SIZE, 0, &b->map);
        if (res != VK_SUCCESS) {
            b->map = NULL;
            render__buffer_destroy(r, b);
            return render__vk_fail(d, "vkMapMemory", res, "%s", what);
        }
    }
    b->size = size;
    return 0;
}

void render__buffer_destroy(render_t *r, render_buffer_t *b)
{
    if (r->device) {
        if (b->map)
            vkUnmapMemory(r->device, b->mem);
        if (b->buf)
            vkDestroyBuffer(r->device, b->buf, NULL);
        if (b->mem)
            vkFreeMemory(r->device, b->mem, NULL);
    }
    *b = (render_buffer_t){0};
}

int render__staged_upload(render_t *r, const void *data, VkDeviceSize size, const char *label,
                          void (*record)(VkCommandBuffer cmd, VkBuffer staging, void *user), void *user,
                          mt_diag_t *d)
{
    render_buffer_t staging;
    int err = render__buffer_create(r, size, VK_BUFFER_USAGE_TRANSFER_SRC_BIT, true, &staging,
                                    "staging buffer", d);
    if (err)
        return err;
    memcpy(staging.map, data, (size_t)size);

    VkCommandBuffer cmd = VK_NULL_HANDLE;
    VkFence fence = VK_NULL_HANDLE;
    VkCommandBufferAllocateInfo ai = {
        .sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO,
        .commandPool = r->cmd_pool,
        .level = VK_COMMAND_BUFFER_LEVEL_PRIMARY,
        .commandBufferCount = 1,
    };
    VkResult res = vkAllocateCommandBuffers(r->device, &ai, &cmd);
    if (res != VK_SUCCESS) {
        cmd = VK_NULL_HANDLE;
        err = render__vk_fail(d, "vkAllocateCommandBuffers", res, "%s", label);
        goto out;
    }
    VkFenceCreateInfo fci = {.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    res = vkCreateFence(r->device, &fci, NULL, &fence);
    if (res != VK_SUCCESS) {
        fence = VK_NULL_HANDLE;
        err = render__vk_fail(d, "vkCreateFence", res, "%s", label);
        goto out;
    }
    VkCommandBufferBeginInfo bi = {
        .sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO,
        .flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT,
    };
    res = vkBeginCommandBuffer(cmd, &bi);
    if (res != VK_SUCCESS) {
        err = render__vk_fail(d, "vkBeginCommandBuffer", res, "%s", label);
        goto out;
    }
    record(cmd, staging.buf, user);
    res = vkEndCommandBuffer(cmd);
    if (res != VK_SUCCESS) {
        err = render__vk_fail(d, "vkEndCommandBuffer", res, "%s", label);
        goto out;
    }
    VkSubmitInfo si = {
        .sType = VK_STRUCTURE_TYPE_SUBMIT_INFO,
        .commandBufferCount = 1,
        .pCommandBuffers = &cmd,
    };
    res = vkQueueSubmit(r->queue, 1, &si, fence);
    if (res != VK_SUCCESS) {
        err = render__vk_fail(d, "vkQueueSubmit", res, "%s", label);
        goto out;
    }
    res = vkWaitForFences(r->device, 1, &fence, VK_TRUE, RENDER_FENCE_TIMEOUT_NS);
    if (res != VK_SUCCESS) {
        err = render__vk_fail(d, "vkWaitForFences", res, "%s", label);
        /* The copy may still run: wait before freeing what it reads. */
        vkDeviceWaitIdle(r->device);
    }
out:
    if (fence)
        vkDestroyFence(r->device, fence, NULL);
    if (cmd)
        vkFreeCommandBuffers(r->device, r->cmd_pool, 1, &cmd);
    render__buffer_destroy(r, &staging);
    return err;
}

typedef struct buffer_copy {
    VkBuffer dst;
    VkDeviceSize size;
} buffer_copy_t;

static void record_buffer_copy(VkCommandBuffer cmd, VkBuffer staging, void *user)
{
    const buffer_copy_t *c = user;
    VkBufferCopy region = {.size = c->size};
    vkCmdCopyBuffer(cmd, staging, c->dst, 1, &region);
    /* Make the copy visible to vertex input of later submissions. */
    VkBufferMemoryBarrier bar = {
        .sType = VK_STRUCTURE_TYPE_BUFFER_MEMORY_BARRIER,
        .srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT,
        .dstAccessMask = VK_ACCESS_INDEX_READ_BIT | VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT,
        .srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
        .dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED,
        .buffer = c->dst,
        .size = VK_WHOLE_SIZE,
    };
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_VERTEX_INPUT_BIT,
                         0, 0, NULL, 1, &bar, 0, NULL);
}

int render__buffer_upload(render_t *r, render_buffer_t *dst, const void *data, VkDeviceSize size,
                          mt_diag_t *d)
{
    buffer_copy_t c = {dst->buf, size};
    return render__staged_upload(r, data, size, "upload", record_buffer_copy, &c, d);
}

/* ---- per-frame slots ---------------------------------------------------------- */

int render__slots_create(render_t *r, mt_diag_t *d)
{
    VkCommandBuffer cmds[RENDER_FRAMES_IN_FLIGHT];
    VkCommandBufferAllocateInfo ai = {
        .sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO,
        .commandPool = r->cmd_pool,
        .level = VK_COMMAND_BUFFER_LEVEL_PRIMARY,
        .commandBufferCount = RENDER_FRAMES_IN_FLIGHT,
    };
    VkResult res = vkAllocateCommandBuffers(r->device, &ai, cmds);
    if (res != VK_SUCCESS)
        return render__vk_fail(d, "vkAllocateCommandBuffers", res, "frame slots");
    for (uint32_t i = 0; i < RENDER_FRAMES_IN_FLIGHT; i++)
        r->slots[i].cmd = cmds[i];

    VkDescriptorSetLayout layouts[RENDER_FRAMES_IN_FLIGHT];
    for (uint32_t i = 0; i < RENDER_FRAMES_IN_FLIGHT; i++)
        layouts[i] = r->set_layout;
    VkDescriptorSet sets[RENDER_FRAMES_IN_FLIGHT];
    VkDescriptorSetAllocateInfo dai = {
        .sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO,
        .descriptorPool = r->desc_pool,
        .descriptorSetCount = RENDER_FRAMES_IN_FLIGHT,
        .pSetLayouts = layouts,
    };
    res = vkAllocateDescriptorSets(r->device, &dai, sets);
    if (res != VK_SUCCESS)
        return render__vk_fail(d, "vkAllocateDescriptorSets", res, "frame slots");

    for (uint32_t i = 0; i < RENDER_FRAMES_IN_FLIGHT; i++) {
        render_slot_t *s = &r->slots[i];
        s->set = sets[i];
        /* Signalled at creation so the first wait on each slot returns at once. */
        VkFenceCreateInfo fci = {
            .sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO,
            .flags = VK_FENCE_CREATE_SIGNALED_BIT,
        };
        res = vkCreateFence(r->device, &fci, NULL, &s->fence);
        if (res != VK_SUCCESS) {
            s->fence = VK_NULL_HANDLE;
            return render__vk_fail(d, "vkCreateFence", res, "frame slot %u", i);
        }
        if (!r->headless) {
            VkSemaphoreCreateInfo sci = {.sType = VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
            res = vkCreateSemaphore(r->device, &sci, NULL, &s->acquire);
            if (res != VK_SUCCESS) {
                s->acquire = VK_NULL_HANDLE;
                return render__vk_fail(d, "vkCreateSemaphore", res, "frame slot %u", i);
            }
        }
        int err = render__buffer_create(r, sizeof(render_ubo_t),
                                        VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT, true, &s->ubo,
                                        "uniform buffer", d);
        if (err)
            return err;
        VkDescriptorBufferInfo dbi = {.buffer = s->ubo.buf, .range = sizeof(render_ubo_t)};
        VkWriteDescriptorSet w = {
            .sType = VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET,
            .dstSet = s->set,
            .dstBinding = 0,
            .descriptorCount = 1,
            .descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,
            .pBufferInfo = &dbi,
        };
        vkUpdateDescriptorSets(r->device, 1, &w, 0, NULL);
    }
    return 0;
}

void render__slots_destroy(render_t *r)
{
    if (!r->device)
        return;
    for (uint32_t i = 0; i < RENDER_FRAMES_IN_FLIGHT; i++) {
        render_slot_t *s = &r->slots[i];
        render__buffer_destroy(r, &s->verts);
        render__buffer_destroy(r, &s->ubo);
        if (s->acquire)
            vkDestroySemaphore(r->device, s->acquire, NULL);
        if (s->fence)
            vkDestroyFence(r->device, s->fence, NULL);
        if (s->cmd)
            vkFreeCommandBuffers(r->device, r->cmd_pool, 1, &s->cmd);
        /* Descriptor sets go back with their pool (pipeline.c). */
        *s = (render_slot_t){0};
    }
}
