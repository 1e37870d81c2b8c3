/* The kiosk config file: a strict INI parser for [kiosk], and the file-system checks. */
#include "app/kiosk_config.h"

#include "anim/recording.h"
#include "core/input_file.h"
#include "core/parse.h"
#include "input/replay.h"
#include "mesh/io.h"
#include "solver/registry.h"
#include "ui/ui.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

_Static_assert(UI_CONTROL_COUNT <= 32, "the controls mask is a uint32_t");

static const char *const key_names[KIOSK_KEY_COUNT] = {
    [KIOSK_KEY_PLAYLIST] = "playlist",
    [KIOSK_KEY_IDLE_TIMEOUT] = "idle_timeout",
    [KIOSK_KEY_TOUCH_DEVICE] = "touch_device",
    [KIOSK_KEY_CALIBRATION] = "calibration",
    [KIOSK_KEY_ROTATION] = "rotation",
    [KIOSK_KEY_CONTROLS] = "controls",
    [KIOSK_KEY_SOLVER] = "solver",
    [KIOSK_KEY_SOLVER_PLUGIN] = "solver_plugin",
    [KIOSK_KEY_ATTRACT] = "attract",
    [KIOSK_KEY_MONITOR] = "monitor",
    [KIOSK_KEY_UP] = "up",
};

const char *kiosk_key_name(kiosk_key_t k)
{
    return (unsigned)k < KIOSK_KEY_COUNT ? key_names[k] : "unknown";
}

uint32_t kiosk_controls_all(void)
{
    return (1u << UI_CONTROL_COUNT) - 1u;
}

void kiosk_config_free(kiosk_config_t *c)
{
    if (!c)
        return;
    for (uint32_t i = 0; i < KIOSK_MAX_MODELS; i++)
        free(c->playlist[i]);
    free(c->touch_device);
    free(c->solver);
    free(c->solver_plugin);
    free(c->attract);
    free(c->monitor);
    free(c->path);
    memset(c, 0, sizeof *c);
}

void kiosk_config_reset(kiosk_config_t *c)
{
    if (!c)
        return;
    kiosk_config_free(c);
    c->idle_timeout_s = KIOSK_DEFAULT_IDLE_TIMEOUT_S;
    c->controls = kiosk_controls_all();
    c->monitor_index = -1;
}

/* ---- parsing ---------------------------------------------------------------- */

typedef struct parser {
    const char *name;
    const char *base_dir;
    uint32_t line;
    kiosk_config_t *c;
    mt_diag_t *d;
} parser_t;

/* "NAME:LINE: " + the message. */
__attribute__((format(printf, 3, 4))) static int fail(const parser_t *p, int err, const char *fmt,
                                                      ...)
{
    if (!p->d)
        return err;
    char msg[sizeof p->d->msg];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    /* Cut the name so the message itself always fits. */
    return mt_diag_set(p->d, err, "%.200s:%u: %s", p->name, p->line, msg);
}

static bool is_space(char ch)
{
    return ch == ' ' || ch == '\t';
}

/* Trims spaces and tabs at both ends, in place; returns the new start. */
static char *trim(char *s)
{
    while (is_space(*s))
        s++;
    size_t n = strlen(s);
    while (n && is_space(s[n - 1]))
        s[--n] = 0;
    return s;
}

/* A whole decimal number without sign, at most 9 digits. */
static bool parse_uint(const char *s, uint32_t *out)
{
    uint32_t v = 0;
    size_t n = 0;
    for (; *s; s++, n++) {
        if (*s < '0' || *s > '9' || n >= 9)
            return false;
        v = v * 10u + (uint32_t)(*s - '0');
    }
    *out = v;
    return n > 0;
}

/* Copies `s` into a new string, prefixed with base_dir when relative. */
static int store_path(const parser_t *p, kiosk_key_t key, const char *s, char **dst)
{
    size_t n = strlen(s);
    if (n > KIOSK_PATH_MAX)
        return fail(p, MT_ERR_LIMIT, "%s: a path of %zu bytes (at most %d)", key_names[key], n,
                    KIOSK_PATH_MAX);
    const char *base = (p->base_dir && s[0] != '/') ? p->base_dir : NULL;
    size_t bn = base ? strlen(base) : 0;
    if (bn + 1 + n > KIOSK_PATH_MAX)
        return fail(p, MT_ERR_LIMIT, "%s: '%.60s' relative to %.60s is longer than %d bytes",
                    key_names[key], s, base, KIOSK_PATH_MAX);
    char *out = malloc(bn + 1 + n + 1);
    if (!out)
        return fail(p, MT_ERR_NOMEM, "%s: out of memory", key_names[key]);
    if (base) {
        memcpy(out, base, bn);
        out[bn] = '/';
        memcpy(out + bn + 1, s, n + 1);
    } else {
        memcpy(out, s, n + 1);
    }
    *dst = out;
    return 0;
}

static int store_string(const parser_t *p, kiosk_key_t key, const char *s, char **dst)
{
    size_t n = strlen(s);
    char *out = malloc(n + 1);
    if (!out)
        return fail(p, MT_ERR_NOMEM, "%s: out of memory", key_names[key]);
    memcpy(out, s, n + 1);
    *dst = out;
    return 0;
}

/* Next comma-separated entry of *s (trimmed; *s advances past the comma), or
 * NULL at the end. Writes NULs into the buffer. */
static char *next_entry(char **s)
{
    if (!*s)
        return NULL;
    char *start = *s, *comma = strchr(start, ',');
    if (comma) {
        *comma = 0;
        *s = comma + 1;
    } else {
        *s = NULL;
    }
    return trim(start);
}

/* An entry's trailing " up=AXIS" (docs/kiosk.md): cut off, its axis in *up;
 * 0 when there is none, 1 when there is one, or an error. */
static int entry_up(parser_t *p, char *e, uint32_t i, mesh_up_t *up)
{
    char *sp = strrchr(e, ' '), *tab = strrchr(e, '\t');
    char *last = sp > tab ? sp : tab;
    const char *word = last ? last + 1 : e;
    if (strncmp(word, "up=", 3) != 0)
        return 0;
    if (mesh_up_parse(word + 3, up) != 0)
        return fail(p, MT_ERR_FORMAT, "playlist: entry %u: '%.20s' is not an up axis (x, y, z, -x, -y or -z)", i + 1,
                    word + 3);
    if (!last)
        return fail(p, MT_ERR_FORMAT, "playlist: entry %u has an up axis but no model", i + 1);
    *last = 0;
    trim(e);
    return 1;
}

static int set_playlist(parser_t *p, char *v)
{
    kiosk_config_t *c = p->c;
    uint32_t i = 0;
    for (char *e, *rest = v; (e = next_entry(&rest)); i++) {
        if (!*e)
            return fail(p, MT_ERR_FORMAT, "playlist: entry %u is empty (a stray comma?)", i + 1);
        if (i >= KIOSK_MAX_MODELS)
            return fail(p, MT_ERR_LIMIT, "playlist: more than %u models", KIOSK_MAX_MODELS);
        mesh_up_t up = MESH_UP_COUNT; /* none given: the `up` key's, settled at the end */
        int own = entry_up(p, e, i, &up);
        if (own < 0)
            return own;
        if (!*e)
            return fail(p, MT_ERR_FORMAT, "playlist: entry %u has an up axis but no model", i + 1);
        c->playlist_up[i] = up;
        int err = store_path(p, KIOSK_KEY_PLAYLIST, e, &c->playlist[i]);
        if (err)
            return err;
        c->playlist_count = i + 1;
    }
    return 0;
}

static int set_idle_timeout(parser_t *p, const char *v)
{
    double s;
    if (!mt_parse_decimal_str(v, &s))
        return fail(p, MT_ERR_FORMAT, "idle_timeout '%.60s': expected a number of seconds, e.g. 90",
                    v);
    if (!isfinite(s) || !(s > 0.0) || s > KIOSK_MAX_IDLE_TIMEOUT_S)
        return fail(p, MT_ERR_RANGE, "idle_timeout %.60s: expected seconds in (0, %.0f]", v,
                    KIOSK_MAX_IDLE_TIMEOUT_S);
    p->c->idle_timeout_s = s;
    return 0;
}

static int set_touch_device(parser_t *p, const char *v)
{
    if (v[0] != '/')
        return fail(p, MT_ERR_INVALID,
                    "touch_device '%.60s': expected an absolute path such as "
                    "/dev/input/by-id/...-event-touch "
                    "(leave the key out for every touch device of seat0)",
                    v);
    return store_path(p, KIOSK_KEY_TOUCH_DEVICE, v, &p->c->touch_device);
}

/* Six numbers separated by commas and/or whitespace (the udev property
 * LIBINPUT_CALIBRATION_MATRIX uses spaces, --touch-calibration commas). */
static int set_calibration(parser_t *p, char *v)
{
    float m[6];
    uint32_t n = 0;
    char *s = v;
    while (*s) {
        char *start = s;
        while (*s && *s != ',' && !is_space(*s))
            s++;
        size_t len = (size_t)(s - start);
        char save = *s;
        *s = 0;
        double x;
        if (!len)
            return fail(p, MT_ERR_FORMAT, "calibration: number %u is empty (a stray comma?)",
                        n + 1);
        if (!mt_parse_decimal_str(start, &x))
            return fail(p, MT_ERR_FORMAT, "calibration: '%.40s' is not a number", start);
        if (!isfinite(x) || !isfinite((float)x))
            return fail(p, MT_ERR_RANGE, "calibration: %.40s is not a finite float", start);
        if (n < 6)
            m[n] = (float)x;
        n++;
        *s = save;
        /* One separator: a comma with optional whitespace around it, or whitespace. */
        while (is_space(*s))
            s++;
        if (*s == ',') {
            s++;
            while (is_space(*s))
                s++;
            if (!*s)
                return fail(p, MT_ERR_FORMAT, "calibration: number %u is empty (a stray comma?)",
                            n + 1);
        }
    }
    if (n != 6)
        return fail(p, MT_ERR_FORMAT,
                    "calibration: expected six numbers a, b, c, d, e, f (x' = a*x + b*y + c, y' = "
                    "d*x + e*y + f), "
                    "got %u",
                    n);
    /* A singular 2×2 part maps every touch onto a line or a point: no visitor could reach most of
     * the screen. */
    double det = (double)m[0] * m[4] - (double)m[1] * m[3];
    if (!(fabs(det) > 1e-6))
        return fail(p, MT_ERR_RANGE,
                    "calibration: the matrix is singular (a*e - b*d = %g): touches would collapse "
                    "onto a line",
                    det);
    memcpy(p->c->calibration, m, sizeof m);
    p->c->have_calibration = true;
    return 0;
}

static int set_rotation(parser_t *p, const char *v)
{
    uint32_t r;
    if (!parse_uint(v, &r))
        return fail(p, MT_ERR_FORMAT, "rotation '%.40s': expected 0, 90, 180 or 270", v);
    if (r % 90 || r > 270)
        return fail(p, MT_ERR_RANGE,
                    "rotation %u: expected 0, 90, 180 or 270 (degrees clockwise, as xrandr)", r);
    p->c->rotation = r;
    return 0;
}

static void control_names(char *buf, size_t len)
{
    size_t k = 0;
    buf[0] = 0;
    for (int i = 0; i < UI_CONTROL_COUNT && k < len; i++)
        k += (size_t)snprintf(buf + k, len - k, "%s%s", i ? ", " : "",
                              ui_control_name((ui_control_t)i));
}

static int set_controls(parser_t *p, char *v)
{
    if (!strcmp(v, "all")) {
        p->c->controls = kiosk_controls_all();
        return 0;
    }
    if (!strcmp(v, "none")) {
        p->c->controls = 0;
        return 0;
    }
    uint32_t mask = 0, i = 0;
    for (char *e, *rest = v; (e = next_entry(&rest)); i++) {
        if (!*e)
            return fail(p, MT_ERR_FORMAT, "controls: entry %u is empty (a stray comma?)", i + 1);
        int ctl = ui_control_from_name(e);
        if (ctl < 0) {
            char names[256];
            control_names(names, sizeof names);
            return fail(p, MT_ERR_INVALID,
                        "controls: unknown control '%.40s' (known: %s; or all, none)", e, names);
        }
        if (mask & (1u << ctl))
            return fail(p, MT_ERR_INVALID, "controls: '%s' is listed twice", e);
        mask |= 1u << ctl;
    }
    p->c->controls = mask;
    return 0;
}

/* Only the form of the name here: whether a plugin or an installed file
 * provides it is known when the plugin is loaded (kiosk_config_select_solver). */
static int set_solver(parser_t *p, const char *v)
{
    if (!solver_name_valid(v)) {
        char names[256];
        solver_list(names, sizeof names);
        return fail(p, MT_ERR_INVALID,
                    "solver '%.60s': not a solver name (1..%u characters of A-Z a-z 0-9 . _ -; built in: %s)", v,
                    SOLVER_NAME_MAX, names);
    }
    return store_string(p, KIOSK_KEY_SOLVER, v, &p->c->solver);
}

static int set_monitor(parser_t *p, const char *v)
{
    /* All digits: an index (as GLFW lists the monitors); anything else: part of a name ("HDMI",
     * "DELL"). */
    if (strspn(v, "0123456789") == strlen(v)) {
        uint32_t idx;
        if (!parse_uint(v, &idx) || idx > KIOSK_MAX_MONITOR)
            return fail(p, MT_ERR_RANGE,
                        "monitor %.20s: expected an index 0..%u or a part of the monitor's name", v,
                        KIOSK_MAX_MONITOR);
        p->c->monitor_index = (int32_t)idx;
    }
    return store_string(p, KIOSK_KEY_MONITOR, v, &p->c->monitor);
}

static int set_key(parser_t *p, kiosk_key_t key, char *v)
{
    switch (key) {
    case KIOSK_KEY_PLAYLIST:
        return set_playlist(p, v);
    case KIOSK_KEY_IDLE_TIMEOUT:
        return set_idle_timeout(p, v);
    case KIOSK_KEY_TOUCH_DEVICE:
        return set_touch_device(p, v);
    case KIOSK_KEY_CALIBRATION:
        return set_calibration(p, v);
    case KIOSK_KEY_ROTATION:
        return set_rotation(p, v);
    case KIOSK_KEY_CONTROLS:
        return set_controls(p, v);
    case KIOSK_KEY_SOLVER:
        return set_solver(p, v);
    case KIOSK_KEY_SOLVER_PLUGIN:
        return store_path(p, KIOSK_KEY_SOLVER_PLUGIN, v, &p->c->solver_plugin);
    case KIOSK_KEY_ATTRACT:
        return store_path(p, KIOSK_KEY_ATTRACT, v, &p->c->attract);
    case KIOSK_KEY_MONITOR:
        return set_monitor(p, v);
    case KIOSK_KEY_UP:
        if (mesh_up_parse(v, &p->c->up) != 0)
            return fail(p, MT_ERR_FORMAT, "up '%.20s': expected x, y, z, -x, -y or -z", v);
        return 0;
    case KIOSK_KEY_COUNT:
        break;
    }
    return fail(p, MT_ERR_INVALID, "internal: key %d", (int)key);
}

/* Cuts a comment that starts with '#' or ';' after whitespace (so a path
 * like "models/a#b.obj" keeps its '#'). */
static void cut_inline_comment(char *s)
{
    for (char *q = s; *q; q++)
        if ((*q == '#' || *q == ';') && q > s && is_space(q[-1])) {
            *q = 0;
            return;
        }
}

/* One line, NUL-terminated, without its line ending. `section` is the line of
 * the [kiosk] header, 0 before it. */
static int parse_line(parser_t *p, char *line, int *section)
{
    for (const unsigned char *q = (const unsigned char *)line; *q; q++)
        if ((*q < 0x20 && *q != '\t') || *q == 0x7f)
            return fail(p, MT_ERR_FORMAT, "control character 0x%02x in column %u", *q,
                        (unsigned)((const char *)q - line) + 1);
    char *s = trim(line);
    if (!*s || *s == '#' || *s == ';')
        return 0;
    if (*s == '[') {
        char *close = strchr(s, ']');
        if (!close)
            return fail(p, MT_ERR_FORMAT, "section header '%.60s' has no closing ']'", s);
        char *after = trim(close + 1);
        if (*after && *after != '#' && *after != ';')
            return fail(p, MT_ERR_FORMAT, "text after the section header: '%.60s'", after);
        *close = 0;
        char *name = trim(s + 1);
        if (strcmp(name, "kiosk") != 0)
            return fail(p, MT_ERR_FORMAT, "unknown section [%.60s] (the only section is [kiosk])",
                        name);
        /* A second [kiosk] would let two halves of a file quietly disagree
         * (and hide a key given twice behind a section break). */
        if (*section)
            return fail(p, MT_ERR_FORMAT, "a second [kiosk] section (the first is on line %d)",
                        *section);
        *section = (int)p->line;
        return 0;
    }
    char *eq = strchr(s, '=');
    if (!eq)
        return fail(p, MT_ERR_FORMAT,
                    "expected 'key = value', a [section] or a comment, got '%.60s'", s);
    *eq = 0;
    char *key = trim(s), *value = eq + 1;
    cut_inline_comment(value);
    value = trim(value);
    if (!*key)
        return fail(p, MT_ERR_FORMAT, "no key before '='");
    if (!*section)
        return fail(p, MT_ERR_FORMAT, "key '%.60s' before any section (put it under [kiosk])", key);
    int k = -1;
    for (int i = 0; i < KIOSK_KEY_COUNT; i++)
        if (!strcmp(key, key_names[i]))
            k = i;
    if (k < 0) {
        char known[256];
        size_t n = 0;
        for (int i = 0; i < KIOSK_KEY_COUNT; i++)
            n += (size_t)snprintf(known + n, sizeof known - n, "%s%s", i ? ", " : "", key_names[i]);
        return fail(p, MT_ERR_FORMAT, "unknown key '%.60s' in [kiosk] (known: %s)", key, known);
    }
    if (p->c->line[k])
        return fail(p, MT_ERR_FORMAT, "key '%s' given twice (first on line %u)", key_names[k],
                    p->c->line[k]);
    if (!*value)
        return fail(p, MT_ERR_FORMAT, "key '%s' has no value (leave the key out for the default)",
                    key_names[k]);
    p->c->line[k] = p->line;
    return set_key(p, (kiosk_key_t)k, value);
}

int kiosk_config_parse(const char *text, size_t len, const char *name, const char *base_dir,
                       kiosk_config_t *out, mt_diag_t *d)
{
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "kiosk_config_parse: no output");
    kiosk_config_reset(out);
    parser_t p = {.name = name ? name : "config", .base_dir = base_dir, .c = out, .d = d};
    if (!text && len)
        return fail(&p, MT_ERR_INVALID, "no text");
    if (len > KIOSK_MAX_FILE_BYTES)
        return mt_diag_set(d, MT_ERR_LIMIT,
                           "%.200s: %zu bytes, more than a config file may have (%zu)", p.name, len,
                           KIOSK_MAX_FILE_BYTES);
    size_t pos = 0;
    if (len >= 3 && !memcmp(text, "\xEF\xBB\xBF", 3))
        pos = 3;
    char *buf = malloc(KIOSK_LINE_MAX + 1);
    if (!buf)
        return fail(&p, MT_ERR_NOMEM, "out of memory");
    int section = 0, err = 0;
    while (pos < len && !err) {
        p.line++;
        const char *start = text + pos;
        const char *nl = memchr(start, '\n', len - pos);
        size_t n = nl ? (size_t)(nl - start) : len - pos;
        pos += n + (nl ? 1 : 0);
        if (n && start[n - 1] == '\r')
            n--; /* CRLF */
        if (n > KIOSK_LINE_MAX) {
            err = fail(&p, MT_ERR_LIMIT, "a line of %zu bytes (at most %d)", n, KIOSK_LINE_MAX);
            break;
        }
        /* A NUL inside the line is a control character: memchr finds it before strlen would stop at
         * it. */
        const char *nul = memchr(start, 0, n);
        if (nul) {
            err = fail(&p, MT_ERR_FORMAT, "control character 0x00 in column %u",
                       (unsigned)(nul - start) + 1);
            break;
        }
        memcpy(buf, start, n);
        buf[n] = 0;
        err = parse_line(&p, buf, &section);
    }
    free(buf);
    /* Entries without their own up= take the `up` key's (wherever it stood). */
    for (uint32_t i = 0; !err && i < out->playlist_count; i++)
        if (out->playlist_up[i] == MESH_UP_COUNT)
            out->playlist_up[i] = out->up;
    return err;
}

/* ---- files ------------------------------------------------------------------ */

/* The file errors keep the codes docs/kiosk.md gives (MT_ERR_NOENT for a
 * missing file, MT_ERR_IO for one that is there but cannot be used). */
static int file_code(int err)
{
    return err == MT_ERR_INVALID ? MT_ERR_IO : err;
}

/* A file the kiosk opens later, by the loader's own rules (core/input_file.h:
 * a regular file within `max_bytes`, opened without blocking, so a FIFO can
 * never hang `--check`, the service's ExecStartPre). */
static int check_file(const kiosk_config_t *c, kiosk_key_t key, const char *what, const char *file,
                      uint64_t max_bytes, mt_diag_t *d)
{
    int fd;
    uint64_t size;
    mt_diag_t why = {{0}};
    int err = mt_input_open(file, max_bytes, &fd, &size, &why);
    if (err)
        return mt_diag_set(d, file_code(err), "%.200s:%u: %s '%.200s': %s", c->path, c->line[key], what, file,
                           why.msg);
    close(fd);
    return 0;
}

int kiosk_config_load(const char *path, kiosk_config_t *out, mt_diag_t *d)
{
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "kiosk_config_load: no output");
    kiosk_config_reset(out);
    if (!path || !*path)
        return mt_diag_set(d, MT_ERR_INVALID, "no config file named");
    char *text;
    size_t len;
    int err = mt_input_read(path, KIOSK_MAX_FILE_BYTES, &text, &len, d);
    if (err) {
        mt_diag_prefix(d, path);
        return file_code(err);
    }
    /* Relative paths in the file are relative to its folder. */
    char *base = NULL;
    const char *slash = strrchr(path, '/');
    if (slash) {
        size_t bn = slash == path ? 1 : (size_t)(slash - path);
        base = malloc(bn + 1);
        if (!base) {
            free(text);
            return mt_diag_set(d, MT_ERR_NOMEM, "%.300s: out of memory", path);
        }
        memcpy(base, path, bn);
        base[bn] = 0;
        if (!strcmp(base, "/"))
            base[0] = 0; /* "/x.obj" rather than "//x.obj" */
    }
    err = kiosk_config_parse(text, len, path, base, out, d);
    free(text);
    free(base);
    if (err)
        return err;
    out->path = strdup(path);
    if (!out->path)
        return mt_diag_set(d, MT_ERR_NOMEM, "%.300s: out of memory", path);
    for (uint32_t i = 0; i < out->playlist_count && !err; i++) {
        char what[32];
        snprintf(what, sizeof what, "playlist entry %u", i + 1);
        err = check_file(out, KIOSK_KEY_PLAYLIST, what, out->playlist[i], MESH_MAX_FILE_BYTES, d);
    }
    if (!err && out->solver_plugin)
        err = check_file(out, KIOSK_KEY_SOLVER_PLUGIN, "solver_plugin", out->solver_plugin, UINT64_MAX, d); /* dlopen maps it: no size limit of ours */
    if (!err && out->attract) {
        /* The attract loop is played as a recording (record_load): the same
         * reader, so the same rules (a touch or a layer line before '# start',
         * a bad '# L<n>' tag) fail here rather than in front of visitors. */
        recording_t rec;
        mt_diag_t rd = {{0}};
        err = check_file(out, KIOSK_KEY_ATTRACT, "attract", out->attract, REPLAY_MAX_FILE_BYTES, d);
        if (!err && (err = recording_read(out->attract, &rec, &rd)) != 0)
            mt_diag_set(d, err, "%.200s:%u: attract: %s", out->path, out->line[KIOSK_KEY_ATTRACT], rd.msg);
        if (!err)
            recording_free(&rec);
    }
    return err;
}

int kiosk_config_select_solver(const kiosk_config_t *c, const mt_solver_vtable_t **out, mt_diag_t *d)
{
    *out = NULL;
    const char *file = c->path ? c->path : "kiosk config";
    mt_diag_t why = {{0}};
    const mt_solver_vtable_t *plugin = NULL;
    if (c->solver_plugin) {
        int err = solver_load_plugin(c->solver_plugin, &plugin, &why);
        if (err)
            return mt_diag_set(d, err, "%.200s:%u: solver_plugin: %s", file, c->line[KIOSK_KEY_SOLVER_PLUGIN],
                               why.msg);
    }
    if (!c->solver && plugin) {
        *out = plugin;
        return 0;
    }
    int err = solver_resolve(c->solver, out, &why);
    if (err)
        return mt_diag_set(d, err == MT_ERR_NOENT || err == MT_ERR_USAGE ? MT_ERR_INVALID : err, "%.200s:%u: solver: %s",
                           file, c->line[KIOSK_KEY_SOLVER], why.msg);
    return 0;
}

int kiosk_config_check(const kiosk_config_t *c, mt_diag_t *d)
{
    if (!c)
        return mt_diag_set(d, MT_ERR_INVALID, "kiosk_config_check: no config");
    /* Every model is loaded as the kiosk would load it (mesh_load: the format,
     * the limits, a glTF's buffers inside its folder), so a playlist that
     * passes the check is one the kiosk starts with and can go through. */
    for (uint32_t i = 0; i < c->playlist_count; i++) {
        mesh_t m = {0};
        mt_diag_t why = {{0}};
        int err = mesh_load(c->playlist[i], &m, &why);
        mesh_free(&m);
        if (err)
            return mt_diag_set(d, err, "%.200s:%u: playlist entry %u: %s", c->path ? c->path : "config",
                               c->line[KIOSK_KEY_PLAYLIST], i + 1, why.msg);
    }
    return 0;
}

int kiosk_config_load_default(kiosk_config_t *out, mt_diag_t *d)
{
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "kiosk_config_load_default: no output");
    kiosk_config_reset(out);
    char user[4200] = "";
    const char *xdg = getenv("XDG_CONFIG_HOME"), *home = getenv("HOME");
    /* The XDG base directory spec: a relative XDG_CONFIG_HOME is invalid and ignored. */
    if (xdg && xdg[0] == '/')
        snprintf(user, sizeof user, "%.4000s/morphtable/kiosk.ini", xdg);
    else if (home && home[0] == '/')
        snprintf(user, sizeof user, "%.4000s/.config/morphtable/kiosk.ini", home);
    const char *candidates[2] = {user[0] ? user : NULL, KIOSK_SYSTEM_CONFIG};
    for (int i = 0; i < 2; i++) {
        struct stat st;
        if (!candidates[i])
            continue;
        /* Only "not there" moves on: a file we may not read is an error, not a reason to use
         * another one. */
        if (stat(candidates[i], &st) != 0 && (errno == ENOENT || errno == ENOTDIR))
            continue;
        return kiosk_config_load(candidates[i], out, d);
    }
    return 0;
}
