/* `morphtable solvers [--json] [--solver-plugin PATH]`: the built-in solvers and every plugin found, with where it is, its ABI and whether it loads. */
#include "cli/cli.h"

#include "core/json.h"
#include "solver/registry.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static const char solvers_usage[] = "usage: morphtable solvers [--json] [--solver-plugin PATH ...]";

/* One line of the listing. Plugins are loaded only in child processes
 * (solver_probe), so a broken or crashing one is a line, never a crash. */
typedef struct entry {
    solver_source_t source;
    char path[SOLVER_PATH_MAX];  /* "" for built-ins */
    solver_probe_t probe;        /* built-ins: filled from the table, error 0 */
    bool available;              /* --solver NAME selects this one */
    char note[SOLVER_PATH_MAX + 64]; /* why a loaded plugin is not available (shadowed) */
} entry_t;

typedef struct listing {
    entry_t *e;
    uint32_t count, cap;
} listing_t;

static entry_t *listing_add(listing_t *l)
{
    if (l->count == l->cap) {
        uint32_t cap = l->cap ? 2 * l->cap : 16;
        entry_t *grown = realloc(l->e, sizeof *grown * cap);
        if (!grown)
            return NULL;
        l->e = grown, l->cap = cap;
    }
    entry_t *e = &l->e[l->count++];
    memset(e, 0, sizeof *e);
    return e;
}

/* The entry that `--solver name` reaches first, among those listed so far. */
static const entry_t *first_with_name(const listing_t *l, const char *name)
{
    for (uint32_t i = 0; i < l->count; i++)
        if (l->e[i].available && !strcmp(l->e[i].probe.name, name))
            return &l->e[i];
    return NULL;
}

/* Probes `path` and adds it; marks it shadowed when an earlier entry takes its name. */
static int add_plugin(listing_t *l, solver_source_t source, const char *path, const char *expect_name)
{
    entry_t *e = listing_add(l);
    if (!e)
        return MT_ERR_NOMEM;
    e->source = source;
    snprintf(e->path, sizeof e->path, "%s", path);
    solver_probe(path, expect_name, &e->probe);
    if (e->probe.error)
        return 0;
    const entry_t *first = first_with_name(l, e->probe.name);
    if (first)
        snprintf(e->note, sizeof e->note, "shadowed by %s", first->path[0] ? first->path : "the built-in solver");
    else
        e->available = true;
    return 0;
}

/* Every *.so of every search folder, in search order. */
static int add_installed(listing_t *l, const solver_dir_t *dirs, uint32_t nd, char dir_error[][512])
{
    for (uint32_t i = 0; i < nd; i++) {
        char **paths = NULL;
        uint32_t count = 0;
        mt_diag_t d = {{0}};
        if (solver_dir_scan(dirs[i].path, &paths, &count, &d) != 0) {
            snprintf(dir_error[i], 512, "%s", d.msg);
            continue;
        }
        for (uint32_t k = 0; k < count; k++) {
            /* An installed plugin is NAME.so for its solver NAME: that is how
             * --solver NAME finds it without loading anything else. */
            const char *base = strrchr(paths[k], '/') + 1;
            char stem[SOLVER_NAME_MAX + 2] = "";
            size_t n = strlen(base) - 3;
            if (n <= SOLVER_NAME_MAX)
                memcpy(stem, base, n), stem[n] = 0;
            if (solver_name_valid(stem)) {
                if (add_plugin(l, dirs[i].source, paths[k], stem)) {
                    solver_paths_free(paths, count);
                    return MT_ERR_NOMEM;
                }
                continue;
            }
            entry_t *e = listing_add(l);
            if (!e) {
                solver_paths_free(paths, count);
                return MT_ERR_NOMEM;
            }
            e->source = dirs[i].source;
            snprintf(e->path, sizeof e->path, "%s", paths[k]);
            e->probe.error = MT_ERR_FORMAT;
            snprintf(e->probe.message, sizeof e->probe.message,
                     "solver plugin %.300s: not loaded: an installed plugin's file is NAME.so for its solver NAME "
                     "(1..%u characters of A-Z a-z 0-9 . _ -)",
                     paths[k], SOLVER_NAME_MAX);
        }
        solver_paths_free(paths, count);
    }
    return 0;
}

static bool dir_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

static void print_json(const listing_t *l, const solver_dir_t *dirs, uint32_t nd, char dir_error[][512])
{
    json_writer_t w;
    json_init(&w, stdout);
    json_begin_object(&w);
    json_key(&w, "abi_version");
    json_int(&w, MT_SOLVER_ABI_VERSION);
    json_key(&w, "default");
    json_string(&w, SOLVER_DEFAULT_NAME);
    json_key(&w, "search_path");
    json_begin_array(&w);
    for (uint32_t i = 0; i < nd; i++) {
        json_begin_object(&w);
        json_key(&w, "path");
        json_string(&w, dirs[i].path);
        json_key(&w, "source");
        json_string(&w, solver_source_name(dirs[i].source));
        json_key(&w, "exists");
        json_bool(&w, dir_exists(dirs[i].path));
        json_key(&w, "error");
        if (dir_error[i][0])
            json_string(&w, dir_error[i]);
        else
            json_null(&w);
        json_end_object(&w);
    }
    json_end_array(&w);
    json_key(&w, "solvers");
    json_begin_array(&w);
    for (uint32_t i = 0; i < l->count; i++) {
        const entry_t *e = &l->e[i];
        const solver_probe_t *p = &e->probe;
        bool builtin = e->source == SOLVER_SOURCE_BUILTIN;
        json_begin_object(&w);
        json_key(&w, "name");
        if (p->name[0])
            json_string(&w, p->name);
        else
            json_null(&w);
        json_key(&w, "kind");
        json_string(&w, builtin ? "built-in" : "plugin");
        json_key(&w, "source");
        json_string(&w, solver_source_name(e->source));
        json_key(&w, "path");
        if (builtin)
            json_null(&w);
        else
            json_string(&w, e->path);
        json_key(&w, "abi_version");
        if (p->abi_version)
            json_int(&w, p->abi_version);
        else
            json_null(&w);
        json_key(&w, "loaded");
        json_bool(&w, p->error == 0);
        json_key(&w, "available");
        json_bool(&w, e->available);
        json_key(&w, "default");
        json_bool(&w, builtin && !strcmp(p->name, SOLVER_DEFAULT_NAME));
        json_key(&w, "description");
        if (p->error == 0)
            json_string(&w, p->description);
        else
            json_null(&w);
        json_key(&w, "error");
        if (p->error)
            json_string(&w, p->message);
        else if (e->note[0])
            json_string(&w, e->note);
        else
            json_null(&w);
        json_end_object(&w);
    }
    json_end_array(&w);
    json_end_object(&w);
    fputc('\n', stdout);
}

static void print_text(const listing_t *l, const solver_dir_t *dirs, uint32_t nd, char dir_error[][512])
{
    printf("Solvers (solver ABI %u; `--solver NAME` picks one, docs/solver-mods.md):\n", MT_SOLVER_ABI_VERSION);
    for (uint32_t i = 0; i < l->count; i++) {
        const entry_t *e = &l->e[i];
        const solver_probe_t *p = &e->probe;
        char where[64];
        if (e->source == SOLVER_SOURCE_BUILTIN)
            snprintf(where, sizeof where, "built-in%s", !strcmp(p->name, SOLVER_DEFAULT_NAME) ? " (default)" : "");
        else
            snprintf(where, sizeof where, "%s plugin%s", solver_source_name(e->source),
                     p->error ? ", broken" : e->available ? "" : ", shadowed");
        if (p->error) {
            printf("  %-15s %-22s %s\n", p->name[0] ? p->name : "-", where, p->message);
            continue;
        }
        printf("  %-15s %-22s %s\n", p->name, where, p->description);
        if (e->source != SOLVER_SOURCE_BUILTIN)
            printf("  %-15s %-22s %s%s%s\n", "", "", e->path, e->note[0] ? ": " : "", e->note);
    }
    printf("Search path:");
    for (uint32_t i = 0; i < nd; i++)
        printf("%s %s (%s%s%s)", i ? "," : "", dirs[i].path, solver_source_name(dirs[i].source),
               dir_exists(dirs[i].path) ? "" : ", not there", dir_error[i][0] ? ", unreadable" : "");
    printf("\n");
}

int cmd_solvers(int argc, char **argv)
{
    bool json = false;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--json"))
            json = true;
        else if (!strcmp(a, "--solver-plugin") && i + 1 < argc && argv[i + 1][0])
            i++;
        else if (!strncmp(a, "--solver-plugin=", 16) && a[16])
            continue;
        else if (!strcmp(a, "--solver-plugin") || !strcmp(a, "--solver-plugin="))
            return cli_fail(MT_EXIT_USAGE, "solvers: --solver-plugin needs a PATH (%s)", solvers_usage);
        else
            return cli_fail(MT_EXIT_USAGE, "solvers: unknown option or argument '%s' (%s)", a, solvers_usage);
    }

    listing_t l = {0};
    int status = MT_EXIT_OK;
    for (uint32_t i = 0; i < solver_count(); i++) {
        const mt_solver_vtable_t *vt = solver_at(i);
        entry_t *e = listing_add(&l);
        if (!e)
            goto nomem;
        e->source = SOLVER_SOURCE_BUILTIN;
        e->available = true;
        e->probe.abi_version = vt->abi_version;
        snprintf(e->probe.name, sizeof e->probe.name, "%s", vt->name);
        snprintf(e->probe.description, sizeof e->probe.description, "%s", vt->description ? vt->description : "");
    }
    /* Command-line plugins come before the installed ones: solver_resolve
     * finds a loaded solver before it looks in the folders. */
    for (int i = 1; i < argc; i++) {
        const char *path = !strcmp(argv[i], "--solver-plugin") ? argv[++i]
                           : !strncmp(argv[i], "--solver-plugin=", 16) ? argv[i] + 16
                                                                        : NULL;
        if (!path)
            continue;
        if (add_plugin(&l, SOLVER_SOURCE_COMMAND_LINE, path, NULL))
            goto nomem;
        if (l.e[l.count - 1].probe.error && status == MT_EXIT_OK)
            status = MT_EXIT_INPUT; /* the file the user named does not load: said at the end */
    }
    solver_dir_t dirs[SOLVER_SEARCH_DIRS] = {0};
    uint32_t nd = solver_search_path(dirs);
    char dir_error[SOLVER_SEARCH_DIRS][512] = {{0}};
    if (add_installed(&l, dirs, nd, dir_error))
        goto nomem;
    if (json)
        print_json(&l, dirs, nd, dir_error);
    else
        print_text(&l, dirs, nd, dir_error);
    for (uint32_t i = 0; i < l.count && status != MT_EXIT_OK; i++)
        if (l.e[i].source == SOLVER_SOURCE_COMMAND_LINE && l.e[i].probe.error) {
            cli_fail(status, "solvers: %s", l.e[i].probe.message);
            break;
        }
    free(l.e);
    return status;
nomem:
    free(l.e);
    return cli_fail(MT_EXIT_INPUT, "solvers: out of memory");
}
