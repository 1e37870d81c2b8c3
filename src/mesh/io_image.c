/* Texture images: PNG and JPEG decoding with size caps (stb_image), and reading a file named relative to the model. */
#include "mesh/io.h"

#include "core/input_file.h"
#include "mesh/io_internal.h"

#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "stb_image.h"

_Static_assert(MESH_IMAGE_MAX_SIDE <= 16384, "stb_impl.c caps images at 16384 pixels per side");

/* The container decides, not the name: a .png that is a JPEG still decodes. */
static const char *image_mime(const uint8_t *p, size_t n)
{
    static const uint8_t png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (n >= 8 && memcmp(p, png, 8) == 0)
        return "image/png";
    if (n >= 3 && p[0] == 0xff && p[1] == 0xd8 && p[2] == 0xff)
        return "image/jpeg";
    return NULL;
}

/* stb_image as Debian 12 ships it (2022-09) builds a JPEG Huffman table from
 * 16 counts without checking that they sum to at most its 256 symbols, and
 * writes past its arrays when they do not (found by tests/fuzz/fuzz_image;
 * upstream checks since 2.28). So every DHT segment is checked here first,
 * read exactly as stb reads it (past the segment's declared end too, with 0
 * after the data). Every FF C4 in the file is taken for one: a marker inside
 * entropy-coded data is impossible (0xFF is stuffed there), and one inside an
 * APP segment (an EXIF thumbnail) is checked needlessly, which is harmless. */
static bool jpeg_huffman_tables_ok(const uint8_t *p, size_t n)
{
    for (size_t k = 0; k + 4 <= n; k++) {
        if (p[k] != 0xff || p[k + 1] != 0xc4)
            continue;
        long rest = (long)((size_t)p[k + 2] << 8 | p[k + 3]) - 2;
        size_t j = k + 4;
        while (rest > 0) {
            uint8_t q = j < n ? p[j] : 0;
            if ((q >> 4) > 1 || (q & 15) > 3)
                break; /* stb stops with an error before building */
            unsigned sum = 0;
            for (size_t i = 1; i <= 16; i++)
                sum += j + i < n ? p[j + i] : 0;
            if (sum > 256)
                return false;
            j += 17 + sum;
            rest -= 17 + (long)sum;
        }
    }
    return true;
}

int mesh_image_decode(const void *data, size_t len, const char *name, mesh_image_t *out, mt_diag_t *d)
{
    memset(out, 0, sizeof *out);
    const char *label = name && *name ? name : "image";
    if (!data || len == 0)
        return mt_diag_set(d, MT_ERR_FORMAT, "%s: empty image", label);
    const char *mime = image_mime(data, len);
    if (!mime)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED, "%s: not a PNG or JPEG image (only those are supported)", label);
    if (len > (size_t)INT_MAX)
        return mt_diag_set(d, MT_ERR_LIMIT, "%s: %zu bytes, more than the %d an image may have", label, len, INT_MAX);
    if (!strcmp(mime, "image/jpeg") && !jpeg_huffman_tables_ok(data, len))
        return mt_diag_set(d, MT_ERR_FORMAT, "%s: corrupt JPEG (a Huffman table with more than 256 codes)", label);
    /* The header first: the size is checked before anything is allocated. */
    int w = 0, h = 0, comp = 0;
    if (!stbi_info_from_memory(data, (int)len, &w, &h, &comp))
        return mt_diag_set(d, MT_ERR_FORMAT, "%s: corrupt %s header (%s)", label, mime + 6, stbi_failure_reason());
    if (w <= 0 || h <= 0 || (uint32_t)w > MESH_IMAGE_MAX_SIDE || (uint32_t)h > MESH_IMAGE_MAX_SIDE ||
        (uint64_t)w * (uint64_t)h > MESH_IMAGE_MAX_PIXELS)
        return mt_diag_set(d, MT_ERR_LIMIT, "%s: %dx%d pixels, more than the %u per side and %u in all allowed", label,
                           w, h, MESH_IMAGE_MAX_SIDE, MESH_IMAGE_MAX_PIXELS);
    uint8_t *rgba = stbi_load_from_memory(data, (int)len, &w, &h, &comp, 4);
    if (!rgba)
        return mt_diag_set(d, MT_ERR_FORMAT, "%s: cannot decode the %s data (%s)", label, mime + 6,
                           stbi_failure_reason());
    size_t bytes = (size_t)w * (size_t)h * 4;
    /* stb allocates with its own malloc; hand out memory that free() owns. */
    out->rgba = malloc(bytes);
    out->encoded = malloc(len);
    if (!out->rgba || !out->encoded) {
        stbi_image_free(rgba);
        free(out->rgba);
        free(out->encoded);
        memset(out, 0, sizeof *out);
        return mt_diag_set(d, MT_ERR_NOMEM, "%s: out of memory for %dx%d pixels", label, w, h);
    }
    memcpy(out->rgba, rgba, bytes);
    stbi_image_free(rgba);
    memcpy(out->encoded, data, len);
    out->encoded_size = len;
    out->width = (uint32_t)w;
    out->height = (uint32_t)h;
    snprintf(out->mime, sizeof out->mime, "%s", mime);
    snprintf(out->name, sizeof out->name, "%s", label);
    return 0;
}

/* ------------------------------------------------------------------------ */
/* Files next to the model                                                   */

int mesh__read_relative(const char *base_dir, const char *rel, size_t max_bytes, char **data, size_t *len,
                        mt_diag_t *d)
{
    *data = NULL;
    *len = 0;
    if (!base_dir || !*base_dir)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED, "'%.200s' cannot be resolved: no model folder was given", rel);
    if (!rel || !*rel)
        return mt_diag_set(d, MT_ERR_FORMAT, "empty file name");
    /* The same rule as glTF's external URIs (third_party/gltf_bridge.cc):
     * only plain relative paths that stay inside the model's folder. */
    if (rel[0] == '/')
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "'%.200s' is an absolute path; only paths relative to the model folder are allowed", rel);
    const char *colon = strchr(rel, ':'), *slash = strchr(rel, '/');
    if (colon && (!slash || colon < slash))
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "'%.200s' names a drive or a URI scheme; only paths relative to the model folder are allowed",
                           rel);
    for (const char *s = rel; *s;) {
        const char *e = strchr(s, '/');
        size_t n = e ? (size_t)(e - s) : strlen(s);
        if (n == 2 && s[0] == '.' && s[1] == '.')
            return mt_diag_set(d, MT_ERR_UNSUPPORTED, "'%.200s' leaves the model folder ('..')", rel);
        s += n + (e ? 1 : 0);
    }
    char joined[PATH_MAX];
    if ((size_t)snprintf(joined, sizeof joined, "%s/%s", base_dir, rel) >= sizeof joined)
        return mt_diag_set(d, MT_ERR_LIMIT, "'%.200s': path too long", rel);
    /* The input rules (core/input_file.h), as for every file morphtable
     * reads: inside the model's folder by realpath (a symbolic link cannot
     * lead out), a regular file within max_bytes, never waiting on a FIFO. */
    mt_diag_t why = {{0}};
    int err = mt_path_within(base_dir, joined, false, &why);
    if (err == MT_ERR_INVALID)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED, "'%.200s' resolves outside the model folder", rel);
    if (err == MT_ERR_NOENT)
        return mt_diag_set(d, err, "'%.200s' is not in the model folder", rel);
    if (!err)
        err = mt_input_read(joined, max_bytes, data, len, &why);
    if (err)
        return mt_diag_set(d, err, "'%.200s': %s", rel, why.msg);
    if (*len == 0) {
        free(*data);
        *data = NULL;
        return mt_diag_set(d, MT_ERR_EMPTY, "'%.200s' is empty", rel);
    }
    return 0;
}

void mesh__look_warn(mesh_appearance_t *a, const char *fmt, ...)
{
    /* Every problem, in order, as far as the line holds: a missing library
     * must not hide a missing texture. */
    char msg[sizeof a->warning];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (strstr(a->warning, msg))
        return;
    char joined[2 * sizeof a->warning + 4];
    snprintf(joined, sizeof joined, "%s%s%s", a->warning, a->warning[0] ? "; " : "", msg);
    size_t n = strlen(joined);
    if (n >= sizeof a->warning)
        n = sizeof a->warning - 1;
    memcpy(a->warning, joined, n);
    a->warning[n] = 0;
}
