/* `morphtable bench partition|deform|volume|frame|export [--json] [--runs N]`: picks the benchmark and parses the shared options. */
#include "bench/bench.h"

#include "cli/cli.h"
#include "solver/registry.h"

#include <stdio.h>
#include <string.h>

int bench_main(int argc, char **argv)
{
    for (int i = 1; i < argc; i++)
        if (!strcmp(argv[i], "frame") && strcmp(argv[i - 1], "--runs") && strcmp(argv[i - 1], "--solver"))
            return bench_frame(argc, argv);
    const char *what = NULL;
    bool json = false;
    uint32_t runs = 3;
    const char *solver = NULL, *rois = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--json"))
            json = true;
        else if (!strcmp(argv[i], "--runs") && i + 1 < argc) {
            if (!cli_parse_u32(argv[++i], 1, 64, &runs))
                return cli_fail(MT_EXIT_USAGE, "bench: --runs '%s': expected 1..64", argv[i]);
        } else if (!strcmp(argv[i], "--solver") && i + 1 < argc) {
            solver = argv[++i]; /* bench deform: only this solver */
        } else if (!strcmp(argv[i], "--rois") && i + 1 < argc) {
            rois = argv[++i]; /* bench deform: only these ROI sizes */
        } else if (!strcmp(argv[i], "--solver-plugin") && i + 1 < argc) {
            i++; /* loaded below, before the benchmark runs */
        } else if (!strncmp(argv[i], "--solver-plugin=", 16)) {
            continue;
        } else if (argv[i][0] == '-')
            return cli_fail(MT_EXIT_USAGE, "bench: unknown option '%s'", argv[i]);
        else if (what)
            return cli_fail(MT_EXIT_USAGE, "bench: more than one benchmark named");
        else
            what = argv[i];
    }
    if (!what)
        return cli_fail(MT_EXIT_USAGE, "bench: name a benchmark: partition, deform, volume or frame");
    if (!strcmp(what, "partition"))
        return bench_partition(json, runs);
    if (!strcmp(what, "deform")) {
        mt_diag_t d = {{0}};
        int err = solver_load_plugins_from_args(argc, argv, 1, &d);
        int rc = err < 0 ? cli_fail(err == MT_ERR_USAGE ? MT_EXIT_USAGE : MT_EXIT_INPUT, "bench deform: %s", d.msg)
                         : bench_deform(json, runs, solver, rois);
        solver_unload_all();
        return rc;
    }
    if (!strcmp(what, "export"))
        return bench_export(json, runs);
    if (!strcmp(what, "volume"))
        return bench_volume(json, runs);
    return cli_fail(MT_EXIT_USAGE, "bench: unknown benchmark '%s' (partition, deform, volume, frame)", what);
}
