/* Private header of src/render: the render_t layout and the functions the render files share. */
#ifndef MT_RENDER_RENDER_INTERNAL_H
#define MT_RENDER_RENDER_INTERNAL_H

#include <vulkan/vulkan.h>

#include "mesh/split.h"
#include "render/render.h"

/* Two frames in flight: the CPU records frame N+1 while the GPU draws N.
 * Everything written per frame (command buffer, fence, acquire semaphore,
 * uniform buffer, vertex buffer) exists once per slot. */
#define RENDER_FRAMES_IN_FLIGHT 2
/* Drawn vertices per bit of a slot's stale map (render_slot_t.stale): 32
 * vertices are 384 bytes of positions and as many of normals, one copy. */
#define RENDER_STALE_SHIFT 5u
#define RENDER_STALE_BLOCK (1u << RENDER_STALE_SHIFT)
/* The vertex cache the triangles are ordered for (Tipsify's k): lavapipe
 * keeps 256 vertices but flushes them every segment of about a thousand
 * indices; k = 32 to 48 gave the fewest misses of that cache on armadillo,
 * Hand1 and horse (0.62 a triangle, from 2.47, 2.11 and 1.59 as loaded). */
#define RENDER_VCACHE_SIZE 32u

/* How long a fence wait may take before we call the GPU hung (ns). Long
 * enough for lavapipe under a sanitizer with the validation layer. */
#define RENDER_FENCE_TIMEOUT_NS (30ull * 1000 * 1000 * 1000)

#define RENDER_DEFAULT_WIDTH 1280u
#define RENDER_DEFAULT_HEIGHT 800u
#define RENDER_DEFAULT_SAMPLES 4u

/* A buffer with its own memory; `map` is non-NULL when it is host-visible
 * (then it stays mapped for its whole life). */
typedef struct render_buffer {
    VkBuffer buf;
    VkDeviceMemory mem;
    VkDeviceSize size;
    void *map;
} render_buffer_t;

typedef struct render_image {
    VkImage image;
    VkDeviceMemory mem;
    VkImageView view;
} render_image_t;

/* Per-frame-in-flight resources. */
typedef struct render_slot {
    VkCommandBuffer cmd;
    VkFence fence;          /* signalled when the GPU is done with this slot */
    VkSemaphore acquire;    /* windowed: swapchain image available */
    render_buffer_t ubo;    /* render_ubo_t, host-visible */
    render_buffer_t verts;  /* positions | normals | tint (drawn vertices), host-visible */
    VkDescriptorSet set;
    /* Blocks of RENDER_STALE_BLOCK drawn vertices whose positions or normals
     * changed since this slot was last recorded (one bit each, r->stale_words
     * words): only they are copied into `verts` (model.c). A vertex that
     * moved is marked in every slot, so each copy catches up when it is next
     * recorded, however many frames it missed. */
    uint64_t *stale;
    uint64_t tint_gen;      /* r->tint_gen last copied into verts */
    /* RENDER_OVERLAY_MAX_VERTICES render_overlay_vertex_t, host-visible,
     * made once at render_create (overlay.c). */
    render_buffer_t overlay;
    uint64_t overlay_gen;   /* r->overlay.gen last copied into overlay */
    uint32_t overlay_count; /* vertices in overlay as of overlay_gen */
    render_buffer_t layer_vbuf; /* the layer's triangles when this slot bakes it (host-visible) */
} render_slot_t;

/* Attachments shared by all frames (the render pass dependencies order
 * successive frames' writes): MSAA colour, depth and, headless, the
 * single-sample image that is resolved into and read back. */
typedef struct render_target {
    VkExtent2D extent;
    render_image_t msaa;     /* only when samples > 1 */
    render_image_t depth;
    render_image_t resolve;  /* headless only */
    VkFramebuffer framebuffer; /* headless only */
    render_buffer_t readback;  /* headless only: extent.width*height*4, host-visible */
    uint8_t *png_rgb;          /* headless only: scratch for PNG rows */
} render_target_t;

/* Per-swapchain-image resources (windowed). */
typedef struct render_swapchain {
    VkSurfaceKHR surface;
    VkSwapchainKHR swapchain;
    VkSurfaceFormatKHR format;
    VkPresentModeKHR present_mode;
    uint32_t image_count;
    VkImage *images;
    VkImageView *views;
    VkFramebuffer *framebuffers;
    VkSemaphore *render_done; /* per image: presentation waits on it */
    bool dirty;               /* recreate before the next frame */
} render_swapchain_t;

/* The 2D overlay (overlay.c): its pipeline, the coverage atlas and the CPU
 * copy of the triangles that each slot copies when it is next recorded. */
typedef struct render_overlay {
    VkDescriptorSetLayout set_layout;
    VkDescriptorPool desc_pool;
    VkDescriptorSet set;       /* binding 0: the atlas, or `white` without one */
    VkPipelineLayout layout;   /* the set + a vec2 push constant (target size) */
    VkPipeline pipeline;
    VkSampler sampler;         /* linear, clamp to edge */
    render_image_t white;      /* 1×1 R8 texel of 255: coverage 1 without an atlas */
    render_image_t atlas;      /* R8_UNORM, absent until render_set_overlay_atlas */
    render_overlay_vertex_t *verts; /* RENDER_OVERLAY_MAX_VERTICES, allocated once */
    uint32_t count;
    uint64_t gen;              /* bumped by every render_set_overlay */

    /* The cached layer (overlay_layer.c): the triangles that rarely change
     * (the control bar), baked into `layer` when they do and composited with
     * one quad per frame. */
    render_overlay_vertex_t *layer_verts; /* RENDER_OVERLAY_MAX_VERTICES: the layer's triangles now */
    render_overlay_vertex_t *baked_verts; /* RENDER_OVERLAY_MAX_VERTICES: what `layer` holds */
    uint32_t layer_count, baked_count;
    bool baked;                /* `layer` holds baked_verts for the current target size */
    int32_t layer_box[4];      /* x0, y0, x1, y1: pixels the layer covers (x1, y1 exclusive) */
    render_image_t layer;      /* R16G16B16A16_SFLOAT, premultiplied linear colour */
    VkExtent2D layer_extent;
    VkRenderPass layer_pass;
    VkFramebuffer layer_fb;
    VkPipeline bake_pipeline;  /* the overlay's shaders into `layer` */
    VkDescriptorSetLayout layer_set_layout;
    VkDescriptorPool layer_pool;
    VkDescriptorSet layer_set;
    VkPipelineLayout composite_layout;
    VkPipeline composite_pipeline; /* the layer over the frame */
} render_overlay_t;

/* A texture of the mesh (model.c): R8G8B8A8_SRGB with its mip chain. */
typedef struct render_texture {
    VkImage image;
    VkDeviceMemory mem;
    VkImageView view;
    uint32_t levels;
} render_texture_t;

/* Push constant of shaders/mesh.{vert,frag} (the material). */
typedef struct render_material_push {
    float base_color[4]; /* linear RGBA */
    float alpha_cutoff;
    float pad[3];
} render_material_push_t;

/* Pipeline variants of the mesh (pipeline.c): the specialisation constants
 * of shaders/mesh.* in the low bits, then the fixed-function state. */
enum {
    RENDER_KEY_TEXTURED = 1u << 0,
    RENDER_KEY_VCOLOR = 1u << 1,
    RENDER_KEY_TINT = 1u << 2,
    RENDER_KEY_UNLIT = 1u << 3,
    RENDER_KEY_MASK = 1u << 4,
    RENDER_KEY_BLEND = 1u << 5, /* also: blending on, depth write off */
    RENDER_KEY_CULL = 1u << 6,  /* back faces culled */
    RENDER_KEY_COUNT = 1u << 7,
};

/* One material as drawn: its descriptor set (texture + sampler), push
 * constant and pipeline key without the tint bit. */
typedef struct render_material_gpu {
    VkDescriptorSet set;
    render_material_push_t push;
    uint32_t key;
} render_material_gpu_t;

/* One draw: a run of the index buffer with one material. */
typedef struct render_draw {
    uint32_t first, count; /* in indices */
    uint32_t material;
} render_draw_t;

/* Uniform block of shaders/mesh.{vert,frag} (std140; only vec4/mat4 members
 * so the C layout matches without padding rules). */
typedef struct render_ubo {
    float mvp[16];
    float model[16];
    float normal[16];    /* inverse transpose of model's 3×3, in a mat4 */
    float light_dir[4];  /* world, unit, towards the light */
    float eye_pos[4];    /* world */
} render_ubo_t;

struct render {
    /* Configuration, resolved from render_desc_t in render_create. */
    bool headless;
    bool no_vsync;
    void *window;
    uint32_t width, height;        /* requested size */
    uint32_t samples_wanted;
    bool samples_auto;                /* samples not asked for: none on a CPU device */

    /* Context (vk_context.c). */
    VkInstance instance;
    VkDebugUtilsMessengerEXT messenger;
    bool validation;
    uint32_t validation_messages;
    VkPhysicalDevice phys;
    VkPhysicalDeviceProperties props;
    VkPhysicalDeviceMemoryProperties mem_props;
    VkDevice device;
    uint32_t queue_family;
    VkQueue queue;
    VkCommandPool cmd_pool;

    /* Formats and sample count chosen for the device. */
    VkFormat color_format;
    bool color_bgra;           /* byte order B,G,R,A */
    VkFormat depth_format;
    VkSampleCountFlagBits samples;

    /* Pipeline (pipeline.c). */
    VkRenderPass render_pass;
    VkDescriptorSetLayout set_layout;      /* set 0: the frame's uniforms */
    VkDescriptorSetLayout material_layout; /* set 1: the material's texture */
    VkDescriptorPool desc_pool;
    VkPipelineLayout pipeline_layout;
    VkPipeline pipelines[RENDER_KEY_COUNT]; /* made on demand (render__mesh_pipeline), kept until destroy */
    VkSampler samplers[3 * 3 * 2 * 2];      /* wrap s × wrap t × nearest × mipmaps, made on demand */
    render_texture_t white;                 /* 1×1 white: the texture of untextured materials */

    /* Targets. */
    render_target_t target;
    render_swapchain_t sc;

    /* Frames. */
    render_slot_t slots[RENDER_FRAMES_IN_FLIGHT];
    uint32_t slot_index;
    uint64_t frame_count;
    bool have_frame;           /* headless: something to read back */

    /* Capture (headless). */
    VkCommandBuffer capture_cmd;
    VkFence capture_fence;

    /* Mesh (model.c). Source vertices are the caller's (positions arrive in
     * their order); drawn vertices are what the GPU sees, each a copy of a
     * source vertex (a UV seam splits one source into several). */
    uint32_t nsrc, nv, nf;     /* source vertices, drawn vertices, triangles */
    uint32_t *src_of;          /* nv: source of each drawn vertex */
    float *src_pos;            /* nsrc×3: the positions last given */
    float *draw_pos, *draw_nrm;/* nv×3 each: what the slots copy */
    float *tint;               /* nv×4 */
    uint64_t tint_gen;
    bool tint_on;              /* some tint has a > 0: the TINT variants draw */
    bool plain;                /* render_set_plain */
    uint32_t *faces_src;       /* nf×3 in source vertices (normals) */
    mesh_normal_groups_t groups; /* smoothing groups of the source vertices (owned) */
    float *group_nrm;          /* groups.count×3 */
    mesh_normal_cache_t ncache;/* face cross products and CSRs of the incremental normals */
    uint32_t *moved;           /* nsrc: scratch of render_update_positions (the vertices that moved) */
    uint32_t *gd_offset, *gd;  /* CSR group -> its drawn vertices */
    uint32_t stale_words;      /* uint64_t words of each slot's stale map */
    render_buffer_t index_buf; /* device-local, faces sorted into draws */
    render_buffer_t static_buf;/* device-local: uv | colour of the drawn vertices (may be absent) */
    VkDeviceSize uv_offset, color_offset;
    bool has_uv, has_color;
    VkDeviceSize verts_normal_offset, verts_tint_offset;
    render_buffer_t dummy;     /* 64 zero bytes: streams a variant does not read (stride 0) */
    render_draw_t *draws;      /* opaque and mask first, then blended */
    uint32_t draw_count;
    render_material_gpu_t *mats;
    uint32_t mat_count;
    render_material_gpu_t plain_mat; /* white, opaque, lit (render_set_plain) */
    render_texture_t *textures;
    uint32_t texture_count;
    VkDescriptorPool mat_pool; /* the materials' sets, made with the mesh */

    /* 2D overlay (overlay.c). */
    render_overlay_t overlay;
};

/* vk_util.c */
const char *render__vk_result_string(VkResult res);
/* Logs and formats "CALL failed: VK_ERROR_X (-n) [context]" into d; returns MT_ERR_VULKAN. */
int render__vk_fail(mt_diag_t *d, const char *call, VkResult res, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* vk_context.c: instance, messenger, physical device, device, queue, command pool. */
int render__context_create(render_t *r, const char *device_pref, const char *pref_origin,
                           mt_diag_t *d);
void render__context_destroy(render_t *r);
/* render_pin.c: in sanitizer builds, remembers the loaded modules before the
 * loader runs, then marks those it opened meanwhile (driver, layers) never to
 * be unloaded, so LeakSanitizer sees the driver's state at exit (why: the
 * file). No-ops otherwise. Not thread-safe (called by render__context_create). */
void render__pin_snapshot(void);
void render__pin_new_modules(void);
/* Picks colour/depth formats and the sample count (needs r->phys; windowed
 * also needs r->sc.surface). */
int render__choose_formats(render_t *r, mt_diag_t *d);

/* buffers.c */
int render__memory_type(const render_t *r, uint32_t type_bits, VkMemoryPropertyFlags required,
                        VkMemoryPropertyFlags preferred);
int render__buffer_create(render_t *r, VkDeviceSize size, VkBufferUsageFlags usage,
                          bool host_visible, render_buffer_t *b, const char *what, mt_diag_t *d);
void render__buffer_destroy(render_t *r, render_buffer_t *b);
/* Copies `size` bytes into a device-local buffer through a staging buffer and
 * waits (load-time only). */
/* Copies `size` bytes of `data` into a staging buffer, records `record`
 * (the copy out of `staging` and its barriers) into a one-time command
 * buffer, submits it and waits (load time only). `label` names it in errors. */
int render__staged_upload(render_t *r, const void *data, VkDeviceSize size, const char *label,
                          void (*record)(VkCommandBuffer cmd, VkBuffer staging, void *user), void *user,
                          mt_diag_t *d);
int render__buffer_upload(render_t *r, render_buffer_t *dst, const void *data, VkDeviceSize size,
                          mt_diag_t *d);
/* Per-slot buffers and descriptor sets that do not depend on the mesh. */
int render__slots_create(render_t *r, mt_diag_t *d);
void render__slots_destroy(render_t *r);

/* model.c: the mesh's buffers, textures and materials; the per-frame copy
 * into a slot and the draw calls. */
void render__model_release(render_t *r);
/* After the slot's fence: copies what changed since the slot was last recorded. */
void render__model_upload(render_t *r, render_slot_t *s);
/* Inside the render pass: binds and draws every material's range. */
void render__model_record(render_t *r, render_slot_t *s);
/* The 1×1 white texture (render_create). */
int render__white_create(render_t *r, mt_diag_t *d);
void render__textures_destroy(render_t *r, render_texture_t *t, uint32_t n);

/* offscreen.c */
int render__image_create(render_t *r, VkExtent2D extent, VkFormat format,
                         VkSampleCountFlagBits samples, VkImageUsageFlags usage,
                         VkImageAspectFlags aspect, render_image_t *img, const char *what,
                         mt_diag_t *d);
void render__image_destroy(render_t *r, render_image_t *img);
/* MSAA colour + depth of `extent`, plus (headless) the resolve image,
 * framebuffer, readback buffer and PNG scratch. */
int render__target_create(render_t *r, VkExtent2D extent, mt_diag_t *d);
void render__target_destroy(render_t *r);

/* pipeline.c */
int render__pipeline_create(render_t *r, mt_diag_t *d);
void render__pipeline_destroy(render_t *r);
/* The mesh pipeline of variant `key` (RENDER_KEY_*), made the first time. */
int render__mesh_pipeline(render_t *r, uint32_t key, VkPipeline *out, mt_diag_t *d);
/* The sampler of a material's wrap modes and filters, made the first time. */
int render__sampler(render_t *r, uint8_t wrap_s, uint8_t wrap_t, bool nearest, bool mipmaps, VkSampler *out,
                    mt_diag_t *d);
/* A shader module from embedded SPIR-V (`name` for messages). */
/* What differs between the renderer's graphics pipelines (mesh, overlay);
 * everything else is shared: triangle lists, no culling, the render pass's
 * sample count, dynamic viewport and scissor. */
typedef struct render_pipeline_desc {
    const char *label;                         /* for error messages */
    const unsigned char *vert, *frag;          /* SPIR-V */
    unsigned long vert_size, frag_size;
    const char *vert_name, *frag_name;
    const VkPipelineVertexInputStateCreateInfo *vertex_input;
    bool depth;                                /* depth test (LESS); written unless blending */
    bool blend;                                /* straight-alpha "over" */
    bool premultiplied;                        /* with blend: premultiplied "over" (ONE, ONE_MINUS_SRC_ALPHA) */
    bool cull;                                 /* back faces culled */
    VkRenderPass pass;                         /* VK_NULL_HANDLE: the frame's render pass */
    VkSampleCountFlagBits samples;             /* 0: the frame's sample count */
    const VkSpecializationInfo *spec;          /* both stages; may be NULL */
    VkPipelineLayout layout;
} render_pipeline_desc_t;

/* Creates the pipeline (the shader modules live only while it is made).
 * Returns 0 or MT_ERR_VULKAN with `d` naming the call and the label. */
int render__graphics_pipeline(render_t *r, const render_pipeline_desc_t *pd, VkPipeline *out, mt_diag_t *d);

int render__shader_module(render_t *r, const unsigned char *code, unsigned long size,
                          const char *name, VkShaderModule *out, mt_diag_t *d);

/* overlay.c: pipeline, sampler, white texel, per-slot vertex buffers and the
 * CPU vertex array (needs the render pass and the slots). */
int render__overlay_create(render_t *r, mt_diag_t *d);
void render__overlay_destroy(render_t *r);
/* Inside the render pass, after the mesh: copies the overlay into slot `s`
 * when it changed since the slot was last recorded (the caller has waited
 * for the slot's fence), then records its draw. */
void render__overlay_record(render_t *r, render_slot_t *s);

/* The overlay's pipeline for `pass` (VK_NULL_HANDLE: the frame's) at `samples` (0: the frame's). */
int render__overlay_pipeline(render_t *r, VkRenderPass pass, VkSampleCountFlagBits samples, const char *label,
                             VkPipeline *out, mt_diag_t *d);

/* overlay_layer.c: the cached layer. Create/destroy mirror each other (after
 * the overlay's pipeline layout and atlas set exist). */
int render__layer_create(render_t *r, mt_diag_t *d);
void render__layer_destroy(render_t *r);
/* Before the frame's render pass: bakes the layer when its triangles (or the
 * target size) changed. Returns 0 or MT_ERR_VULKAN / MT_ERR_NOMEM (the layer
 * is then not drawn). */
int render__layer_prepare(render_t *r, render_slot_t *s);
/* Inside the render pass, after the overlay: the layer's quad. */
void render__layer_record(render_t *r, render_slot_t *s);

/* swapchain.c (windowed; without MT_HAVE_GLFW these report MT_ERR_UNSUPPORTED). */
/* Instance extensions the window system needs (static array, count in *n). */
int render__window_instance_extensions(const char *const **names, uint32_t *n, mt_diag_t *d);
int render__surface_create(render_t *r, mt_diag_t *d);
void render__surface_destroy(render_t *r);
/* Whether queue family `qf` of `phys` can present to the surface. */
bool render__surface_can_present(render_t *r, VkPhysicalDevice phys, uint32_t qf);
int render__surface_pick_format(render_t *r, mt_diag_t *d);
/* Creates (or recreates, reusing the old swapchain) the swapchain, its views,
 * framebuffers, per-image semaphores and the shared attachments. A zero
 * window size leaves the swapchain absent and returns 0 (render_frame skips). */
int render__swapchain_build(render_t *r, mt_diag_t *d);
void render__swapchain_destroy(render_t *r);

/* capture.c */
int render__capture_create(render_t *r, mt_diag_t *d);
void render__capture_destroy(render_t *r);

/* Embedded SPIR-V (shaders/meson.build). */
extern const unsigned char mt_shader_mesh_vert[];
extern const unsigned long mt_shader_mesh_vert_size;
extern const unsigned char mt_shader_mesh_frag[];
extern const unsigned long mt_shader_mesh_frag_size;
extern const unsigned char mt_shader_overlay_vert[];
extern const unsigned long mt_shader_overlay_vert_size;
extern const unsigned char mt_shader_overlay_frag[];
extern const unsigned long mt_shader_overlay_frag_size;
extern const unsigned char mt_shader_overlay_layer_vert[];
extern const unsigned long mt_shader_overlay_layer_vert_size;
extern const unsigned char mt_shader_overlay_layer_frag[];
extern const unsigned long mt_shader_overlay_layer_frag_size;

#endif
