/* libFuzzer harness for mesh_image_decode: any bytes give a decoded image within the limits or one clean failure. */
#include "mesh/io.h"

#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    mesh_image_t im;
    mt_diag_t d;
    memset(&d, 0, sizeof d);
    int r = mesh_image_decode(data, size, "fuzz.png", &im, &d);
    if (r == 0) {
        if (!im.rgba || im.width == 0 || im.height == 0 || im.width > MESH_IMAGE_MAX_SIDE ||
            im.height > MESH_IMAGE_MAX_SIDE || (uint64_t)im.width * im.height > MESH_IMAGE_MAX_PIXELS ||
            im.encoded_size != size)
            __builtin_trap();
        /* Touch every byte: ASan flags a short allocation. */
        volatile uint8_t sum = 0;
        for (size_t i = 0; i < (size_t)im.width * im.height * 4; i++)
            sum ^= im.rgba[i];
        (void)sum;
        free(im.rgba);
        free(im.encoded);
    } else if (r > 0 || d.msg[0] == 0 || strchr(d.msg, '\n') || im.rgba || im.encoded) {
        __builtin_trap();
    }
    return 0;
}
