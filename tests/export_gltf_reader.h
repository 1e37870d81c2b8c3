/* Test helper (C API over Debian's libtinygltf): reads back what src/anim writes — morph targets, sparse accessors, animation samplers, materials and images. */
#ifndef MT_TESTS_EXPORT_GLTF_READER_H
#define MT_TESTS_EXPORT_GLTF_READER_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

enum { EXP_PATH_WEIGHTS, EXP_PATH_TRANSLATION, EXP_PATH_ROTATION, EXP_PATH_SCALE, EXP_PATH_COUNT };

typedef struct exp_sampler {
    int present;
    uint32_t count;      /* keys */
    uint32_t comps;      /* output floats per key */
    float *times;        /* count */
    float *values;       /* count × comps */
    char interpolation[16];
} exp_sampler_t;

#define EXP_MAX_PRIMS 16

typedef struct exp_material {
    float base_color[4];
    int image;                 /* the base colour texture's image, -1 none */
    int wrap_s, wrap_t;        /* its sampler's (GL enums), 0 without a sampler */
    char alpha_mode[8];
    int unlit, double_sided;
    float metallic, roughness;
} exp_material_t;

typedef struct exp_image {
    char mime[16];
    unsigned char *data;       /* the embedded bytes */
    size_t size;
} exp_image_t;

typedef struct exp_gltf {
    uint32_t vertex_count, triangle_count;
    float *rest;               /* vertex_count × 3 */
    float *normals;            /* vertex_count × 3, or NULL */
    float *uv;                 /* vertex_count × 2 (TEXCOORD_0), or NULL */
    float *colors;             /* vertex_count × 4 (COLOR_0), or NULL */
    uint32_t *indices;         /* triangle_count × 3, the primitives' in order */
    uint32_t primitive_count;  /* primitives of the mesh; they share every attribute and target */
    int prim_material[EXP_MAX_PRIMS];
    uint32_t prim_triangles[EXP_MAX_PRIMS];
    uint32_t material_count;
    exp_material_t *materials;
    uint32_t image_count;
    exp_image_t *images;
    char extensions_used[128]; /* comma-separated */
    uint32_t target_count;
    float *targets;            /* target_count × vertex_count × 3, dense (sparse decoded) */
    uint32_t *sparse_count;    /* per target; 0 when the target is not sparse */
    int *sparse_has_view;      /* per target: 1 when the accessor also has a bufferView */
    uint32_t target_name_count;
    float node_t[3], node_r[4], node_s[3];
    exp_sampler_t sampler[EXP_PATH_COUNT];
    char generator[64];
    uint32_t animation_count;
} exp_gltf_t;

/* Loads a .glb with tinygltf; returns 0, or -1 with a message in err. */
int exp_gltf_read(const char *path, exp_gltf_t *out, char *err, size_t err_len);
void exp_gltf_free(exp_gltf_t *g);

/* Evaluates the sampler as a glTF LINEAR sampler at time t (clamped):
 * writes `comps` floats. Rotation uses slerp on the shorter arc. */
void exp_sampler_eval(const exp_sampler_t *s, int is_rotation, double t, double *out);

#ifdef __cplusplus
}
#endif

#endif
