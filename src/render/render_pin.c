/* Sanitizer builds only: keeps the modules the Vulkan loader opens (driver, layers) mapped until exit, so LeakSanitizer can see their state. */
/* dl_iterate_phdr and struct dl_phdr_info are GNU extensions. */
#define _GNU_SOURCE
#include "render/render_internal.h"

/* Why: the Vulkan loader dlcloses the driver (and the layers) at vkDestroyInstance. A
 * driver keeps process-wide state in its globals (lavapipe: two 56-byte
 * blocks allocated at libvulkan_lvp.so+0x776bf and +0x776e3 in Mesa 22.3, held
 * only from its data segment); once it is unmapped, LeakSanitizer at exit
 * sees them referenced from nowhere and reports 112 bytes "leaked" from a
 * frame it cannot name: "<unknown module>", or the name of whatever module
 * maps near that address by then (libdl, libmetis, liblapack, libccolamd in
 * four runs here), so no suppression by module name can match it reliably
 * (GCC 12's LeakSanitizer has no "<unknown module>" pattern either). Keeping
 * the modules the loader opened mapped until exit (RTLD_NODELETE) keeps that
 * state reachable, so it is no longer reported, while a real leak of ours, or
 * of the driver on each instance, still is, now with the driver's name in
 * its stack (tests/lsan.supp). Only in sanitizer builds: a release build
 * unloads the driver as the loader intends. */
#if defined(__SANITIZE_ADDRESS__)
#define RENDER_PIN_MODULES 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define RENDER_PIN_MODULES 1
#endif
#endif

#ifdef RENDER_PIN_MODULES
#include <dlfcn.h>
#include <link.h>
#include <stdbool.h>
#include <stdint.h>

#define PIN_MAX_MODULES 512

/* The modules loaded before the loader ran (by base address), and whether
 * this pass pins the others. Touched only by the thread creating a renderer. */
typedef struct module_set {
    uintptr_t base[PIN_MAX_MODULES];
    uint32_t n;
    bool pin;
} module_set_t;

static module_set_t before;

static int visit(struct dl_phdr_info *info, size_t size, void *user)
{
    (void)size;
    module_set_t *s = user;
    if (!s->pin) {
        if (s->n < PIN_MAX_MODULES)
            s->base[s->n++] = (uintptr_t)info->dlpi_addr;
        return 0;
    }
    for (uint32_t i = 0; i < s->n; i++)
        if (s->base[i] == (uintptr_t)info->dlpi_addr)
            return 0;
    if (!info->dlpi_name || !info->dlpi_name[0])
        return 0;
    /* RTLD_NOLOAD | RTLD_NODELETE: marks the loaded module as never to be
     * unloaded, without loading anything; the extra reference is dropped. */
    void *h = dlopen(info->dlpi_name, RTLD_LAZY | RTLD_NOLOAD | RTLD_NODELETE);
    if (h)
        dlclose(h);
    return 0;
}

void render__pin_snapshot(void)
{
    before.n = 0;
    before.pin = false;
    dl_iterate_phdr(visit, &before);
}

void render__pin_new_modules(void)
{
    before.pin = true;
    dl_iterate_phdr(visit, &before);
}
#else
void render__pin_snapshot(void) {}
void render__pin_new_modules(void) {}
#endif
