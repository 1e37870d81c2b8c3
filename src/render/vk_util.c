/* VkResult names and the one place where a failed Vulkan call becomes a diagnostic. */
#include "render/render_internal.h"

#include <stdarg.h>
#include <stdio.h>

#include "core/log.h"

const char *render__vk_result_string(VkResult res)
{
    switch (res) {
#define R(x) case x: return #x;
        R(VK_SUCCESS)
        R(VK_NOT_READY)
        R(VK_TIMEOUT)
        R(VK_EVENT_SET)
        R(VK_EVENT_RESET)
        R(VK_INCOMPLETE)
        R(VK_ERROR_OUT_OF_HOST_MEMORY)
        R(VK_ERROR_OUT_OF_DEVICE_MEMORY)
        R(VK_ERROR_INITIALIZATION_FAILED)
        R(VK_ERROR_DEVICE_LOST)
        R(VK_ERROR_MEMORY_MAP_FAILED)
        R(VK_ERROR_LAYER_NOT_PRESENT)
        R(VK_ERROR_EXTENSION_NOT_PRESENT)
        R(VK_ERROR_FEATURE_NOT_PRESENT)
        R(VK_ERROR_INCOMPATIBLE_DRIVER)
        R(VK_ERROR_TOO_MANY_OBJECTS)
        R(VK_ERROR_FORMAT_NOT_SUPPORTED)
        R(VK_ERROR_FRAGMENTED_POOL)
        R(VK_ERROR_UNKNOWN)
        R(VK_ERROR_OUT_OF_POOL_MEMORY)
        R(VK_ERROR_INVALID_EXTERNAL_HANDLE)
        R(VK_ERROR_FRAGMENTATION)
        R(VK_ERROR_INVALID_OPAQUE_CAPTURE_ADDRESS)
        R(VK_ERROR_SURFACE_LOST_KHR)
        R(VK_ERROR_NATIVE_WINDOW_IN_USE_KHR)
        R(VK_SUBOPTIMAL_KHR)
        R(VK_ERROR_OUT_OF_DATE_KHR)
        R(VK_ERROR_INCOMPATIBLE_DISPLAY_KHR)
        R(VK_ERROR_VALIDATION_FAILED_EXT)
#undef R
    default:
        break;
    }
    return "VK_RESULT_UNKNOWN";
}

int render__vk_fail(mt_diag_t *d, const char *call, VkResult res, const char *fmt, ...)
{
    char ctx[256] = "";
    if (fmt) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(ctx, sizeof ctx, fmt, ap);
        va_end(ap);
    }
    const char *hint = "";
    if (res == VK_ERROR_OUT_OF_DEVICE_MEMORY || res == VK_ERROR_OUT_OF_HOST_MEMORY)
        hint = " (hint: try a smaller --size or fewer MSAA samples)";
    else if (res == VK_ERROR_DEVICE_LOST)
        hint = " (hint: the GPU driver reset; restart the program)";
    else if (res == VK_ERROR_INCOMPATIBLE_DRIVER)
        hint = " (hint: no Vulkan 1.1 driver; install mesa-vulkan-drivers for lavapipe)";
    MT_ERROR("render", "%s failed: %s (%d)%s%s%s", call, render__vk_result_string(res), (int)res,
             ctx[0] ? " for " : "", ctx, hint);
    return mt_diag_set(d, MT_ERR_VULKAN, "%s failed: %s (%d)%s%s%s", call,
                       render__vk_result_string(res), (int)res, ctx[0] ? " for " : "", ctx, hint);
}
