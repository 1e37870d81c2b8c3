/* Command-line tools (batch subcommands), the exit statuses and the small argument helpers they share. */
#ifndef MT_CLI_CLI_H
#define MT_CLI_CLI_H

#include "solver/solver_abi.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Exit statuses of the command-line contract (DESIGN §8). */
enum {
    MT_EXIT_OK = 0,
    MT_EXIT_INPUT = 1, /* bad input: a broken file, a failed device, a failed write */
    MT_EXIT_USAGE = 2, /* wrong usage: unknown flag, missing argument, unknown subcommand */
};

/* Each tool takes argv with argv[0] = the subcommand name and returns an exit status. */
int cmd_info(int argc, char **argv);
int cmd_partition(int argc, char **argv);
int cmd_deform(int argc, char **argv);
int cmd_export(int argc, char **argv);
int cmd_solvers(int argc, char **argv);

/* Prints "morphtable: <message>" to stderr (one line, through mt_sanitize, so
 * a quoted file name or value cannot reach the terminal raw) and returns
 * `status`. Under systemd the line carries the priority <3> (error). */
int cli_fail(int status, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* The same line for a warning or a note that does not end the command (<4>). */
void cli_note(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* `s` sanitised into `buf` (mt_sanitize), for text output on stdout that
 * quotes input (a file name in `info`): returns buf. */
const char *cli_safe(const char *s, char *buf, size_t size);

/* One option with a value, as "--name VALUE" or "--name=VALUE". Returns 0
 * when argv[*i] is not `name`; 1 with *value set (and *i moved past a
 * separate VALUE) when it is; -1 when it is `name` with no value. A separate
 * VALUE that starts with '-' is taken only for a `numeric` option, and only
 * when it looks like a number ("-1", "-.5"), so "--tolerance -1" reaches the
 * range check and "--out --json" is still a missing value. */
int cli_option(int argc, char **argv, int *i, const char *name, bool numeric, const char **value);

/* The solver a command runs with (the app, deform): loads every
 * `--solver-plugin PATH` of argv[1..] in order (solver_load_plugins_from_args),
 * then picks `name` (--solver NAME: built in, loaded, or an installed plugin
 * loaded now -- solver_resolve), else the last plugin loaded, else the
 * default. On failure prints one line, prefixed "WHO: " when `who` is set, and
 * returns its exit status: MT_EXIT_USAGE for a --solver-plugin without PATH or
 * an unknown name, MT_EXIT_INPUT for a plugin that does not load (missing,
 * not a plugin, another ABI). The plugins stay loaded until solver_unload_all.
 * Main thread, start-up only. */
int cli_select_solver(int argc, char **argv, const char *name, const char *who, const mt_solver_vtable_t **out);

/* Median of n values (sorts v in place); 0 for n = 0. For benchmarks. */
double cli_median(double *v, uint32_t n);

/* Parses "WxH" with 1 <= W,H <= 16384. */
bool cli_parse_size(const char *s, uint32_t *w, uint32_t *h);
/* Parses a whole decimal unsigned integer within [lo, hi]. */
bool cli_parse_u32(const char *s, uint32_t lo, uint32_t hi, uint32_t *out);

#endif
