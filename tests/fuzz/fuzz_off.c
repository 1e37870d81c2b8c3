/* libFuzzer harness for mesh_read_off: any input gives a valid mesh or a clean one-line failure. */
#include "mesh/io.h"

#include <stddef.h>
#include <stdint.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    mesh_t m;
    mt_diag_t d;
    memset(&d, 0, sizeof d);
    /* libFuzzer's buffer is exactly `size` bytes, so ASan catches any overread. */
    int r = mesh_read_off((const char *)data, size, &m, &d);
    if (r == 0) {
        if (m.face_count == 0 || mesh_validate(&m, NULL, 0) != 0)
            __builtin_trap();
        mesh_free(&m);
    } else if (r > 0 || d.msg[0] == 0 || strchr(d.msg, '\n') || m.positions || m.faces ||
               m.vertex_count || m.face_count) {
        __builtin_trap();
    }
    (void)mesh_format_guess("fuzz.off", data, size);
    return 0;
}
