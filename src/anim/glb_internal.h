/* Private header of the .glb writer: the exported vertices, primitives, materials and images (glb_look.c). */
#ifndef MT_ANIM_GLB_INTERNAL_H
#define MT_ANIM_GLB_INTERNAL_H

#include "anim/anim.h"
#include "core/json.h"
#include "mesh/split.h"

/* The mesh as glTF stores it: split vertices (one texture coordinate each;
 * mesh_split_t), their rest positions, normals and colours, the faces grouped
 * into one primitive per material, and the materials, samplers and images
 * the primitives use. Without an appearance: the mesh's own vertices, one
 * primitive, no material (the file as morphtable wrote it before). */
typedef struct glb_look {
    uint32_t nv;             /* mesh vertices */
    uint32_t nd;             /* exported vertices (split.count) */
    mesh_split_t split;
    float *pos, *nrm;        /* nd×3 */
    float *col;              /* nd×4 linear RGBA, NULL without colours */
    uint32_t *copy_off;      /* nv+1: CSR mesh vertex -> its extra copies (split index >= nv) */
    uint32_t *copies;
    uint32_t prim_count;
    uint32_t *prim_material; /* per primitive: the output material, UINT32_MAX for none */
    uint32_t *prim_first;    /* per primitive: first face in `sorted` */
    uint32_t *prim_faces;    /* per primitive: faces */
    uint32_t *sorted;        /* face_count×3 split indices, grouped by primitive */
    uint32_t mat_count;      /* materials written */
    uint32_t *mat_src;       /* output material -> look material */
    int32_t *mat_texture;    /* output material -> output texture, -1 none */
    uint32_t tex_count;      /* textures = (image, sampler) pairs written */
    uint32_t *tex_image, *tex_sampler;
    uint32_t sampler_count;
    uint8_t (*sampler)[4];   /* wrap_s, wrap_t, nearest, no_mipmaps */
    uint32_t img_count;      /* images written (embedded in the BIN chunk) */
    uint32_t *img_src;       /* output image -> look image */
    unsigned char **img_data;
    size_t *img_size;
    bool *img_owned;         /* img_data was encoded here (a PNG of an image made in memory) */
    bool unlit;              /* KHR_materials_unlit is used */
} glb_look_t;

/* Builds it from the export desc (desc->look may be NULL). Returns 0,
 * MT_ERR_NOMEM or MT_ERR_LIMIT with `d` set. */
int glb__look_build(glb_look_t *L, const anim_export_desc_t *desc, mt_diag_t *d);
void glb__look_free(glb_look_t *L);

/* Exported vertices a pose moves: its mesh vertices (ascending) and their
 * extra copies. */
uint32_t glb__pose_entries(const glb_look_t *L, const uint32_t *index, uint32_t n);
/* The extra copies of a pose's vertices, ascending, each with the pose
 * entry it copies: fills up to glb__pose_entries - n entries of `split` and
 * `entry`. */
uint32_t glb__pose_copies(const glb_look_t *L, const uint32_t *index, uint32_t n, uint32_t *split, uint32_t *entry);

/* The "materials", "textures", "samplers" and "images" arrays (the images'
 * bufferViews are first_image_view, first_image_view + 1, ...). */
void glb__look_json(const glb_look_t *L, const mesh_appearance_t *a, json_writer_t *w, int first_image_view);

#endif
