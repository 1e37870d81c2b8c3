/* `morphtable bench ...`: the benchmarks (JSON on --json) and the dispatcher main.c calls. */
#ifndef MT_BENCH_BENCH_H
#define MT_BENCH_BENCH_H

#include <stdbool.h>
#include <stdint.h>

/* argv[0] = "bench"; picks the benchmark by name and returns the exit status (DESIGN §8). */
int bench_main(int argc, char **argv);

/* Each benchmark prints a table (or JSON with `json`) on stdout and returns an exit status.
 * `runs` is the number of repetitions whose median is reported. */
int bench_partition(bool json, uint32_t runs);                     /* bench_partition.c */
/* bench_deform.c; only_rois: NULL, or comma-separated ROI sizes of its cases (1000, 10000, 45000, 100000). */
int bench_deform(bool json, uint32_t runs, const char *only_solver, const char *only_rois);
int bench_volume(bool json, uint32_t runs);                        /* bench_volume.c */
int bench_export(bool json, uint32_t runs);                        /* bench_export.c */
/* `bench frame` parses its own options (--size, --sizes, --frames, --save): argv as bench_main's. */
int bench_frame(int argc, char **argv);                            /* bench_frame.c */

#endif
