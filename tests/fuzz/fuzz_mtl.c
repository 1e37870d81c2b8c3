/* libFuzzer harness for mesh_read_mtl: any input gives valid materials or a clean one-line failure. */
#include "mesh/io.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    mesh_mtl_t lib;
    mt_diag_t d;
    memset(&d, 0, sizeof d);
    int r = mesh_read_mtl((const char *)data, size, &lib, &d);
    if (r == 0) {
        if (lib.count > MESH_MAX_MATERIALS || (lib.count && !lib.entries))
            __builtin_trap();
        for (uint32_t i = 0; i < lib.count; i++) {
            const mesh_mtl_entry_t *e = &lib.entries[i];
            for (int c = 0; c < 4; c++)
                if (!(e->material.base_color[c] >= 0.0f && e->material.base_color[c] <= 1.0f))
                    __builtin_trap();
            if (memchr(e->map_kd, 0, sizeof e->map_kd) == NULL || memchr(e->material.name, 0, sizeof e->material.name) == NULL)
                __builtin_trap();
        }
        mesh_mtl_free(&lib);
    } else if (r > 0 || d.msg[0] == 0 || strchr(d.msg, '\n') || lib.entries || lib.count) {
        __builtin_trap();
    }
    return 0;
}
