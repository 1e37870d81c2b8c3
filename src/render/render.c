/* Renderer lifetime and the per-frame record/submit/present path (the mesh itself: model.c). */
#include "render/render_internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/log.h"

static bool env_true(const char *name)
{
    const char *v = getenv(name);
    return v && (strcmp(v, "1") == 0 || strcmp(v, "true") == 0 || strcmp(v, "yes") == 0 ||
                 strcmp(v, "on") == 0);
}

static int check_size(const render_t *r, uint32_t w, uint32_t h, mt_diag_t *d)
{
    uint32_t mw = r->props.limits.maxFramebufferWidth, mh = r->props.limits.maxFramebufferHeight;
    if (w == 0 || h == 0 || w > mw || h > mh)
        return mt_diag_set(d, MT_ERR_RANGE, "target size %ux%u is outside 1x1..%ux%u of %s", w, h,
                           mw, mh, r->props.deviceName);
    return 0;
}

int render_create(const render_desc_t *desc, render_t **out, mt_diag_t *d)
{
    static const render_desc_t defaults = {0};
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "render_create: out is NULL");
    *out = NULL;
    if (!desc)
        desc = &defaults;
    if (!desc->headless && !desc->window)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "render_desc_t.window is NULL but headless is false: pass a "
                           "GLFWwindow* or set headless");

    render_t *r = calloc(1, sizeof *r);
    if (!r)
        return mt_diag_set(d, MT_ERR_NOMEM, "render_t");

    /* All defaults are resolved here. */
    r->headless = desc->headless;
    r->window = desc->headless ? NULL : desc->window;
    r->no_vsync = desc->no_vsync;
    r->width = desc->width ? desc->width : RENDER_DEFAULT_WIDTH;
    r->height = desc->height ? desc->height : RENDER_DEFAULT_HEIGHT;
    uint32_t s = desc->samples;
    const char *env_s = getenv("MORPHTABLE_SAMPLES");
    if (!s && env_s && *env_s)
        s = (uint32_t)strtoul(env_s, NULL, 10);
    /* Unasked, a CPU device gets no MSAA (resolved once the device is known):
     * 4x costs lavapipe about 60 ms of CPU per 1280x800 frame (bench frame). */
    r->samples_auto = s == 0;
    if (!s)
        s = RENDER_DEFAULT_SAMPLES;
    r->samples_wanted = 1;
    while (r->samples_wanted * 2 <= s && r->samples_wanted < 64)
        r->samples_wanted *= 2; /* largest power of two <= s */
    r->validation = desc->enable_validation || env_true("MORPHTABLE_VALIDATION");
    const char *pref = desc->device, *origin = "render_desc_t.device";
    if (!pref) {
        pref = getenv("MORPHTABLE_DEVICE");
        origin = "MORPHTABLE_DEVICE";
    }

    int err = render__context_create(r, pref, origin, d);
    if (!err)
        err = render__choose_formats(r, d);
    if (!err && r->headless)
        err = check_size(r, r->width, r->height, d);
    if (!err)
        err = render__pipeline_create(r, d);
    if (!err)
        err = render__slots_create(r, d);
    if (!err)
        err = render__overlay_create(r, d);
    if (!err)
        err = render__white_create(r, d);
    if (!err && r->headless) {
        err = render__target_create(r, (VkExtent2D){r->width, r->height}, d);
        if (!err)
            err = render__capture_create(r, d);
    } else if (!err) {
        err = render__swapchain_build(r, d);
    }
    if (err) {
        render_destroy(&r);
        return err;
    }
    *out = r;
    return 0;
}

void render_destroy(render_t **p)
{
    if (!p || !*p)
        return;
    render_t *r = *p;
    if (r->device) {
        VkResult res = vkDeviceWaitIdle(r->device);
        if (res != VK_SUCCESS)
            MT_WARN("render", "vkDeviceWaitIdle in render_destroy: %s",
                    render__vk_result_string(res));
    }
    /* Reverse order of render_create. */
    render__model_release(r);
    render__capture_destroy(r);
    if (r->headless)
        render__target_destroy(r);
    else
        render__swapchain_destroy(r);
    render__textures_destroy(r, &r->white, 1);
    render__overlay_destroy(r);
    render__slots_destroy(r);
    render__pipeline_destroy(r);
    render__context_destroy(r);
    free(r);
    *p = NULL;
}

/* ---- frame --------------------------------------------------------------------- */

static float srgb_to_linear(float c)
{
    c = c < 0.0f ? 0.0f : (c > 1.0f ? 1.0f : c);
    return c <= 0.04045f ? c / 12.92f : powf((c + 0.055f) / 1.055f, 2.4f);
}

static void fill_ubo(render_ubo_t *u, const render_view_t *v)
{
    mat4_t mvp = m4_mul(v->proj, m4_mul(v->view, v->model));
    memcpy(u->mvp, mvp.m, sizeof u->mvp);
    memcpy(u->model, v->model.m, sizeof u->model);

    /* Normal matrix = inverse transpose of the model's 3×3 = cof(A)/det(A);
     * the columns of cof(A) are a1×a2, a2×a0, a0×a1. The shader normalises,
     * so only the sign of det matters (a mirroring model flips normals). */
    const float *m = v->model.m;
    vec3_t a0 = v3(m[0], m[1], m[2]), a1 = v3(m[4], m[5], m[6]), a2 = v3(m[8], m[9], m[10]);
    vec3_t c0 = v3_cross(a1, a2), c1 = v3_cross(a2, a0), c2 = v3_cross(a0, a1);
    float sgn = v3_dot(a0, c0) < 0.0f ? -1.0f : 1.0f;
    const vec3_t cols[3] = {c0, c1, c2};
    memset(u->normal, 0, sizeof u->normal);
    for (int c = 0; c < 3; c++) {
        u->normal[c * 4 + 0] = sgn * cols[c].x;
        u->normal[c * 4 + 1] = sgn * cols[c].y;
        u->normal[c * 4 + 2] = sgn * cols[c].z;
    }
    u->normal[15] = 1.0f;

    vec3_t l = v->light_dir;
    if (v3_len(l) < 1e-12f)
        l = v3(0.3f, 1.0f, 0.5f);
    l = v3_norm(l);
    u->light_dir[0] = l.x, u->light_dir[1] = l.y, u->light_dir[2] = l.z, u->light_dir[3] = 0.0f;

    /* Eye = −Rᵀt for a rigid view matrix [R|t]. */
    const float *w = v->view.m;
    for (int k = 0; k < 3; k++)
        u->eye_pos[k] = -(w[k * 4 + 0] * w[12] + w[k * 4 + 1] * w[13] + w[k * 4 + 2] * w[14]);
    u->eye_pos[3] = 1.0f;
}

static int record(render_t *r, render_slot_t *s, VkFramebuffer fb, const render_view_t *v)
{
    VkCommandBuffer cmd = s->cmd;
    VkResult res = vkResetCommandBuffer(cmd, 0);
    if (res != VK_SUCCESS)
        return render__vk_fail(NULL, "vkResetCommandBuffer", res, "frame");
    VkCommandBufferBeginInfo bi = {
        .sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO,
        .flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT,
    };
    res = vkBeginCommandBuffer(cmd, &bi);
    if (res != VK_SUCCESS)
        return render__vk_fail(NULL, "vkBeginCommandBuffer", res, "frame");

    /* The overlay's cached layer, baked (outside the frame's render pass)
     * only when its triangles changed. */
    render__layer_prepare(r, s);
    /* Indexed by attachment (pipeline.c): colour first, depth second. */
    VkClearValue clear[3];
    memset(clear, 0, sizeof clear);
    clear[0].color.float32[0] = srgb_to_linear(v->clear_rgb[0]);
    clear[0].color.float32[1] = srgb_to_linear(v->clear_rgb[1]);
    clear[0].color.float32[2] = srgb_to_linear(v->clear_rgb[2]);
    clear[0].color.float32[3] = 1.0f;
    clear[1].depthStencil.depth = 1.0f;
    VkExtent2D e = r->target.extent;
    VkRenderPassBeginInfo rp = {
        .sType = VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO,
        .renderPass = r->render_pass,
        .framebuffer = fb,
        .renderArea = {{0, 0}, e},
        .clearValueCount = r->samples > 1 ? 3 : 2,
        .pClearValues = clear,
    };
    vkCmdBeginRenderPass(cmd, &rp, VK_SUBPASS_CONTENTS_INLINE);
    VkViewport vp = {0.0f, 0.0f, (float)e.width, (float)e.height, 0.0f, 1.0f};
    VkRect2D sc = {{0, 0}, e};
    vkCmdSetViewport(cmd, 0, 1, &vp);
    vkCmdSetScissor(cmd, 0, 1, &sc);
    render__model_record(r, s);
    /* The overlay (handle circles, widget, UI) after the mesh, in the same
     * render pass and sample count, depth test off, alpha blended. */
    render__overlay_record(r, s);
    render__layer_record(r, s);
    vkCmdEndRenderPass(cmd);
    res = vkEndCommandBuffer(cmd);
    if (res != VK_SUCCESS)
        return render__vk_fail(NULL, "vkEndCommandBuffer", res, "frame");
    return 0;
}

/* Fault injection for the kiosk's recovery tests: MORPHTABLE_FAULT_DEVICE_LOST=N
 * makes frame N (counted from this renderer's creation) fail as a lost device
 * would; the variable is then removed, so a renderer made again runs on. */
static bool fault_device_lost(const render_t *r)
{
    const char *e = getenv("MORPHTABLE_FAULT_DEVICE_LOST");
    if (!e || !*e || r->frame_count != strtoull(e, NULL, 10))
        return false;
    unsetenv("MORPHTABLE_FAULT_DEVICE_LOST");
    MT_ERROR("render", "simulated device loss (MORPHTABLE_FAULT_DEVICE_LOST)");
    return true;
}

int render_frame(render_t *r, const render_view_t *view)
{
    if (!r || !view)
        return MT_ERR_INVALID;
    if (fault_device_lost(r))
        return MT_ERR_VULKAN;
    if (r->headless && !r->target.framebuffer)
        return MT_ERR_USAGE; /* a failed render_resize left no target */
    render_slot_t *s = &r->slots[r->slot_index];
    VkResult res = vkWaitForFences(r->device, 1, &s->fence, VK_TRUE, RENDER_FENCE_TIMEOUT_NS);
    if (res != VK_SUCCESS)
        return render__vk_fail(NULL, "vkWaitForFences", res, "frame slot %u (GPU hung?)",
                               r->slot_index);

    VkFramebuffer fb = r->target.framebuffer;
    uint32_t image = 0;
    bool rebuild_after = false;
    if (!r->headless) {
        if (r->sc.dirty || !r->sc.swapchain) {
            mt_diag_t diag = {{0}};
            int err = render__swapchain_build(r, &diag);
            if (err) {
                MT_ERROR("render", "swapchain: %s", diag.msg);
                return err;
            }
        }
        if (r->target.extent.width == 0 || r->target.extent.height == 0)
            return 0; /* minimised: nothing to draw into */
        res = vkAcquireNextImageKHR(r->device, r->sc.swapchain, RENDER_FENCE_TIMEOUT_NS,
                                    s->acquire, VK_NULL_HANDLE, &image);
        if (res == VK_ERROR_OUT_OF_DATE_KHR) {
            MT_DEBUG("render", "swapchain out of date at acquire: skipping a frame");
            r->sc.dirty = true; /* rebuilt at the next frame */
            return 0;
        }
        if (res == VK_TIMEOUT || res == VK_NOT_READY)
            return 0;
        if (res == VK_SUBOPTIMAL_KHR)
            rebuild_after = true; /* the image is usable; rebuild after presenting */
        else if (res != VK_SUCCESS)
            return render__vk_fail(NULL, "vkAcquireNextImageKHR", res, NULL);
        fb = r->sc.framebuffers[image];
    }

    /* Reset only once we know we will submit, or the next wait would hang. */
    res = vkResetFences(r->device, 1, &s->fence);
    if (res != VK_SUCCESS)
        return render__vk_fail(NULL, "vkResetFences", res, "frame");
    /* The fence wait above guarantees the GPU no longer reads this slot. */
    render__model_upload(r, s);
    fill_ubo(s->ubo.map, view);
    int err = record(r, s, fb, view);
    if (err)
        return err;

    VkPipelineStageFlags wait_stage = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    VkSubmitInfo si = {
        .sType = VK_STRUCTURE_TYPE_SUBMIT_INFO,
        .waitSemaphoreCount = r->headless ? 0 : 1,
        .pWaitSemaphores = &s->acquire,
        .pWaitDstStageMask = &wait_stage,
        .commandBufferCount = 1,
        .pCommandBuffers = &s->cmd,
        .signalSemaphoreCount = r->headless ? 0 : 1,
        .pSignalSemaphores = r->headless ? NULL : &r->sc.render_done[image],
    };
    res = vkQueueSubmit(r->queue, 1, &si, s->fence);
    if (res != VK_SUCCESS)
        return render__vk_fail(NULL, "vkQueueSubmit", res, "frame");

    if (!r->headless) {
        VkPresentInfoKHR pi = {
            .sType = VK_STRUCTURE_TYPE_PRESENT_INFO_KHR,
            .waitSemaphoreCount = 1,
            .pWaitSemaphores = &r->sc.render_done[image],
            .swapchainCount = 1,
            .pSwapchains = &r->sc.swapchain,
            .pImageIndices = &image,
        };
        res = vkQueuePresentKHR(r->queue, &pi);
        if (res == VK_ERROR_OUT_OF_DATE_KHR || res == VK_SUBOPTIMAL_KHR) {
            MT_DEBUG("render", "present: %s, rebuilding the swapchain",
                     render__vk_result_string(res));
            rebuild_after = true;
        }
        else if (res != VK_SUCCESS)
            return render__vk_fail(NULL, "vkQueuePresentKHR", res, NULL);
        if (rebuild_after)
            r->sc.dirty = true;
    } else {
        r->have_frame = true;
    }
    r->slot_index = (r->slot_index + 1) % RENDER_FRAMES_IN_FLIGHT;
    r->frame_count++;
    return 0;
}

int render_resize(render_t *r, uint32_t width, uint32_t height)
{
    if (!r)
        return MT_ERR_INVALID;
    if (!r->headless) {
        /* The swapchain follows the window; 0×0 pauses until it is restored. */
        r->width = width;
        r->height = height;
        r->sc.dirty = true;
        return 0;
    }
    mt_diag_t diag = {{0}};
    int err = check_size(r, width, height, &diag);
    if (err) {
        MT_ERROR("render", "render_resize: %s", diag.msg);
        return err;
    }
    if (width == r->target.extent.width && height == r->target.extent.height)
        return 0;
    VkResult res = vkDeviceWaitIdle(r->device);
    if (res != VK_SUCCESS) {
        render__vk_fail(NULL, "vkDeviceWaitIdle", res, "render_resize");
        return MT_ERR_VULKAN;
    }
    render__target_destroy(r);
    r->width = width;
    r->height = height;
    err = render__target_create(r, (VkExtent2D){width, height}, &diag);
    if (err) {
        MT_ERROR("render", "render_resize: %s", diag.msg);
        render__target_destroy(r);
    }
    return err;
}

/* ---- queries ------------------------------------------------------------------- */

void render_size(const render_t *r, uint32_t *width, uint32_t *height)
{
    if (width)
        *width = r ? r->target.extent.width : 0;
    if (height)
        *height = r ? r->target.extent.height : 0;
}

uint32_t render_samples(const render_t *r) { return r ? (uint32_t)r->samples : 0; }

const char *render_device_name(const render_t *r) { return r ? r->props.deviceName : ""; }

bool render_device_is_cpu(const render_t *r)
{
    return r && r->props.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
}

bool render_validation_enabled(const render_t *r) { return r && r->validation; }

uint32_t render_validation_message_count(const render_t *r)
{
    return r ? r->validation_messages : 0;
}

uint64_t render_frame_count(const render_t *r) { return r ? r->frame_count : 0; }
