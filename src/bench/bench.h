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
int bench_deform(bool json, uint32_t runs, const char *only_solver); /* bench_deform.c */
int bench_volume(bool json, uint32_t runs);                        /* bench_volume.c */
int bench_export(bool json, uint32_t runs);                        /* bench_export.c */
/* `bench frame` parses its own options (--size, --sizes, --frames, --save): argv as bench_main's. */
int bench_frame(int argc, char **argv);                            /* bench_frame.c */

#endif
