/* reach_frames: bench deform's arap-reach case (the drags, then N frames) for instruction counts and bit-for-bit pose checks. */
/*
 * Why a program of its own: bench deform times a frame, but on a loaded
 * machine only an instruction count is stable, and a change that should
 * keep the poses needs them compared to the bit. This runs exactly bench
 * deform's ROI case (the armadillo ball, 1 or 4 handles, its three drags of
 * DRAG_STEPS frames, then `frames` of its moving-target frames) and writes
 * the final pose (G of the last iterate, in doubles, by ROI vertex so that
 * a renumbering of the unknowns does not move it) to a file. The cost of
 * a frame's iteration, as docs/deformation.md measures it:
 *
 *   valgrind --tool=callgrind --toggle-collect=reach_solve \
 *       build/tools/reach_frames 10000 4 20 /tmp/a.bin   (and 120 frames)
 *
 * the difference over 100 frames. Usage: reach_frames ROI HANDLES FRAMES [OUT]
 * from the repository root (the mesh is ../shared/assets/scale/armadillo.obj).
 */
#include "bench/bench_deform_case.h"
#include "mesh/io.h"
#include "solver/arap_reach_internal.h"
#include "solver/registry.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int main(int argc, char **argv)
{
    if (argc < 4) {
        fprintf(stderr, "usage: reach_frames ROI HANDLES FRAMES [OUT]\n");
        return 2;
    }
    uint32_t target = (uint32_t)strtoul(argv[1], NULL, 10), handles = (uint32_t)strtoul(argv[2], NULL, 10);
    uint32_t frames = (uint32_t)strtoul(argv[3], NULL, 10);
    const char *path = "../shared/assets/scale/armadillo.obj";
    mesh_t m;
    mesh_topology_t t;
    mt_diag_t d = {{0}};
    if (handles < 1 || handles > 4 || mesh_load(path, &m, &d) || mesh_topology_build(&m, &t)) {
        fprintf(stderr, "reach_frames: %s: %s\n", path, d.msg[0] ? d.msg : "bad arguments or topology");
        return 1;
    }
    bench_roi_t r;
    uint32_t centre = bench_central_vertex(&t, m.positions);
    if (bench_roi_build(&t, m.positions, centre, target, mesh_bbox_diagonal(m.positions, m.vertex_count), &r) ||
        bench_roi_set_handles(&r, handles)) {
        fprintf(stderr, "reach_frames: no ball of %u with %u handles\n", target, handles);
        return 1;
    }
    const mt_solver_vtable_t *vt = solver_find("arap-reach");
    mt_solver_options_t opt = {.threads = 1};
    void *s = NULL;
    char err[512] = "";
    float *out = malloc(sizeof(float) * 3 * r.roi.n);
    if (!vt || !out || vt->bind(&r.roi.view, &opt, &s, err, sizeof err)) {
        fprintf(stderr, "reach_frames: bind: %s\n", err);
        return 1;
    }
    float drags[DRAG_COUNT][4][3], prev[12] = {0}, tr[12];
    bench_drag_set(&r, drags);
    for (int dg = 0; dg < DRAG_COUNT; dg++) {
        for (int step = 1; step <= DRAG_STEPS; step++) {
            for (uint32_t h = 0; h < handles; h++)
                for (int c = 0; c < 3; c++)
                    tr[3 * h + c] = prev[3 * h + c] + (drags[dg][h][c] - prev[3 * h + c]) * (float)step / DRAG_STEPS;
            if (vt->solve(s, tr, out, err, sizeof err))
                return fprintf(stderr, "reach_frames: solve: %s\n", err), 1;
        }
        memcpy(prev, tr, sizeof prev);
    }
    for (uint32_t f = 0; f < frames; f++) {
        bench_frame_targets(f, handles, r.drag_unit, tr);
        if (vt->solve(s, tr, out, err, sizeof err))
            return fprintf(stderr, "reach_frames: solve: %s\n", err), 1;
    }
    /* The pose in doubles by ROI vertex: G of the last iterate for the unknowns. */
    const reach_state_t *st = s;
    double *pose = calloc(3 * (size_t)st->n, sizeof(double));
    double sum = 0.0;
    for (uint32_t i = 0; pose && i < st->n; i++) {
        uint32_t row = st->sys.free_index[i];
        for (int q = 0; q < 3 && row != UINT32_MAX; q++)
            sum += pose[3 * (size_t)i + q] = st->b[(size_t)q * st->nu + row];
    }
    printf("reach_frames: ROI %u, %u handles, %u frames: %u unknowns, %u clusters, %u faces, %u columns of C, pose sum %.17g\n",
           r.roi.n, handles, frames, st->nu, st->mp.m, st->vol.face_count, st->nc, sum);
    if (argc > 4 && pose) {
        FILE *fp = fopen(argv[4], "wb");
        if (!fp || fwrite(pose, sizeof(double), 3 * (size_t)st->n, fp) != 3 * (size_t)st->n || fclose(fp))
            return fprintf(stderr, "reach_frames: %s: cannot write\n", argv[4]), 1;
    }
    free(pose);
    vt->release(s);
    free(out);
    bench_roi_free(&r);
    mesh_topology_free(&t);
    mesh_free(&m);
    return 0;
}
