/* The solver registry: a constant table of built-ins, a fixed table of dlopen'ed plugins, and the checked bind/solve calls. */
#include "solver/registry.h"
#include "solver/registry_private.h"

#include "solver/arap.h"
#include "solver/arap_reach.h"
#include "solver/laplacian.h"
#include "solver/laplacian_rot.h"

#include <dlfcn.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

/* Built-ins are reached through their accessor functions, not stored
 * pointers, so the table is constant data and needs no registration step:
 * solver_find works from any thread at any time for them. */
typedef const mt_solver_vtable_t *(*builtin_fn)(void);
static const builtin_fn builtins[] = {solver_laplacian, solver_laplacian_rot, solver_arap, solver_arap_reach};
#define BUILTIN_COUNT ((uint32_t)(sizeof builtins / sizeof builtins[0]))

typedef struct plugin {
    void *handle;                  /* dlopen handle, closed by solver_unload_all */
    const mt_solver_vtable_t *vt;  /* lives inside the plugin's image */
    char path[SOLVER_PATH_MAX];    /* as given to solver_load_plugin */
} plugin_t;

/* Written only by the main thread at start-up and exit (see registry.h). */
static plugin_t plugins[SOLVER_MAX_PLUGINS];
static uint32_t plugin_count;

uint32_t solver_count(void)
{
    return BUILTIN_COUNT + plugin_count;
}

const mt_solver_vtable_t *solver_at(uint32_t i)
{
    if (i < BUILTIN_COUNT)
        return builtins[i]();
    if (i - BUILTIN_COUNT < plugin_count)
        return plugins[i - BUILTIN_COUNT].vt;
    return NULL;
}

static const plugin_t *plugin_of(const mt_solver_vtable_t *vt)
{
    for (uint32_t i = 0; vt && i < plugin_count; i++)
        if (plugins[i].vt == vt)
            return &plugins[i];
    return NULL;
}

bool solver_is_plugin(const mt_solver_vtable_t *vt)
{
    return plugin_of(vt) != NULL;
}

const char *solver_plugin_path(const mt_solver_vtable_t *vt)
{
    const plugin_t *p = plugin_of(vt);
    return p ? p->path : NULL;
}

const mt_solver_vtable_t *solver_find(const char *name)
{
    if (!name || !*name)
        return NULL;
    for (uint32_t i = 0; i < solver_count(); i++) {
        const mt_solver_vtable_t *vt = solver_at(i);
        if (vt && vt->name && !strcmp(vt->name, name))
            return vt;
    }
    return NULL;
}

size_t solver_list(char *buf, size_t len)
{
    if (!buf)
        len = 0;
    size_t total = 0;
    for (uint32_t i = 0; i < solver_count(); i++) {
        size_t at = total < len ? total : len;
        int k = snprintf(len ? buf + at : NULL, len - at, "%s%s", i ? ", " : "", solver_at(i)->name);
        total += k > 0 ? (size_t)k : 0;
    }
    if (len && total == 0)
        buf[0] = 0;
    if (total >= len && len >= 4)
        memcpy(buf + len - 4, "...", 4); /* cut, and say so */
    return total;
}

/* Names are command-line words, file names (NAME.so) and appear in comma
 * lists: keep them plain, and never a path. */
bool solver_name_valid(const char *name)
{
    size_t n = 0;
    for (; name && name[n]; n++) {
        char c = name[n];
        if (n >= SOLVER_NAME_MAX ||
            !((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
              c == '_' || c == '.'))
            return false;
    }
    return n > 0;
}

int solver_vtable_check(const mt_solver_vtable_t *vt, const char *what, mt_diag_t *d)
{
    if (!what)
        what = "solver";
    if (!vt)
        return mt_diag_set(d, MT_ERR_FORMAT, "%s: no vtable", what);
    /* abi_version is the first member in every ABI version, so reading it is
     * safe whatever the plugin was built against; nothing else is read before
     * it matches. */
    if (vt->abi_version != MT_SOLVER_ABI_VERSION)
        return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                           "%s was built for solver ABI %u, this morphtable speaks %u "
                           "(rebuild it against this version's solver_abi.h)",
                           what, (unsigned)vt->abi_version, (unsigned)MT_SOLVER_ABI_VERSION);
    if (!solver_name_valid(vt->name))
        return mt_diag_set(d, MT_ERR_FORMAT,
                           "%s: the solver name must be 1..%u characters of [A-Za-z0-9._-]%s%.64s%s", what,
                           SOLVER_NAME_MAX, vt->name ? " (got '" : " (got none", vt->name ? vt->name : "",
                           vt->name ? "')" : ")");
    const char *missing = !vt->bind ? "bind" : !vt->solve ? "solve" : !vt->release ? "release" : NULL;
    if (missing)
        return mt_diag_set(d, MT_ERR_FORMAT, "%s: solver '%s' has no %s function (bind, solve and release are required)",
                           what, vt->name, missing);
    return 0;
}

/* dlopen searches the library path for a bare file name; a user who types
 * "--solver-plugin mod.so" means the file here. */
static void plugin_open_path(const char *path, char *buf, size_t len)
{
    snprintf(buf, len, "%s%s", strchr(path, '/') ? "" : "./", path);
}

int solver__load_plugin(const char *path, const char *expect_name, const mt_solver_vtable_t **out,
                        uint32_t *abi_seen, mt_diag_t *d)
{
    if (out)
        *out = NULL;
    if (abi_seen)
        *abi_seen = 0;
    if (!path || !*path)
        return mt_diag_set(d, MT_ERR_INVALID, "solver plugin: no path given");
    char what[320];
    snprintf(what, sizeof what, "solver plugin %.300s", path);
    if (plugin_count >= SOLVER_MAX_PLUGINS)
        return mt_diag_set(d, MT_ERR_LIMIT, "%s: %u plugins are loaded already, the most this build takes", what,
                           SOLVER_MAX_PLUGINS);

    struct stat st;
    if (stat(path, &st) != 0) {
        int e = errno;
        return mt_diag_set(d, e == ENOENT || e == ENOTDIR ? MT_ERR_NOENT : MT_ERR_IO, "%s: %s", what,
                           strerror(e));
    }
    if (!S_ISREG(st.st_mode))
        return mt_diag_set(d, MT_ERR_FORMAT, "%s: not a regular file (expected a shared object, .so)", what);

    char open_path[SOLVER_PATH_MAX];
    if (strlen(path) + 3 > sizeof open_path)
        return mt_diag_set(d, MT_ERR_RANGE, "%s: path longer than %zu bytes", what, sizeof open_path - 3);
    plugin_open_path(path, open_path, sizeof open_path);
    dlerror(); /* clear a stale error */
    void *h = dlopen(open_path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        const char *why = dlerror();
        return mt_diag_set(d, MT_ERR_FORMAT, "%s: cannot be loaded as a shared object: %s", what,
                           why ? why : "unknown dynamic loader error");
    }

    int err;
    dlerror();
    void *sym = dlsym(h, MT_SOLVER_ENTRY_SYMBOL);
    const char *sym_err = dlerror();
    if (!sym || sym_err) {
        err = mt_diag_set(d, MT_ERR_FORMAT, "%s: does not export %s() (is it a morphtable solver plugin?)", what,
                          MT_SOLVER_ENTRY_SYMBOL);
        goto fail_close;
    }
    /* POSIX guarantees that a dlsym result converts to a function pointer;
     * ISO C does not, so go through memcpy rather than a cast. */
    mt_solver_entry_fn entry;
    memcpy(&entry, &sym, sizeof entry);
    const mt_solver_vtable_t *vt = entry(MT_SOLVER_ABI_VERSION);
    if (!vt) {
        err = mt_diag_set(d, MT_ERR_UNSUPPORTED,
                          "%s: %s(%u) returned no solver (it does not serve solver ABI %u; built for another version?)",
                          what, MT_SOLVER_ENTRY_SYMBOL, (unsigned)MT_SOLVER_ABI_VERSION,
                          (unsigned)MT_SOLVER_ABI_VERSION);
        goto fail_close;
    }
    if (abi_seen)
        *abi_seen = vt->abi_version; /* the first member in every ABI version */
    if ((err = solver_vtable_check(vt, what, d)))
        goto fail_close;
    if (expect_name && strcmp(vt->name, expect_name) != 0) {
        err = mt_diag_set(d, MT_ERR_FORMAT,
                          "%s: its solver is called '%s', not '%.64s' (an installed plugin's file is named after "
                          "its solver: %s.so)",
                          what, vt->name, expect_name, vt->name);
        goto fail_close;
    }

    for (uint32_t i = 0; i < BUILTIN_COUNT; i++)
        if (!strcmp(builtins[i]()->name, vt->name)) {
            err = mt_diag_set(d, MT_ERR_INVALID,
                              "%s: solver name '%s' is taken by a built-in solver (give the plugin another name)", what,
                              vt->name);
            goto fail_close;
        }
    for (uint32_t i = 0; i < plugin_count; i++)
        if (plugins[i].vt == vt || !strcmp(plugins[i].vt->name, vt->name)) {
            err = mt_diag_set(d, MT_ERR_INVALID, "%s: solver name '%s' is taken by the plugin loaded from %.300s",
                              what, vt->name, plugins[i].path);
            goto fail_close;
        }

    plugin_t *p = &plugins[plugin_count++];
    p->handle = h;
    p->vt = vt;
    snprintf(p->path, sizeof p->path, "%s", path);
    if (out)
        *out = vt;
    return 0;

fail_close:
    /* Loading the same file twice gives the same handle with a second
     * reference: this dlclose drops only the reference taken here. */
    dlclose(h);
    return err;
}

int solver_load_plugin(const char *path, const mt_solver_vtable_t **out, mt_diag_t *d)
{
    return solver__load_plugin(path, NULL, out, NULL, d);
}

int solver_load_plugins_from_args(int argc, char **argv, int first, mt_diag_t *d)
{
    static const char flag[] = "--solver-plugin";
    const size_t flag_len = sizeof flag - 1;
    int loaded = 0;
    for (int i = first < 0 ? 0 : first; i < argc; i++) {
        const char *a = argv[i], *path = NULL;
        if (!strcmp(a, flag)) {
            if (i + 1 >= argc || !argv[i + 1][0])
                return mt_diag_set(d, MT_ERR_USAGE, "--solver-plugin needs a PATH (a solver plugin, .so)");
            path = argv[++i];
        } else if (!strncmp(a, flag, flag_len) && a[flag_len] == '=') {
            path = a + flag_len + 1;
            if (!*path)
                return mt_diag_set(d, MT_ERR_USAGE, "--solver-plugin needs a PATH (a solver plugin, .so)");
        } else {
            continue;
        }
        int err = solver_load_plugin(path, NULL, d);
        if (err)
            return err;
        loaded++;
    }
    return loaded;
}

void solver_unload_all(void)
{
    while (plugin_count) {
        plugin_t *p = &plugins[--plugin_count];
        void *h = p->handle;
        *p = (plugin_t){0};
        dlclose(h);
    }
}

/* ---- checked calls --------------------------------------------------------- */

/* Quiet NaNs with payloads no arithmetic produces (x86 makes 0xffc00000), so
 * "never written" and "computed as NaN" are told apart, bit for bit. */
#define RESULT_UNWRITTEN 0x7fc0feedu
#define RESULT_GUARD 0x7fc0beefu

static void fill_bits(float *v, size_t count, uint32_t bits)
{
    for (size_t i = 0; i < count; i++)
        memcpy(&v[i], &bits, sizeof bits);
}

static bool has_bits(const float *v, uint32_t bits)
{
    uint32_t u;
    memcpy(&u, v, sizeof u);
    return u == bits;
}

/* A built-in's own MT_ERR_* code passes through; anything a plugin returns is
 * just "it failed" (its codes are its own). */
static int solver_error_code(const mt_solver_vtable_t *vt, int rc)
{
    return !solver_is_plugin(vt) && rc < 0 && strcmp(mt_err_name(rc), "UNKNOWN") != 0 ? rc : MT_ERR_INVALID;
}

int solver_bind_checked(const mt_solver_vtable_t *vt, const mt_solver_roi_t *roi, const mt_solver_options_t *opt,
                        void **state, mt_diag_t *d)
{
    if (!vt || !roi || !state)
        return mt_diag_set(d, MT_ERR_INVALID, "solver bind: NULL argument");
    char why[256] = "";
    void *s = NULL;
    int rc = vt->bind(roi, opt, &s, why, sizeof why);
    if (rc != 0) {
        /* The ABI says a failed bind leaves nothing behind; never release
         * what it may have left in s (it could be freed already). */
        *state = NULL;
        return mt_diag_set(d, solver_error_code(vt, rc), "solver '%s' cannot bind an ROI of %u vertices (%u handles): %s",
                           vt->name, roi->n, roi->handle_count, why[0] ? why : "no reason given");
    }
    *state = s;
    return 0;
}

int solver_solve_checked(const mt_solver_vtable_t *vt, void *state, uint32_t n, const float *t, float *out,
                         mt_diag_t *d)
{
    if (!vt || !out)
        return mt_diag_set(d, MT_ERR_INVALID, "solver solve: NULL argument");
    const size_t m = 3 * (size_t)n;
    const bool untrusted = solver_is_plugin(vt);
    if (untrusted) {
        fill_bits(out, m, RESULT_UNWRITTEN);
        fill_bits(out + m, SOLVER_RESULT_GUARD, RESULT_GUARD);
    }
    char why[256] = "";
    int rc = vt->solve(state, t, out, why, sizeof why);
    if (rc != 0)
        return mt_diag_set(d, solver_error_code(vt, rc), "solver '%s' failed to solve an ROI of %u vertices: %s",
                           vt->name, n, why[0] ? why : "no reason given");
    if (untrusted)
        for (size_t i = 0; i < SOLVER_RESULT_GUARD; i++)
            if (!has_bits(out + m + i, RESULT_GUARD))
                return mt_diag_set(d, MT_ERR_RANGE,
                                   "solver '%s' wrote past the end of its result: more than %u×3 floats for an ROI "
                                   "of %u vertices",
                                   vt->name, n, n);
    for (size_t i = 0; i < m; i++) {
        if (isfinite(out[i]))
            continue;
        if (untrusted && has_bits(out + i, RESULT_UNWRITTEN))
            return mt_diag_set(d, MT_ERR_RANGE,
                               "solver '%s' left vertex %zu of %u unwritten (its result is shorter than %u×3 floats)",
                               vt->name, i / 3, n, n);
        return mt_diag_set(d, MT_ERR_INVALID, "solver '%s' returned a non-finite position for vertex %zu of %u (%g)",
                           vt->name, i / 3, n, (double)out[i]);
    }
    return 0;
}
