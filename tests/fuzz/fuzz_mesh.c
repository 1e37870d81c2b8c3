/* libFuzzer harness for one mesh reader (FUZZ_FORMAT and FUZZ_PATH, set per target in meson.build):
 * any input gives a valid mesh or a clean one-line failure. */
#include "mesh/io.h"

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#if !defined(FUZZ_FORMAT) || !defined(FUZZ_PATH)
#error "FUZZ_FORMAT names the reader (MESH_FORMAT_OBJ, ...), FUZZ_PATH a file name for the guess"
#endif

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    mesh_t m;
    mt_diag_t d;
    memset(&d, 0, sizeof d);
    /* No base_dir: a glTF's external URIs are refused, so the fuzzer never touches the file
     * system; data: URIs are still decoded. libFuzzer's buffer is exactly `size` bytes, so ASan
     * catches any overread. */
    int r = mesh_read(FUZZ_FORMAT, (const char *)data, size, NULL, &m, &d);
    if (r == 0) {
        if (m.face_count == 0 || mesh_validate(&m, NULL, 0) != 0)
            __builtin_trap();
        mesh_free(&m);
    } else if (r > 0 || d.msg[0] == 0 || strchr(d.msg, '\n') || m.positions || m.faces ||
               m.vertex_count || m.face_count) {
        __builtin_trap();
    }
    /* The guess reads the contents first and falls back to the name's extension. */
    (void)mesh_format_guess(FUZZ_PATH, data, size);
    return 0;
}
