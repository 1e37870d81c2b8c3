/* Public API of the Vulkan renderer: a shaded mesh, headless (offscreen, PNG) or in a window. */
#ifndef MT_RENDER_RENDER_H
#define MT_RENDER_RENDER_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "core/error.h"
#include "core/vmath.h"

/* Conventions (see also core/vmath.h): right-handed world, column-major
 * matrices, positions "n×3" floats, triangles "m×3" uint32 counter-clockwise
 * seen from outside. Colours given to this module (clear colour, per-vertex
 * colours) are display (sRGB-encoded) values in [0,1], i.e. exactly the bytes
 * a PNG capture shows for an unlit surface; the renderer linearises them and
 * shades in linear light into an sRGB target.
 *
 * Threads: a render_t is used from one thread (the frame loop); none of the
 * functions below are thread-safe on the same render_t, and distinct render_t
 * objects share nothing but the Vulkan loader. */

typedef struct render render_t;

/* Creation descriptor. Zero-initialise it: every zero field means "default",
 * and the defaults are resolved in one place (render_create). */
typedef struct render_desc {
    /* Size of the offscreen target (headless) or the initial swapchain extent
     * (windowed, where the window's framebuffer size wins). 0: 1280×800. */
    uint32_t width, height;
    /* true: render into an offscreen image and allow render_capture_*; no
     * window, no surface, no GLFW needed. false: `window` must be set. */
    bool headless;
    /* MSAA sample count wanted: 0 = default (the environment variable
     * MORPHTABLE_SAMPLES, else 4 on a GPU and 1 on a CPU device such as
     * lavapipe, where 4x costs more than the whole frame budget), 1 = off. Rounded down to
     * the largest count that the device supports for both the colour and the
     * depth attachment; render_samples() tells what was used. */
    uint32_t samples;
    /* Enables VK_LAYER_KHRONOS_validation (with synchronization validation
     * where the layer offers VK_EXT_validation_features) and a messenger that
     * counts messages (render_validation_message_count). Also switched on by
     * the environment variable MORPHTABLE_VALIDATION=1. When the layer is not
     * installed the renderer still starts, logs a warning, and
     * render_validation_enabled() returns false. */
    bool enable_validation;
    /* Which physical device: NULL means the environment variable
     * MORPHTABLE_DEVICE, and when that is unset too, the best device
     * (discrete GPU > integrated > virtual > CPU). A string selects:
     * "gpu" (the best non-CPU device), "cpu" (e.g. lavapipe), a decimal index
     * in enumeration order, or a case-insensitive substring of deviceName
     * ("llvmpipe", "nvidia"). No match: MT_ERR_NODEVICE and a message
     * listing the devices that exist. */
    const char *device;
    /* Windowed path: the GLFWwindow* to present into (the caller created it
     * with GLFW_CLIENT_API = GLFW_NO_API and keeps it alive until
     * render_destroy). Ignored when headless. Builds without GLFW report
     * MT_ERR_UNSUPPORTED for the windowed path. */
    void *window;
    /* Presentation: false (default) = FIFO (vsync, always available);
     * true = MAILBOX or IMMEDIATE when the surface offers it. */
    bool no_vsync;
} render_desc_t;

/* Everything a frame needs besides the mesh. */
typedef struct render_view {
    mat4_t model;      /* model -> world */
    mat4_t view;       /* world -> view (camera looks down -z) */
    mat4_t proj;       /* view -> Vulkan clip (m4_perspective) */
    vec3_t light_dir;  /* world-space direction *towards* the key light; need not be unit */
    float clear_rgb[3]; /* background, sRGB display values */
} render_view_t;

/* Creates the instance, picks the device, builds the target (offscreen image
 * or swapchain) and the mesh pipeline. On failure returns a negative MT_ERR_*
 * (MT_ERR_NODEVICE, MT_ERR_VULKAN, MT_ERR_UNSUPPORTED, MT_ERR_INVALID,
 * MT_ERR_NOMEM), leaves *out NULL and fills `d` (may be NULL) with one line
 * naming the failed call or the problem. */
int render_create(const render_desc_t *desc, render_t **out, mt_diag_t *d);

/* Waits for the GPU to go idle and destroys everything; NULL-safe, sets *r = NULL. */
void render_destroy(render_t **r);

/* A mesh as it is drawn: its appearance (mesh_appearance_t: materials,
 * images, colours) on split vertices (mesh_split_t), whose positions come
 * every frame from `source_count` source vertices (the mesh's own). Zero the
 * struct; NULL / 0 fields mean "none". Everything is copied. */
typedef struct render_mesh_desc {
    const float *positions;          /* source_count×3: the first frame's positions */
    uint32_t source_count;
    const uint32_t *source;          /* vertex_count: source of each drawn vertex; NULL: identity (vertex_count = source_count) */
    uint32_t vertex_count;           /* drawn vertices (0: source_count) */
    const uint32_t *faces;           /* face_count×3 drawn-vertex indices, counter-clockwise */
    uint32_t face_count;
    const float *uv;                 /* vertex_count×2 texture coordinates (top-left origin), NULL: none */
    const float *color;              /* source_count×4 linear RGBA vertex colours, NULL: white */
    const uint32_t *normal_group;    /* source_count: vertices of one group share a normal (mesh_normal_groups_t); NULL: each its own */
    uint32_t group_count;
    const uint32_t *face_material;   /* face_count indices < material_count, NULL: all 0 */
    const struct mesh_material *materials; /* mesh/mesh.h; 0 materials: white, opaque, lit */
    uint32_t material_count;
    const struct mesh_image *images; /* what materials[].image indexes (mesh_image_t, rgba used) */
    uint32_t image_count;
    /* The mesh is closed and faces outwards (mesh_topology_outward_closed):
     * its back faces can never be seen, so they are culled (a large part of
     * lavapipe's triangle cost). Single-sided materials (double_sided false,
     * glTF's default) are culled whatever this says. */
    bool outward_closed;
} render_mesh_desc_t;

/* Uploads a new mesh (see render_mesh_desc_t): vertex and index buffers, the
 * textures (sRGB, with mipmaps made in linear light), the materials' samplers
 * and pipelines; computes the normals, clears the tint. Opaque and masked
 * triangles are drawn in an order for the vertex cache (mesh/vcache.h) and
 * the drawn vertices renumbered by first use (render_slot_vertices gives the
 * mapping); blended ones in the caller's order. Waits for frames in
 * flight, so it belongs to load time, not to the per-frame path. A desc with
 * no faces clears the mesh (frames then only clear the background). Returns
 * 0, MT_ERR_INVALID (an index out of range, a missing array; `d` names the
 * field), MT_ERR_LIMIT, MT_ERR_NOMEM or MT_ERR_VULKAN; on failure the previous
 * mesh is gone and nothing is drawn. An image larger than the device allows
 * is drawn from a smaller mip level. */
int render_set_mesh_desc(render_t *r, const render_mesh_desc_t *desc, mt_diag_t *d);

/* A loaded mesh as the app draws it: its appearance on split vertices
 * (mesh_split_build), smoothing groups over its topology `t`
 * (mesh_normal_groups_build), back faces culled when the closed mesh faces
 * outwards (mesh_topology_outward_closed); `positions` (vertex_count×3) are
 * the first frame's. Returns what render_set_mesh_desc returns. */
struct mesh;
struct mesh_topology;
int render_set_model(render_t *r, const struct mesh *m, const struct mesh_topology *t, const float *positions,
                     mt_diag_t *d);

/* render_set_mesh_desc with `nv` positions (nv×3) and `nf` triangles (nf×3,
 * every index < nv), no appearance, no culling. nv = nf = 0 clears. Returns
 * 0, MT_ERR_INVALID (NULL arrays, an index out of range), MT_ERR_LIMIT,
 * MT_ERR_NOMEM or MT_ERR_VULKAN. */
int render_set_mesh(render_t *r, const float *positions, const uint32_t *faces, uint32_t nv,
                    uint32_t nf);

/* Per-frame path: new positions (source_count×3, the mesh's own vertices).
 * Only what moved costs: the vertices whose position changed are found by
 * comparing with the last positions given (so every writer is caught), the
 * normals of the smoothing groups around them are recomputed on the CPU
 * from cached face cross products (bit-identical to a full recomputation),
 * and each frame in flight copies the blocks of drawn vertices that changed
 * since it was last recorded (after its fence), so nothing stalls and
 * nothing is allocated. Returns 0 or MT_ERR_USAGE (no mesh). */
int render_update_positions(render_t *r, const float *positions);

/* The tint over the appearance (part colours, the ROI highlight): per source
 * vertex RGBA, rgb sRGB display values, a in [0,1] how much of the tint
 * replaces the surface colour (1: the tint alone; 0: the model as it is, so
 * a texture shows through a partial tint). NULL clears it. Same no-stall,
 * no-allocation path as render_update_positions. */
int render_set_tint(render_t *r, const float *rgba);

/* Tint with a = 1 everywhere (nv×3 sRGB values in [0,1]); NULL clears the
 * tint, so the model shows as it is (white without an appearance). */
int render_set_colors(render_t *r, const float *rgb);

/* true: draw the plain model (white clay, lit, no textures, no vertex
 * colours, no transparency) instead of its materials; the tint still shows.
 * Takes effect at the next frame. */
void render_set_plain(render_t *r, bool plain);

/* The 2D overlay (handle circles, the widget, the controls and their text),
 * drawn over the shaded mesh in the same frame, without depth test, alpha
 * blended in linear light. Triangles (3 vertices each) in pixels of the
 * current target size, from the top-left, y down. */
typedef struct render_overlay_vertex {
    float x, y;      /* pixels from the top-left of the target, y down */
    float u, v;      /* font atlas coordinates in [0,1]; u < 0: a solid colour (no atlas) */
    uint8_t rgba[4]; /* sRGB display values, straight (not premultiplied) alpha */
} render_overlay_vertex_t;

#define RENDER_OVERLAY_MAX_VERTICES 98304u

/* Load time: the one-channel coverage atlas the overlay samples (text glyphs;
 * linear filtering, clamped). `alpha` is width*height bytes, rows top to
 * bottom (v = 0 is the top row); it is copied, and replaces any earlier
 * atlas. Waits for frames in flight. Returns 0, MT_ERR_INVALID (NULL alpha,
 * a zero size), MT_ERR_LIMIT (beyond the device's image size), MT_ERR_NOMEM
 * or MT_ERR_VULKAN; on failure the previous atlas (or none) stays in use.
 * Without an atlas, textured vertices sample coverage 1. */
int render_set_overlay_atlas(render_t *r, const uint8_t *alpha, uint32_t width, uint32_t height,
                             mt_diag_t *d);
/* Per frame: the overlay triangles drawn by the next render_frame calls
 * (copied, so `v` may be reused at once; count 0 draws nothing). Same
 * no-stall, no-allocation path as render_update_positions. Returns 0,
 * MT_ERR_INVALID (NULL with count > 0, count not a multiple of 3) or
 * MT_ERR_LIMIT (count > RENDER_OVERLAY_MAX_VERTICES); after an error the
 * overlay is cleared and nothing is drawn. */
int render_set_overlay(render_t *r, const render_overlay_vertex_t *v, uint32_t count);

/* The same, with the triangles from vertex `layer_first` on (a multiple of
 * 3, <= count) drawn as a cached layer on top: they are baked into an image
 * only when they change (byte for byte) and composited with one quad every
 * frame. For what rarely changes, such as the control bar: on lavapipe every
 * blended pixel costs, and the bar's overlapping shapes and glyph quads cost
 * several times one quad over it. Same errors as render_set_overlay. */
int render_set_overlay_split(render_t *r, const render_overlay_vertex_t *v, uint32_t count, uint32_t layer_first);

/* Records and submits one frame. Windowed: acquires a swapchain image,
 * presents it, and recreates the swapchain on VK_ERROR_OUT_OF_DATE_KHR or
 * VK_SUBOPTIMAL_KHR (a frame that could not be acquired is skipped and 0 is
 * returned; a minimised window skips frames too). Returns 0, MT_ERR_INVALID
 * (NULL view) or MT_ERR_VULKAN (device lost etc., with a logged message). */
int render_frame(render_t *r, const render_view_t *view);

/* Headless only: reads back the last rendered frame (waits for it). `rgba`
 * receives width*height*4 bytes, rows top to bottom, `stride` bytes apart
 * (0 = width*4), alpha forced to 255. Returns 0, MT_ERR_USAGE (windowed, or
 * no frame rendered yet), MT_ERR_INVALID or MT_ERR_VULKAN. */
int render_capture_rgba(render_t *r, uint8_t *rgba, size_t stride, mt_diag_t *d);

/* Headless only: writes the last rendered frame as an RGB PNG. The file is
 * written to a temporary name in the same folder and renamed over `path`, so
 * a failure never leaves a partial file. Returns 0, MT_ERR_USAGE, MT_ERR_IO
 * (with the path and errno text in `d`) or MT_ERR_VULKAN. */
int render_capture_png(render_t *r, const char *path, mt_diag_t *d);

/* Changes the target size. Headless: recreates the offscreen images now.
 * Windowed: the swapchain is recreated before the next frame (the window's
 * framebuffer size wins where the surface dictates it); 0×0 (minimised)
 * pauses rendering. Returns 0, MT_ERR_RANGE (beyond device limits) or
 * MT_ERR_VULKAN. */
int render_resize(render_t *r, uint32_t width, uint32_t height);

/* Current target size in pixels (0×0 while a window is minimised). */
void render_size(const render_t *r, uint32_t *width, uint32_t *height);
/* The MSAA sample count in use (1 = no MSAA). */
uint32_t render_samples(const render_t *r);
/* deviceName of the selected physical device; valid until render_destroy. */
const char *render_device_name(const render_t *r);
/* true when the selected device is a CPU implementation (lavapipe). */
bool render_device_is_cpu(const render_t *r);
/* Whether the validation layer is active, and how many warnings/errors it
 * (or the loader) reported through the debug messenger since creation. */
bool render_validation_enabled(const render_t *r);
uint32_t render_validation_message_count(const render_t *r);
/* Frames submitted since creation. */
uint64_t render_frame_count(const render_t *r);
/* Frames in flight: each owns a copy of the drawn vertices' streams. */
uint32_t render_frames_in_flight(void);
/* The positions and normals (drawn vertices × 3 floats each, in the
 * renderer's drawn order) that frame slot `slot` holds: what the GPU read
 * when that slot was last drawn; `source` (may be NULL) the source vertex of
 * each drawn one. For tests of the per-frame update against a full one; the
 * slot is rewritten when next recorded. Returns the drawn vertex count, 0
 * (all NULL) without a mesh or for a bad slot. */
uint32_t render_slot_vertices(const render_t *r, uint32_t slot, const float **positions, const float **normals,
                              const uint32_t **source);

/* Pure helper (no Vulkan): a camera that frames the axis-aligned box
 * [bmin,bmax]. The eye looks at the box centre from the direction given by
 * `yaw` (radians about +y, 0 = from +z) and `pitch` (radians, positive =
 * from above, clamped to ±89°), with a 35° vertical field of view, just far
 * enough that all eight box corners project within `fill` (0 → 0.9) of the
 * screen's half-extents. Sets v->model = identity, v->view, v->proj (near
 * and far keep one bounding radius of margin so a deformed part is not
 * clipped), a key light from the upper left and a neutral dark background. */
void render_view_frame_bbox(render_view_t *v, const float bmin[3], const float bmax[3],
                            uint32_t width, uint32_t height, float yaw, float pitch,
                            float fill);

/* The default view of a model with +y up whose front faces -z (Spot):
 * a three-quarter view from the front right, slightly above. */
void render_view_default(render_view_t *v, const float bmin[3], const float bmax[3],
                         uint32_t width, uint32_t height);
/* The same for a model whose front faces +z when `front_pz` (glTF's convention). */
void render_view_default_facing(render_view_t *v, const float bmin[3], const float bmax[3], uint32_t width,
                                uint32_t height, bool front_pz);
/* Pure helper: moves the picture of `v` into the rows [top_px, height −
 * bottom_px) of a target `height` pixels tall (e.g. above a control bar),
 * scaled uniformly by the free fraction and centred horizontally, by
 * pre-multiplying v->proj. Insets covering 90% of the height or more, or
 * negative ones, leave `v` as it is. */
void render_view_inset(render_view_t *v, uint32_t height, float top_px, float bottom_px);

#endif
