/* `morphtable info MODEL [--json]`: counts, topology, volume, bounding box and appearance of a mesh file. */
#include "cli/cli.h"

#include "core/clock.h"
#include "core/json.h"
#include "mesh/io.h"
#include "mesh/mesh.h"

#include <stdio.h>
#include <string.h>

static void print_json(const char *path, const mesh_t *m, const mesh_topology_t *t, double volume,
                       const float lo[3], const float hi[3], double seconds)
{
    json_writer_t w;
    json_init(&w, stdout);
    json_begin_object(&w);
    json_key(&w, "model");
    json_string(&w, path);
    json_key(&w, "vertices");
    json_int(&w, m->vertex_count);
    json_key(&w, "welded_vertices");
    json_int(&w, t->welded_count);
    json_key(&w, "faces");
    json_int(&w, m->face_count);
    json_key(&w, "components");
    json_int(&w, t->component_count);
    json_key(&w, "boundary_edges");
    json_int(&w, t->boundary_edge_count);
    json_key(&w, "nonmanifold_edges");
    json_int(&w, t->nonmanifold_edge_count);
    json_key(&w, "degenerate_faces");
    json_int(&w, t->degenerate_face_count);
    json_key(&w, "unreferenced_vertices");
    json_int(&w, t->unreferenced_count);
    json_key(&w, "closed");
    json_bool(&w, mesh_topology_closed(t));
    json_key(&w, "volume");
    json_double(&w, volume);
    json_key(&w, "bbox");
    json_begin_array(&w);
    json_float_array(&w, lo, 3);
    json_float_array(&w, hi, 3);
    json_end_array(&w);
    json_key(&w, "load_seconds");
    json_double(&w, seconds);
    /* What the model looks like as authored (issue 15). */
    const mesh_appearance_t *a = &m->look;
    json_key(&w, "appearance");
    json_begin_object(&w);
    json_key(&w, "texcoords");
    json_bool(&w, a->face_uv != NULL);
    json_key(&w, "colors");
    json_bool(&w, a->color != NULL);
    json_key(&w, "materials");
    json_int(&w, a->material_count);
    json_key(&w, "images");
    json_begin_array(&w);
    for (uint32_t i = 0; i < a->image_count; i++) {
        json_begin_object(&w);
        json_key(&w, "name");
        json_string(&w, a->images[i].name);
        json_key(&w, "size");
        json_u32_array(&w, (uint32_t[2]){a->images[i].width, a->images[i].height}, 2);
        json_end_object(&w);
    }
    json_end_array(&w);
    json_key(&w, "warning");
    if (a->warning[0])
        json_string(&w, a->warning);
    else
        json_null(&w);
    json_end_object(&w);
    json_end_object(&w);
    fputc('\n', stdout);
}

static void print_text(const char *path, const mesh_t *m, const mesh_topology_t *t, double volume,
                       const float lo[3], const float hi[3], double seconds)
{
    bool closed = mesh_topology_closed(t);
    char safe[4 * 4096 + 1];
    printf("model               %s\n", cli_safe(path, safe, sizeof safe));
    printf("vertices            %u\n", m->vertex_count);
    printf("welded vertices     %u\n", t->welded_count);
    printf("faces               %u\n", m->face_count);
    printf("components          %u\n", t->component_count);
    printf("boundary edges      %u\n", t->boundary_edge_count);
    printf("non-manifold edges  %u\n", t->nonmanifold_edge_count);
    if (t->degenerate_face_count)
        printf("degenerate faces    %u\n", t->degenerate_face_count);
    if (t->unreferenced_count)
        printf("unreferenced verts  %u\n", t->unreferenced_count);
    printf("closed              %s\n", closed ? "yes" : "no");
    printf("volume              %.9g%s\n", volume, closed ? "" : "  (open mesh: not an enclosed volume)");
    printf("bbox                [%.9g, %.9g, %.9g] .. [%.9g, %.9g, %.9g]\n", (double)lo[0],
           (double)lo[1], (double)lo[2], (double)hi[0], (double)hi[1], (double)hi[2]);
    printf("load time           %.4f s\n", seconds);
    const mesh_appearance_t *a = &m->look;
    printf("appearance          %s texture coordinates, %s vertex colours, %u material%s, %u image%s\n",
           a->face_uv ? "with" : "no", a->color ? "with" : "no", a->material_count,
           a->material_count == 1 ? "" : "s", a->image_count, a->image_count == 1 ? "" : "s");
    for (uint32_t i = 0; i < a->material_count; i++) {
        const mesh_material_t *mt = &a->materials[i];
        static const char *const modes[] = {"opaque", "mask", "blend"};
        printf("  material %-8u  %s: base colour %.3g %.3g %.3g %.3g%s%s, %s%s\n", i, mt->name,
               (double)mt->base_color[0], (double)mt->base_color[1], (double)mt->base_color[2],
               (double)mt->base_color[3], mt->image >= 0 ? " x image " : "",
               mt->image >= 0 ? a->images[mt->image].name : "", modes[mt->alpha_mode % 3], mt->unlit ? ", unlit" : "");
    }
    for (uint32_t i = 0; i < a->image_count; i++)
        printf("  image %-11u  %s, %ux%u\n", i, a->images[i].name, a->images[i].width, a->images[i].height);
    if (a->warning[0])
        printf("warning             %s\n", a->warning);
}

int cmd_info(int argc, char **argv)
{
    const char *path = NULL;
    bool json = false;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--json"))
            json = true;
        else if (argv[i][0] == '-' && argv[i][1])
            return cli_fail(MT_EXIT_USAGE, "info: unknown option '%s' (usage: morphtable info MODEL [--json])", argv[i]);
        else if (path)
            return cli_fail(MT_EXIT_USAGE, "info: more than one MODEL given ('%s' and '%s')", path, argv[i]);
        else
            path = argv[i];
    }
    if (!path)
        return cli_fail(MT_EXIT_USAGE, "info: missing MODEL (usage: morphtable info MODEL [--json])");

    mesh_t m = {0};
    mt_diag_t d = {{0}};
    double t0 = mt_now();
    int err = mesh_load(path, &m, &d);
    double seconds = mt_now() - t0;
    if (err)
        return cli_fail(MT_EXIT_INPUT, "%s", d.msg);

    mesh_topology_t topo = {0};
    err = mesh_topology_build(&m, &topo);
    if (err) {
        mesh_free(&m);
        return cli_fail(MT_EXIT_INPUT, "%s: cannot build topology: %s", path, mt_strerror(err));
    }
    float lo[3], hi[3];
    mesh_bbox(m.positions, m.vertex_count, lo, hi);
    double volume = mesh_signed_volume(m.positions, m.faces, m.face_count);
    if (json)
        print_json(path, &m, &topo, volume, lo, hi, seconds);
    else
        print_text(path, &m, &topo, volume, lo, hi, seconds);
    mesh_topology_free(&topo);
    mesh_free(&m);
    return fflush(stdout) == 0 ? MT_EXIT_OK : MT_EXIT_INPUT;
}
