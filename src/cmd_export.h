/* `morphtable export` and `morphtable bench export`: the entry points main.c and cmd_bench.c dispatch to. */
#ifndef MT_CMD_EXPORT_H
#define MT_CMD_EXPORT_H

#include <stdbool.h>
#include <stdint.h>

/* argv[0] = "export"; returns the exit status (DESIGN §8). */
int cmd_export(int argc, char **argv);
/* `bench export` (src/bench_export.c). */
int bench_export(bool json, uint32_t runs);

#endif
