/* Windowed path: GLFW surface, swapchain (re)creation, per-image views, framebuffers, semaphores */
#include "render/render_internal.h"

#include <stdlib.h>

#include "core/log.h"

#ifdef MT_HAVE_GLFW

/* vulkan.h is already included, so glfw3.h declares its Vulkan helpers. */
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

int render__window_instance_extensions(const char *const **names, uint32_t *n, mt_diag_t *d)
{
    *names = NULL;
    *n = 0;
    if (!glfwVulkanSupported())
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "GLFW finds no Vulkan loader or was not initialised (hint: call "
                           "glfwInit before render_create, or run headless)");
    const char **ext = glfwGetRequiredInstanceExtensions(n);
    if (!ext || *n == 0)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "GLFW reports no Vulkan surface extensions for this window system "
                           "(hint: run headless)");
    *names = ext;
    return 0;
}

int render__surface_create(render_t *r, mt_diag_t *d)
{
    VkResult res = glfwCreateWindowSurface(r->instance, (GLFWwindow *)r->window, NULL,
                                           &r->sc.surface);
    if (res != VK_SUCCESS) {
        r->sc.surface = VK_NULL_HANDLE;
        return render__vk_fail(d, "glfwCreateWindowSurface", res,
                               "the window (was it created with GLFW_CLIENT_API = GLFW_NO_API?)");
    }
    return 0;
}

void render__surface_destroy(render_t *r)
{
    if (r->instance && r->sc.surface)
        vkDestroySurfaceKHR(r->instance, r->sc.surface, NULL);
    r->sc.surface = VK_NULL_HANDLE;
}

bool render__surface_can_present(render_t *r, VkPhysicalDevice phys, uint32_t qf)
{
    VkBool32 ok = VK_FALSE;
    if (!r->sc.surface)
        return false;
    if (vkGetPhysicalDeviceSurfaceSupportKHR(phys, qf, r->sc.surface, &ok) != VK_SUCCESS)
        return false;
    return ok == VK_TRUE;
}

int render__surface_pick_format(render_t *r, mt_diag_t *d)
{
    uint32_t n = 0;
    VkResult res = vkGetPhysicalDeviceSurfaceFormatsKHR(r->phys, r->sc.surface, &n, NULL);
    if (res != VK_SUCCESS || n == 0)
        return res != VK_SUCCESS
                   ? render__vk_fail(d, "vkGetPhysicalDeviceSurfaceFormatsKHR", res, NULL)
                   : mt_diag_set(d, MT_ERR_UNSUPPORTED, "the window surface offers no formats");
    VkSurfaceFormatKHR *f = calloc(n, sizeof *f);
    if (!f)
        return mt_diag_set(d, MT_ERR_NOMEM, "surface formats");
    res = vkGetPhysicalDeviceSurfaceFormatsKHR(r->phys, r->sc.surface, &n, f);
    if (res < 0) {
        free(f);
        return render__vk_fail(d, "vkGetPhysicalDeviceSurfaceFormatsKHR", res, NULL);
    }
    /* An sRGB format, so that the linear shading output is encoded for the
     * display exactly as in the headless (R8G8B8A8_SRGB) path. */
    int pick = -1;
    for (uint32_t i = 0; i < n && pick < 0; i++)
        if ((f[i].format == VK_FORMAT_B8G8R8A8_SRGB || f[i].format == VK_FORMAT_R8G8B8A8_SRGB) &&
            f[i].colorSpace == VK_COLOR_SPACE_SRGB_NONLINEAR_KHR)
            pick = (int)i;
    if (pick < 0) {
        MT_WARN("render", "the window offers no sRGB format; colours will look too dark "
                          "(using format %d)",
                (int)f[0].format);
        pick = 0;
    }
    r->sc.format = f[pick];
    free(f);

    /* FIFO is always there; without vsync prefer MAILBOX, then IMMEDIATE. */
    r->sc.present_mode = VK_PRESENT_MODE_FIFO_KHR;
    if (r->no_vsync) {
        VkPresentModeKHR modes[8];
        uint32_t nm = 8;
        res = vkGetPhysicalDeviceSurfacePresentModesKHR(r->phys, r->sc.surface, &nm, modes);
        if (res < 0)
            return render__vk_fail(d, "vkGetPhysicalDeviceSurfacePresentModesKHR", res, NULL);
        for (uint32_t i = 0; i < nm; i++)
            if (modes[i] == VK_PRESENT_MODE_MAILBOX_KHR)
                r->sc.present_mode = modes[i];
        for (uint32_t i = 0; i < nm && r->sc.present_mode == VK_PRESENT_MODE_FIFO_KHR; i++)
            if (modes[i] == VK_PRESENT_MODE_IMMEDIATE_KHR)
                r->sc.present_mode = modes[i];
    }
    return 0;
}

/* Per-image resources and the shared attachments; the swapchain itself stays. */
static void images_destroy(render_t *r)
{
    render_swapchain_t *sc = &r->sc;
    for (uint32_t i = 0; i < sc->image_count; i++) {
        if (sc->framebuffers && sc->framebuffers[i])
            vkDestroyFramebuffer(r->device, sc->framebuffers[i], NULL);
        if (sc->views && sc->views[i])
            vkDestroyImageView(r->device, sc->views[i], NULL);
        if (sc->render_done && sc->render_done[i])
            vkDestroySemaphore(r->device, sc->render_done[i], NULL);
    }
    free(sc->framebuffers);
    free(sc->views);
    free(sc->render_done);
    free(sc->images);
    sc->framebuffers = NULL;
    sc->views = NULL;
    sc->render_done = NULL;
    sc->images = NULL;
    sc->image_count = 0;
    render__target_destroy(r);
}

static VkExtent2D choose_extent(render_t *r, const VkSurfaceCapabilitiesKHR *caps)
{
    if (caps->currentExtent.width != UINT32_MAX)
        return caps->currentExtent; /* the surface dictates it (X11, Win32) */
    /* Wayland: the application decides; follow the window's framebuffer. */
    int w = 0, h = 0;
    glfwGetFramebufferSize((GLFWwindow *)r->window, &w, &h);
    if (w <= 0 || h <= 0)
        return (VkExtent2D){0, 0};
    VkExtent2D e = {(uint32_t)w, (uint32_t)h};
    if (e.width < caps->minImageExtent.width)
        e.width = caps->minImageExtent.width;
    if (e.width > caps->maxImageExtent.width)
        e.width = caps->maxImageExtent.width;
    if (e.height < caps->minImageExtent.height)
        e.height = caps->minImageExtent.height;
    if (e.height > caps->maxImageExtent.height)
        e.height = caps->maxImageExtent.height;
    return e;
}

int render__swapchain_build(render_t *r, mt_diag_t *d)
{
    render_swapchain_t *sc = &r->sc;
    /* Recreation is rare (resize): waiting for idle keeps it simple and
     * makes destroying the old per-image objects safe. */
    VkResult res = vkDeviceWaitIdle(r->device);
    if (res != VK_SUCCESS)
        return render__vk_fail(d, "vkDeviceWaitIdle", res, "swapchain rebuild");
    images_destroy(r);

    VkSurfaceCapabilitiesKHR caps;
    res = vkGetPhysicalDeviceSurfaceCapabilitiesKHR(r->phys, sc->surface, &caps);
    if (res != VK_SUCCESS)
        return render__vk_fail(d, "vkGetPhysicalDeviceSurfaceCapabilitiesKHR", res, NULL);
    VkExtent2D extent = choose_extent(r, &caps);
    if (extent.width == 0 || extent.height == 0) {
        /* Minimised: keep the old swapchain (if any) until a real size comes. */
        sc->dirty = true;
        r->target.extent = extent;
        return 0;
    }
    uint32_t count = caps.minImageCount + 1;
    if (caps.maxImageCount && count > caps.maxImageCount)
        count = caps.maxImageCount;
    VkCompositeAlphaFlagBitsKHR alpha = VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR;
    if (!(caps.supportedCompositeAlpha & alpha)) {
        for (uint32_t b = 1; b <= VK_COMPOSITE_ALPHA_INHERIT_BIT_KHR; b <<= 1)
            if (caps.supportedCompositeAlpha & b) {
                alpha = (VkCompositeAlphaFlagBitsKHR)b;
                break;
            }
    }
    VkSwapchainKHR old = sc->swapchain;
    VkSwapchainCreateInfoKHR ci = {
        .sType = VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR,
        .surface = sc->surface,
        .minImageCount = count,
        .imageFormat = sc->format.format,
        .imageColorSpace = sc->format.colorSpace,
        .imageExtent = extent,
        .imageArrayLayers = 1,
        .imageUsage = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT,
        .imageSharingMode = VK_SHARING_MODE_EXCLUSIVE,
        .preTransform = caps.currentTransform,
        .compositeAlpha = alpha,
        .presentMode = sc->present_mode,
        .clipped = VK_TRUE,
        .oldSwapchain = old,
    };
    res = vkCreateSwapchainKHR(r->device, &ci, NULL, &sc->swapchain);
    if (old)
        vkDestroySwapchainKHR(r->device, old, NULL);
    if (res != VK_SUCCESS) {
        sc->swapchain = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateSwapchainKHR", res, "%ux%u, %u images", extent.width,
                               extent.height, count);
    }

    int err = render__target_create(r, extent, d);
    if (err)
        return err;

    uint32_t n = 0;
    res = vkGetSwapchainImagesKHR(r->device, sc->swapchain, &n, NULL);
    if (res != VK_SUCCESS)
        return render__vk_fail(d, "vkGetSwapchainImagesKHR", res, NULL);
    sc->images = calloc(n, sizeof *sc->images);
    sc->views = calloc(n, sizeof *sc->views);
    sc->framebuffers = calloc(n, sizeof *sc->framebuffers);
    sc->render_done = calloc(n, sizeof *sc->render_done);
    if (!sc->images || !sc->views || !sc->framebuffers || !sc->render_done)
        return mt_diag_set(d, MT_ERR_NOMEM, "swapchain with %u images", n);
    sc->image_count = n;
    res = vkGetSwapchainImagesKHR(r->device, sc->swapchain, &n, sc->images);
    if (res != VK_SUCCESS)
        return render__vk_fail(d, "vkGetSwapchainImagesKHR", res, NULL);

    for (uint32_t i = 0; i < n; i++) {
        VkImageViewCreateInfo vci = {
            .sType = VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO,
            .image = sc->images[i],
            .viewType = VK_IMAGE_VIEW_TYPE_2D,
            .format = sc->format.format,
            .subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1},
        };
        res = vkCreateImageView(r->device, &vci, NULL, &sc->views[i]);
        if (res != VK_SUCCESS) {
            sc->views[i] = VK_NULL_HANDLE;
            return render__vk_fail(d, "vkCreateImageView", res, "swapchain image %u", i);
        }
        /* Same attachment order as the render pass (pipeline.c). */
        VkImageView att[3];
        uint32_t na = 0;
        if (r->samples > 1) {
            att[na++] = r->target.msaa.view;
            att[na++] = r->target.depth.view;
            att[na++] = sc->views[i];
        } else {
            att[na++] = sc->views[i];
            att[na++] = r->target.depth.view;
        }
        VkFramebufferCreateInfo fci = {
            .sType = VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO,
            .renderPass = r->render_pass,
            .attachmentCount = na,
            .pAttachments = att,
            .width = extent.width,
            .height = extent.height,
            .layers = 1,
        };
        res = vkCreateFramebuffer(r->device, &fci, NULL, &sc->framebuffers[i]);
        if (res != VK_SUCCESS) {
            sc->framebuffers[i] = VK_NULL_HANDLE;
            return render__vk_fail(d, "vkCreateFramebuffer", res, "swapchain image %u", i);
        }
        /* Per image, not per frame: presentation has no fence, so a
         * semaphore is known to be free again only when its image comes
         * back from vkAcquireNextImageKHR. */
        VkSemaphoreCreateInfo sci = {.sType = VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO};
        res = vkCreateSemaphore(r->device, &sci, NULL, &sc->render_done[i]);
        if (res != VK_SUCCESS) {
            sc->render_done[i] = VK_NULL_HANDLE;
            return render__vk_fail(d, "vkCreateSemaphore", res, "swapchain image %u", i);
        }
    }
    sc->dirty = false;
    MT_INFO("render", "swapchain %ux%u, %u images, present mode %d", extent.width, extent.height,
            n, (int)sc->present_mode);
    return 0;
}

void render__swapchain_destroy(render_t *r)
{
    if (!r->device)
        return;
    images_destroy(r);
    if (r->sc.swapchain)
        vkDestroySwapchainKHR(r->device, r->sc.swapchain, NULL);
    r->sc.swapchain = VK_NULL_HANDLE;
}

#else /* !MT_HAVE_GLFW */

int render__window_instance_extensions(const char *const **names, uint32_t *n, mt_diag_t *d)
{
    *names = NULL;
    *n = 0;
    return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                       "this build has no window support (GLFW was not found when it was "
                       "configured); run headless or install libglfw3-dev and rebuild");
}

int render__surface_create(render_t *r, mt_diag_t *d)
{
    return mt_diag_set(d, MT_ERR_UNSUPPORTED, "this build has no window support");
}

void render__surface_destroy(render_t *r) {}

bool render__surface_can_present(render_t *r, VkPhysicalDevice phys, uint32_t qf)
{
    return false;
}

int render__surface_pick_format(render_t *r, mt_diag_t *d)
{
    return mt_diag_set(d, MT_ERR_UNSUPPORTED, "this build has no window support");
}

int render__swapchain_build(render_t *r, mt_diag_t *d)
{
    return mt_diag_set(d, MT_ERR_UNSUPPORTED, "this build has no window support");
}

void render__swapchain_destroy(render_t *r) {}

#endif
