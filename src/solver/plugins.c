/* Installed solver plugins: the search folders, NAME.so by name, folder listings, and loading a plugin in a child process to see what it is. */
#include "solver/registry.h"
#include "solver/registry_private.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

/* $prefix/$libdir/morphtable/solvers, from meson.build (mt_solver_dir). */
#ifndef MT_SOLVER_SYSTEM_DIR
#error "MT_SOLVER_SYSTEM_DIR is set by meson.build"
#endif

const char *solver_source_name(solver_source_t s)
{
    switch (s) {
    case SOLVER_SOURCE_BUILTIN:
        return "built-in";
    case SOLVER_SOURCE_COMMAND_LINE:
        return "command line";
    case SOLVER_SOURCE_USER:
        return "user";
    case SOLVER_SOURCE_SYSTEM:
        return "system";
    }
    return "unknown";
}

uint32_t solver_search_path(solver_dir_t dirs[SOLVER_SEARCH_DIRS])
{
    uint32_t n = 0;
    const char *xdg = getenv("XDG_DATA_HOME"), *home = getenv("HOME");
    /* The XDG base directory spec: a relative XDG_DATA_HOME is invalid and
     * ignored, as an unset one. */
    int k = 0;
    if (xdg && xdg[0] == '/')
        k = snprintf(dirs[0].path, sizeof dirs[0].path, "%.4000s/morphtable/solvers", xdg);
    else if (home && home[0] == '/')
        k = snprintf(dirs[0].path, sizeof dirs[0].path, "%.4000s/.local/share/morphtable/solvers", home);
    if (k > 0)
        dirs[n++].source = SOLVER_SOURCE_USER;
    snprintf(dirs[n].path, sizeof dirs[n].path, "%s", MT_SOLVER_SYSTEM_DIR);
    dirs[n++].source = SOLVER_SOURCE_SYSTEM;
    return n;
}

/* A regular file, or a link to one. */
static bool is_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

bool solver_installed_file(const char *name, char path[SOLVER_PATH_MAX])
{
    if (!solver_name_valid(name))
        return false;
    solver_dir_t dirs[SOLVER_SEARCH_DIRS] = {0};
    uint32_t nd = solver_search_path(dirs);
    for (uint32_t i = 0; i < nd; i++) {
        int k = snprintf(path, SOLVER_PATH_MAX, "%s/%s.so", dirs[i].path, name);
        if (k > 0 && (size_t)k < SOLVER_PATH_MAX && is_file(path))
            return true;
    }
    path[0] = 0;
    return false;
}

/* ", a, b" of the installed names (file stems) for the unknown-name message. */
static void installed_names(char *buf, size_t len)
{
    buf[0] = 0;
    size_t at = 0;
    solver_dir_t dirs[SOLVER_SEARCH_DIRS] = {0};
    uint32_t nd = solver_search_path(dirs);
    for (uint32_t i = 0; i < nd; i++) {
        char **paths = NULL;
        uint32_t count = 0;
        if (solver_dir_scan(dirs[i].path, &paths, &count, NULL) != 0)
            continue;
        for (uint32_t k = 0; k < count && at < len; k++) {
            const char *base = strrchr(paths[k], '/') + 1;
            int w = snprintf(buf + at, len - at, "%s%.*s", at ? ", " : "", (int)(strlen(base) - 3), base);
            at += w > 0 ? (size_t)w : 0;
        }
        solver_paths_free(paths, count);
    }
}

int solver_resolve(const char *name, const mt_solver_vtable_t **out, mt_diag_t *d)
{
    *out = NULL;
    if (!name)
        name = SOLVER_DEFAULT_NAME;
    const mt_solver_vtable_t *vt = solver_find(name);
    if (vt) {
        *out = vt;
        return 0;
    }
    if (!solver_name_valid(name))
        return mt_diag_set(d, MT_ERR_USAGE, "solver name '%.80s': expected 1..%u characters of [A-Za-z0-9._-]",
                           name, SOLVER_NAME_MAX);
    char path[SOLVER_PATH_MAX];
    if (solver_installed_file(name, path))
        return solver__load_plugin(path, name, out, NULL, d);
    char known[512], installed[512];
    solver_list(known, sizeof known);
    installed_names(installed, sizeof installed);
    solver_dir_t dirs[SOLVER_SEARCH_DIRS] = {0};
    uint32_t nd = solver_search_path(dirs);
    return mt_diag_set(d, MT_ERR_NOENT,
                       "unknown solver '%s' (available: %s%s%s; a plugin is installed as %s.so in %.300s%s%.300s)", name,
                       known, installed[0] ? "; installed: " : "", installed, name, dirs[0].path,
                       nd > 1 ? " or " : "", nd > 1 ? dirs[1].path : "");
}

/* ---- folder listings --------------------------------------------------------- */

static int cmp_str(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

void solver_paths_free(char **paths, uint32_t count)
{
    for (uint32_t i = 0; paths && i < count; i++)
        free(paths[i]);
    free(paths);
}

int solver_dir_scan(const char *dir, char ***paths, uint32_t *count, mt_diag_t *d)
{
    *paths = NULL;
    *count = 0;
    DIR *dp = opendir(dir);
    if (!dp) {
        if (errno == ENOENT || errno == ENOTDIR)
            return 0; /* nothing installed there */
        return mt_diag_set(d, MT_ERR_IO, "solver folder %.300s: %s", dir, strerror(errno));
    }
    char **list = NULL;
    uint32_t n = 0, cap = 0;
    int err = 0;
    for (struct dirent *e; (e = readdir(dp)) != NULL;) {
        size_t len = strlen(e->d_name);
        if (len < 4 || strcmp(e->d_name + len - 3, ".so") != 0 || e->d_name[0] == '.')
            continue;
        char full[SOLVER_PATH_MAX];
        int k = snprintf(full, sizeof full, "%s/%s", dir, e->d_name);
        if (k < 0 || (size_t)k >= sizeof full || !is_file(full))
            continue;
        if (n == cap) {
            uint32_t ncap = cap ? 2 * cap : 8;
            char **grown = realloc(list, sizeof *list * ncap);
            if (!grown) {
                err = MT_ERR_NOMEM;
                break;
            }
            list = grown, cap = ncap;
        }
        if (!(list[n] = strdup(full))) {
            err = MT_ERR_NOMEM;
            break;
        }
        n++;
    }
    closedir(dp);
    if (err) {
        solver_paths_free(list, n);
        return mt_diag_set(d, err, "solver folder %.300s: out of memory", dir);
    }
    if (n)
        qsort(list, n, sizeof *list, cmp_str);
    *paths = list;
    *count = n;
    return 0;
}

/* ---- probing in a child process -------------------------------------------- */

static double now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return 1e3 * (double)ts.tv_sec + 1e-6 * (double)ts.tv_nsec;
}

/* The child: load, describe, report through `fd`, and leave without running
 * anything of the parent's (no atexit handlers, no stdio flush). */
static void probe_child(int fd, const char *path, const char *expect_name)
{
    int null_fd = open("/dev/null", O_WRONLY);
    if (null_fd >= 0) {
        dup2(null_fd, STDOUT_FILENO);
        dup2(null_fd, STDERR_FILENO);
        close(null_fd);
    }
    solver_probe_t r = {0};
    mt_diag_t d = {{0}};
    const mt_solver_vtable_t *vt = NULL;
    r.error = solver__load_plugin(path, expect_name, &vt, &r.abi_version, &d);
    if (r.error)
        snprintf(r.message, sizeof r.message, "%s", d.msg);
    if (vt) {
        snprintf(r.name, sizeof r.name, "%s", vt->name);
        snprintf(r.description, sizeof r.description, "%s", vt->description ? vt->description : "");
    }
    /* One write under PIPE_BUF bytes: the parent gets all of it or nothing. */
    _Static_assert(sizeof r <= 4096, "one atomic pipe write");
    ssize_t w = write(fd, &r, sizeof r);
    _exit(w == (ssize_t)sizeof r ? 0 : 3);
}

int solver_probe(const char *path, const char *expect_name, solver_probe_t *out)
{
    memset(out, 0, sizeof *out);
    const char *shown = path ? path : "(null)";
    int fds[2];
    if (pipe(fds) != 0) {
        out->error = MT_ERR_IO;
        snprintf(out->message, sizeof out->message, "solver plugin %.300s: cannot probe it: pipe: %s", shown,
                 strerror(errno));
        return out->error;
    }
    fflush(NULL); /* nothing buffered is written twice */
    pid_t pid = fork();
    if (pid < 0) {
        out->error = MT_ERR_IO;
        snprintf(out->message, sizeof out->message, "solver plugin %.300s: cannot probe it: fork: %s", shown,
                 strerror(errno));
        close(fds[0]);
        close(fds[1]);
        return out->error;
    }
    if (pid == 0) {
        close(fds[0]);
        probe_child(fds[1], path, expect_name);
    }
    close(fds[1]);

    solver_probe_t r;
    size_t got = 0;
    bool timed_out = false;
    double deadline = now_ms() + SOLVER_PROBE_TIMEOUT_MS;
    while (got < sizeof r) {
        int left = (int)(deadline - now_ms());
        struct pollfd pfd = {.fd = fds[0], .events = POLLIN};
        int pr = left > 0 ? poll(&pfd, 1, left) : 0;
        if (pr < 0 && errno == EINTR)
            continue;
        if (pr == 0) {
            timed_out = true;
            break;
        }
        ssize_t k = pr > 0 ? read(fds[0], (char *)&r + got, sizeof r - got) : -1;
        if (k < 0 && errno == EINTR)
            continue;
        if (k <= 0)
            break; /* the child is gone */
        got += (size_t)k;
    }
    close(fds[0]);
    if (timed_out)
        kill(pid, SIGKILL);
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR)
        ;
    if (got == sizeof r) {
        *out = r;
        out->name[sizeof out->name - 1] = 0;
        out->description[sizeof out->description - 1] = 0;
        out->message[sizeof out->message - 1] = 0;
        return out->error;
    }
    out->error = MT_ERR_IO;
    if (timed_out)
        snprintf(out->message, sizeof out->message,
                 "solver plugin %.300s: did not finish loading within %d s (stopped)", shown,
                 SOLVER_PROBE_TIMEOUT_MS / 1000);
    else if (WIFSIGNALED(status))
        snprintf(out->message, sizeof out->message, "solver plugin %.300s: crashed while loading (signal %d, %s)",
                 shown, WTERMSIG(status), strsignal(WTERMSIG(status)));
    else
        snprintf(out->message, sizeof out->message, "solver plugin %.300s: exited with status %d while loading",
                 shown, WIFEXITED(status) ? WEXITSTATUS(status) : -1);
    return out->error;
}
