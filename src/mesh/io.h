/* Mesh loaders and savers: OBJ, OFF, PLY, STL, glTF 2.0 (.gltf/.glb) in, OBJ and PLY out. */
#ifndef MT_MESH_IO_H
#define MT_MESH_IO_H

#include "core/error.h"
#include "mesh/mesh.h"

typedef enum mesh_format {
    MESH_FORMAT_UNKNOWN = 0,
    MESH_FORMAT_OBJ,
    MESH_FORMAT_OFF,
    MESH_FORMAT_PLY,
    MESH_FORMAT_STL,
    MESH_FORMAT_GLTF, /* JSON .gltf */
    MESH_FORMAT_GLB,  /* binary glTF */
} mesh_format_t;

/* Guesses the format from the file contents first (PLY/OFF/glb magic, binary
 * STL size rule) and the extension second. */
mesh_format_t mesh_format_guess(const char *path, const void *data, size_t len);
const char *mesh_format_name(mesh_format_t f);

/* Every reader parses a complete in-memory file. On success *out holds a mesh
 * that passes mesh_validate(); on failure *out is empty, the return value is a
 * negative MT_ERR_* and `d` (may be NULL) holds one line such as
 * "line 12: face index 9 out of range (file has 8 vertices)" -- without the
 * file name, which the caller prefixes. Readers never read past `len`, never
 * allocate more than the data can justify, and are safe on any byte string
 * (they are fuzzed). Thread-safe (no global state). */
int mesh_read_obj(const char *data, size_t len, mesh_t *out, mt_diag_t *d);
int mesh_read_off(const char *data, size_t len, mesh_t *out, mt_diag_t *d);
int mesh_read_ply(const char *data, size_t len, mesh_t *out, mt_diag_t *d);
int mesh_read_stl(const char *data, size_t len, mesh_t *out, mt_diag_t *d);
/* `base_dir` resolves external buffers of a .gltf ("" or NULL: none allowed). */
int mesh_read_gltf(const char *data, size_t len, const char *base_dir, mesh_t *out, mt_diag_t *d);
int mesh_read_glb(const char *data, size_t len, const char *base_dir, mesh_t *out, mt_diag_t *d);

/* OBJ with its materials: `mtllib` libraries and their `map_Kd` textures are
 * read from `base_dir` (relative paths inside it only, see
 * mesh__read_relative); NULL or "": mesh_read_obj, which reads no file (the
 * materials then have no textures and the mesh carries a warning). */
int mesh_read_obj_dir(const char *data, size_t len, const char *base_dir, mesh_t *out, mt_diag_t *d);
/* PLY with its "comment TextureFile" texture read from `base_dir` (as OBJ). */
int mesh_read_ply_dir(const char *data, size_t len, const char *base_dir, mesh_t *out, mt_diag_t *d);

/* One MTL material library (Wavefront): newmtl, Kd, d / Tr, map_Kd (options
 * such as -s or -o are skipped, the file name is the rest of the line) and
 * map_d; other statements are ignored. Kd is taken as the linear base colour
 * (as Blender and obj2gltf do); d < 1 makes the material blended. Thread-safe,
 * safe on any bytes (fuzzed); errors name the line. */
typedef struct mesh_mtl_entry {
    mesh_material_t material; /* image -1: the texture, if any, is named in map_kd */
    char map_kd[256];         /* the file name as written, "" for none */
} mesh_mtl_entry_t;

typedef struct mesh_mtl {
    mesh_mtl_entry_t *entries; /* owned */
    uint32_t count;
} mesh_mtl_t;

int mesh_read_mtl(const char *data, size_t len, mesh_mtl_t *out, mt_diag_t *d);
void mesh_mtl_free(mesh_mtl_t *m);

/* Decodes a PNG or JPEG held in memory into out->rgba (RGBA8, sRGB) and keeps
 * a copy of the bytes in out->encoded. The size is checked from the header
 * before anything is allocated (MESH_IMAGE_MAX_SIDE, MESH_IMAGE_MAX_PIXELS).
 * `name` (may be NULL) names the image in messages and out->name. Returns 0,
 * MT_ERR_UNSUPPORTED (neither PNG nor JPEG), MT_ERR_LIMIT (too large),
 * MT_ERR_FORMAT (corrupt) or MT_ERR_NOMEM; on failure *out is empty.
 * Thread-safe; safe on any bytes (fuzzed). */
int mesh_image_decode(const void *data, size_t len, const char *name, mesh_image_t *out, mt_diag_t *d);

/* Reads any supported format from memory. */
int mesh_read(mesh_format_t f, const char *data, size_t len, const char *base_dir, mesh_t *out,
              mt_diag_t *d);

/* Mesh files larger than this are refused before reading: no supported mesh
 * that fits MESH_MAX_* needs more. */
#define MESH_MAX_FILE_BYTES ((uint64_t)1 << 30)

/* Loads a file: reads it whole by the input rules (core/input_file.h: a
 * regular file of at most MESH_MAX_FILE_BYTES, opened without blocking, so a
 * FIFO or a device is refused at once), guesses the format, parses. The
 * diagnostic is prefixed with the path, e.g. "models/cat.obj: line 3: bad
 * number 'x1'". */
int mesh_load(const char *path, mesh_t *out, mt_diag_t *d);

/* Savers write positions with "%.9g" (enough digits that every float
 * round-trips bit-exactly) to a temporary file in the same folder, then
 * rename it over `path`: a failed save never leaves a partial file. */
int mesh_save_obj(const char *path, const mesh_t *m, mt_diag_t *d);
int mesh_save_ply(const char *path, const mesh_t *m, mt_diag_t *d); /* binary little endian */
/* Chooses the saver by extension (.obj or .ply). */
int mesh_save(const char *path, const mesh_t *m, mt_diag_t *d);

#endif
