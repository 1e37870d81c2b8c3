/* Vulkan instance, validation messenger, physical-device choice, logical device and queue. */
#include "render/render_internal.h"

#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/log.h"

#define VALIDATION_LAYER "VK_LAYER_KHRONOS_validation"
#define MAX_DEVICES 16
#define MAX_EXTENSIONS 16

/* ---- validation messenger ---------------------------------------------- */

static VKAPI_ATTR VkBool32 VKAPI_CALL debug_callback(
    VkDebugUtilsMessageSeverityFlagBitsEXT severity, VkDebugUtilsMessageTypeFlagsEXT types,
    const VkDebugUtilsMessengerCallbackDataEXT *data, void *user)
{
    render_t *r = user;
    /* Loader chatter (GENERAL) is logged but not counted: the test contract is
     * "zero validation messages", and the loader warns about ICDs for
     * hardware that is not there. */
    bool counted = (types & (VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                             VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT)) != 0;
    if (counted && r)
        r->validation_messages++;
    const char *id = data && data->pMessageIdName ? data->pMessageIdName : "";
    const char *msg = data && data->pMessage ? data->pMessage : "(no message)";
    if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT)
        MT_ERROR("vulkan", "%s %s", id, msg);
    else if (counted)
        MT_WARN("vulkan", "%s %s", id, msg);
    else
        MT_INFO("vulkan", "%s %s", id, msg);
    return VK_FALSE; /* never abort the call */
}

static void messenger_info(render_t *r, VkDebugUtilsMessengerCreateInfoEXT *ci)
{
    *ci = (VkDebugUtilsMessengerCreateInfoEXT){
        .sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT,
        .messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                           VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT,
        .messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                       VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT,
        .pfnUserCallback = debug_callback,
        .pUserData = r,
    };
}

/* ---- instance ------------------------------------------------------------ */

static bool have_layer(const char *name)
{
    uint32_t n = 0;
    if (vkEnumerateInstanceLayerProperties(&n, NULL) != VK_SUCCESS || n == 0)
        return false;
    VkLayerProperties *props = calloc(n, sizeof *props);
    if (!props)
        return false;
    bool found = false;
    if (vkEnumerateInstanceLayerProperties(&n, props) >= 0) {
        for (uint32_t i = 0; i < n && !found; i++)
            found = strcmp(props[i].layerName, name) == 0;
    }
    free(props);
    return found;
}

static bool have_instance_extension(const char *layer, const char *name)
{
    uint32_t n = 0;
    if (vkEnumerateInstanceExtensionProperties(layer, &n, NULL) != VK_SUCCESS || n == 0)
        return false;
    VkExtensionProperties *props = calloc(n, sizeof *props);
    if (!props)
        return false;
    bool found = false;
    if (vkEnumerateInstanceExtensionProperties(layer, &n, props) >= 0) {
        for (uint32_t i = 0; i < n && !found; i++)
            found = strcmp(props[i].extensionName, name) == 0;
    }
    free(props);
    return found;
}

static int instance_create(render_t *r, mt_diag_t *d)
{
    uint32_t api = VK_API_VERSION_1_0;
    /* vkEnumerateInstanceVersion exists from loader 1.1 on. */
    PFN_vkEnumerateInstanceVersion enum_version =
        (PFN_vkEnumerateInstanceVersion)vkGetInstanceProcAddr(NULL, "vkEnumerateInstanceVersion");
    if (enum_version && enum_version(&api) != VK_SUCCESS)
        api = VK_API_VERSION_1_0;
    if (VK_API_VERSION_MAJOR(api) == 1 && VK_API_VERSION_MINOR(api) < 1)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "the Vulkan loader supports only 1.%u; morphtable needs Vulkan 1.1 "
                           "(hint: update libvulkan1)",
                           VK_API_VERSION_MINOR(api));

    const char *exts[MAX_EXTENSIONS];
    uint32_t next = 0;
    if (!r->headless) {
        const char *const *wexts = NULL;
        uint32_t wn = 0;
        int err = render__window_instance_extensions(&wexts, &wn, d);
        if (err)
            return err;
        for (uint32_t i = 0; i < wn && next < MAX_EXTENSIONS - 2; i++)
            exts[next++] = wexts[i];
    }

    const char *layers[1];
    uint32_t nlayers = 0;
    bool sync_validation = false;
    if (r->validation) {
        if (!have_layer(VALIDATION_LAYER)) {
            MT_WARN("render", "validation requested but %s is not installed "
                              "(hint: apt install vulkan-validationlayers); running without it",
                    VALIDATION_LAYER);
            r->validation = false;
        } else if (!have_instance_extension(NULL, VK_EXT_DEBUG_UTILS_EXTENSION_NAME) &&
                   !have_instance_extension(VALIDATION_LAYER, VK_EXT_DEBUG_UTILS_EXTENSION_NAME)) {
            MT_WARN("render", "validation requested but %s is missing; running without it",
                    VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
            r->validation = false;
        } else {
            layers[nlayers++] = VALIDATION_LAYER;
            exts[next++] = VK_EXT_DEBUG_UTILS_EXTENSION_NAME;
            /* Synchronization validation catches missing barriers between
             * frames and the capture copy, which core validation does not. */
            if (have_instance_extension(VALIDATION_LAYER,
                                        VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME)) {
                exts[next++] = VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME;
                sync_validation = true;
            }
        }
    }

    VkApplicationInfo app = {
        .sType = VK_STRUCTURE_TYPE_APPLICATION_INFO,
        .pApplicationName = "morphtable",
        .applicationVersion = VK_MAKE_API_VERSION(0, 0, 1, 0),
        .pEngineName = "morphtable",
        .engineVersion = VK_MAKE_API_VERSION(0, 0, 1, 0),
        /* The highest version the code is written against; devices that
         * report less still work as long as they have 1.1. */
        .apiVersion = VK_API_VERSION_1_2,
    };
    VkDebugUtilsMessengerCreateInfoEXT mci;
    messenger_info(r, &mci);
    VkValidationFeatureEnableEXT enables[] = {
        VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT,
    };
    VkValidationFeaturesEXT features = {
        .sType = VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT,
        .pNext = &mci,
        .enabledValidationFeatureCount = 1,
        .pEnabledValidationFeatures = enables,
    };
    VkInstanceCreateInfo ci = {
        .sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO,
        /* Chaining the messenger info also reports problems in
         * vkCreateInstance/vkDestroyInstance themselves. */
        .pNext = r->validation ? (sync_validation ? (const void *)&features : (const void *)&mci)
                               : NULL,
        .pApplicationInfo = &app,
        .enabledLayerCount = nlayers,
        .ppEnabledLayerNames = layers,
        .enabledExtensionCount = next,
        .ppEnabledExtensionNames = exts,
    };
    VkResult res = vkCreateInstance(&ci, NULL, &r->instance);
    if (res != VK_SUCCESS) {
        r->instance = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateInstance", res, "%u layers, %u extensions%s",
                               nlayers, next, r->headless ? "" : " (window system)");
    }

    if (r->validation) {
        PFN_vkCreateDebugUtilsMessengerEXT create =
            (PFN_vkCreateDebugUtilsMessengerEXT)vkGetInstanceProcAddr(
                r->instance, "vkCreateDebugUtilsMessengerEXT");
        if (!create)
            return mt_diag_set(d, MT_ERR_VULKAN, "vkCreateDebugUtilsMessengerEXT not found");
        res = create(r->instance, &mci, NULL, &r->messenger);
        if (res != VK_SUCCESS) {
            r->messenger = VK_NULL_HANDLE;
            return render__vk_fail(d, "vkCreateDebugUtilsMessengerEXT", res, NULL);
        }
    }
    return 0;
}

/* ---- physical device ------------------------------------------------------ */

static const char *device_type_name(VkPhysicalDeviceType t)
{
    switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete gpu";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated gpu";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual gpu";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
    }
}

static int device_type_score(VkPhysicalDeviceType t)
{
    switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 4;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 3;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 1;
    default: return 0;
    }
}

static bool contains_nocase(const char *hay, const char *needle)
{
    size_t n = strlen(needle);
    if (n == 0)
        return false;
    for (; *hay; hay++) {
        size_t i = 0;
        while (i < n && hay[i] &&
               tolower((unsigned char)hay[i]) == tolower((unsigned char)needle[i]))
            i++;
        if (i == n)
            return true;
    }
    return false;
}

static bool all_digits(const char *s)
{
    if (!*s)
        return false;
    for (; *s; s++)
        if (!isdigit((unsigned char)*s))
            return false;
    return true;
}

static bool has_device_extension(VkPhysicalDevice phys, const char *name)
{
    uint32_t n = 0;
    if (vkEnumerateDeviceExtensionProperties(phys, NULL, &n, NULL) != VK_SUCCESS || n == 0)
        return false;
    VkExtensionProperties *props = calloc(n, sizeof *props);
    if (!props)
        return false;
    bool found = false;
    if (vkEnumerateDeviceExtensionProperties(phys, NULL, &n, props) >= 0)
        for (uint32_t i = 0; i < n && !found; i++)
            found = strcmp(props[i].extensionName, name) == 0;
    free(props);
    return found;
}

/* Why `phys` cannot be used ("" when it can); sets *qf to a graphics queue
 * family that (windowed) can also present. */
static const char *device_unsuitable(render_t *r, VkPhysicalDevice phys,
                                     const VkPhysicalDeviceProperties *p, uint32_t *qf)
{
    if (VK_API_VERSION_MAJOR(p->apiVersion) == 1 && VK_API_VERSION_MINOR(p->apiVersion) < 1)
        return "Vulkan 1.0 only (need 1.1)";
    uint32_t n = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(phys, &n, NULL);
    VkQueueFamilyProperties fam[32];
    if (n > 32)
        n = 32;
    vkGetPhysicalDeviceQueueFamilyProperties(phys, &n, fam);
    bool graphics = false;
    for (uint32_t i = 0; i < n; i++) {
        if (!(fam[i].queueFlags & VK_QUEUE_GRAPHICS_BIT) || fam[i].queueCount == 0)
            continue;
        graphics = true;
        if (r->headless || render__surface_can_present(r, phys, i)) {
            *qf = i;
            if (!r->headless && !has_device_extension(phys, VK_KHR_SWAPCHAIN_EXTENSION_NAME))
                return "no " VK_KHR_SWAPCHAIN_EXTENSION_NAME;
            return "";
        }
    }
    return graphics ? "cannot present to the window" : "no graphics queue";
}

static void list_devices(char *buf, size_t len, const VkPhysicalDeviceProperties *props,
                         const char *const *why, uint32_t n)
{
    size_t used = 0;
    buf[0] = 0;
    for (uint32_t i = 0; i < n && used < len; i++) {
        int k = snprintf(buf + used, len - used, "%s%u: %s [%s%s%s]", i ? "; " : "", i,
                         props[i].deviceName, device_type_name(props[i].deviceType),
                         why[i][0] ? ", unusable: " : "", why[i]);
        if (k < 0)
            break;
        used += (size_t)k;
    }
    if (n == 0)
        snprintf(buf, len, "none");
}

static int device_pick(render_t *r, const char *pref, const char *origin, mt_diag_t *d)
{
    uint32_t n = 0;
    VkResult res = vkEnumeratePhysicalDevices(r->instance, &n, NULL);
    if (res != VK_SUCCESS)
        return render__vk_fail(d, "vkEnumeratePhysicalDevices", res, NULL);
    if (n == 0)
        return mt_diag_set(d, MT_ERR_NODEVICE,
                           "no Vulkan device found (hint: install mesa-vulkan-drivers for the "
                           "lavapipe CPU device)");
    if (n > MAX_DEVICES)
        n = MAX_DEVICES;
    VkPhysicalDevice phys[MAX_DEVICES];
    res = vkEnumeratePhysicalDevices(r->instance, &n, phys);
    if (res < 0)
        return render__vk_fail(d, "vkEnumeratePhysicalDevices", res, NULL);

    VkPhysicalDeviceProperties props[MAX_DEVICES];
    const char *why[MAX_DEVICES];
    uint32_t qf[MAX_DEVICES] = {0};
    for (uint32_t i = 0; i < n; i++) {
        vkGetPhysicalDeviceProperties(phys[i], &props[i]);
        why[i] = device_unsuitable(r, phys[i], &props[i], &qf[i]);
    }

    int best = -1, best_score = -1;
    bool named = pref && *pref;
    for (uint32_t i = 0; i < n; i++) {
        bool match;
        VkPhysicalDeviceType t = props[i].deviceType;
        if (!named)
            match = true;
        else if (strcmp(pref, "cpu") == 0)
            match = t == VK_PHYSICAL_DEVICE_TYPE_CPU;
        else if (strcmp(pref, "gpu") == 0)
            match = t == VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU ||
                    t == VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU ||
                    t == VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU;
        else if (all_digits(pref))
            match = strtoul(pref, NULL, 10) == i;
        else
            match = contains_nocase(props[i].deviceName, pref);
        if (!match || why[i][0])
            continue;
        int score = device_type_score(t);
        if (score > best_score) {
            best = (int)i;
            best_score = score;
        }
    }

    if (best < 0) {
        char list[360];
        list_devices(list, sizeof list, props, why, n);
        if (named)
            return mt_diag_set(d, MT_ERR_NODEVICE,
                               "no usable Vulkan device matches %s '%s' (use a substring of the "
                               "name, an index, 'gpu' or 'cpu'); available: %s",
                               origin, pref, list);
        return mt_diag_set(d, MT_ERR_NODEVICE, "no usable Vulkan device; available: %s", list);
    }
    r->phys = phys[best];
    r->props = props[best];
    r->queue_family = qf[best];
    vkGetPhysicalDeviceMemoryProperties(r->phys, &r->mem_props);
    MT_INFO("render", "device %d: %s (%s, Vulkan %u.%u)%s%s", best, r->props.deviceName,
            device_type_name(r->props.deviceType), VK_API_VERSION_MAJOR(r->props.apiVersion),
            VK_API_VERSION_MINOR(r->props.apiVersion), named ? " chosen by " : "",
            named ? origin : "");
    return 0;
}

/* ---- logical device -------------------------------------------------------- */

static int device_create(render_t *r, mt_diag_t *d)
{
    float prio = 1.0f;
    VkDeviceQueueCreateInfo qci = {
        .sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO,
        .queueFamilyIndex = r->queue_family,
        .queueCount = 1,
        .pQueuePriorities = &prio,
    };
    const char *exts[1] = {VK_KHR_SWAPCHAIN_EXTENSION_NAME};
    VkDeviceCreateInfo ci = {
        .sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO,
        .queueCreateInfoCount = 1,
        .pQueueCreateInfos = &qci,
        .enabledExtensionCount = r->headless ? 0 : 1,
        .ppEnabledExtensionNames = exts,
    };
    VkResult res = vkCreateDevice(r->phys, &ci, NULL, &r->device);
    if (res != VK_SUCCESS) {
        r->device = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateDevice", res, "%s", r->props.deviceName);
    }
    vkGetDeviceQueue(r->device, r->queue_family, 0, &r->queue);

    VkCommandPoolCreateInfo pci = {
        .sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO,
        .flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT,
        .queueFamilyIndex = r->queue_family,
    };
    res = vkCreateCommandPool(r->device, &pci, NULL, &r->cmd_pool);
    if (res != VK_SUCCESS) {
        r->cmd_pool = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateCommandPool", res, "queue family %u",
                               r->queue_family);
    }
    return 0;
}

static int context_create(render_t *r, const char *device_pref, const char *pref_origin, mt_diag_t *d)
{
    int err = instance_create(r, d);
    if (err)
        return err;
    /* The surface must exist before the device is chosen: the device has
     * to be able to present to it. */
    if (!r->headless && (err = render__surface_create(r, d)) != 0)
        return err;
    if ((err = device_pick(r, device_pref, pref_origin, d)) != 0)
        return err;
    return device_create(r, d);
}

int render__context_create(render_t *r, const char *device_pref, const char *pref_origin,
                           mt_diag_t *d)
{
    /* Sanitizer builds: the modules the loader opens stay mapped (render_pin.c). */
    render__pin_snapshot();
    int err = context_create(r, device_pref, pref_origin, d);
    render__pin_new_modules();
    return err;
}

void render__context_destroy(render_t *r)
{
    if (r->device) {
        if (r->cmd_pool)
            vkDestroyCommandPool(r->device, r->cmd_pool, NULL);
        r->cmd_pool = VK_NULL_HANDLE;
        vkDestroyDevice(r->device, NULL);
        r->device = VK_NULL_HANDLE;
    }
    if (r->instance) {
        render__surface_destroy(r);
        if (r->messenger) {
            PFN_vkDestroyDebugUtilsMessengerEXT destroy =
                (PFN_vkDestroyDebugUtilsMessengerEXT)vkGetInstanceProcAddr(
                    r->instance, "vkDestroyDebugUtilsMessengerEXT");
            if (destroy)
                destroy(r->instance, r->messenger, NULL);
            r->messenger = VK_NULL_HANDLE;
        }
        vkDestroyInstance(r->instance, NULL);
        r->instance = VK_NULL_HANDLE;
    }
}

/* ---- formats and samples ------------------------------------------------------ */

static bool format_has(VkPhysicalDevice phys, VkFormat f, VkFormatFeatureFlags need)
{
    VkFormatProperties p;
    vkGetPhysicalDeviceFormatProperties(phys, f, &p);
    return (p.optimalTilingFeatures & need) == need;
}

int render__choose_formats(render_t *r, mt_diag_t *d)
{
    if (r->headless) {
        /* sRGB so that linear shading is encoded for display, and the bytes
         * read back are what a PNG viewer expects. */
        const VkFormat cand[] = {VK_FORMAT_R8G8B8A8_SRGB, VK_FORMAT_B8G8R8A8_SRGB};
        VkFormatFeatureFlags need = VK_FORMAT_FEATURE_COLOR_ATTACHMENT_BIT |
                                    VK_FORMAT_FEATURE_TRANSFER_SRC_BIT;
        r->color_format = VK_FORMAT_UNDEFINED;
        for (size_t i = 0; i < sizeof cand / sizeof cand[0]; i++)
            if (format_has(r->phys, cand[i], need)) {
                r->color_format = cand[i];
                break;
            }
        if (r->color_format == VK_FORMAT_UNDEFINED)
            return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                               "%s supports neither R8G8B8A8_SRGB nor B8G8R8A8_SRGB as a colour "
                               "attachment with transfer-source",
                               r->props.deviceName);
    } else {
        int err = render__surface_pick_format(r, d);
        if (err)
            return err;
        r->color_format = r->sc.format.format;
    }
    r->color_bgra = r->color_format == VK_FORMAT_B8G8R8A8_SRGB ||
                    r->color_format == VK_FORMAT_B8G8R8A8_UNORM;

    const VkFormat depth[] = {VK_FORMAT_D32_SFLOAT, VK_FORMAT_X8_D24_UNORM_PACK32,
                              VK_FORMAT_D24_UNORM_S8_UINT, VK_FORMAT_D16_UNORM};
    r->depth_format = VK_FORMAT_UNDEFINED;
    for (size_t i = 0; i < sizeof depth / sizeof depth[0]; i++)
        if (format_has(r->phys, depth[i], VK_FORMAT_FEATURE_DEPTH_STENCIL_ATTACHMENT_BIT)) {
            r->depth_format = depth[i];
            break;
        }
    if (r->depth_format == VK_FORMAT_UNDEFINED)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED, "%s has no depth attachment format",
                           r->props.deviceName);

    /* Largest supported count not above the wish, for colour and depth. */
    VkSampleCountFlags ok = r->props.limits.framebufferColorSampleCounts &
                            r->props.limits.framebufferDepthSampleCounts;
    if (r->samples_auto && r->props.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU)
        r->samples_wanted = 1;
    uint32_t s = r->samples_wanted;
    while (s > 1 && !(ok & s))
        s >>= 1;
    r->samples = (VkSampleCountFlagBits)(s ? s : 1);
    if (s != r->samples_wanted)
        MT_INFO("render", "MSAA: %u samples requested, %u used (device limit)",
                r->samples_wanted, s);
    return 0;
}
