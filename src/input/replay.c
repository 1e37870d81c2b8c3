/* Replay scripts: a bounded line parser, the shared validity rules, an atomic writer and a fixed-step player. */
#include "input/replay.h"

#include "core/atomic_file.h"
#include "core/input_file.h"
#include "core/parse.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const replay_ui_names[] = {
    "animation", "volume", "parts", "reset",         "record",
    "play",      "export", "pin",   "widget-follow", "next-model", "widget",
    "layer-remove", "plain", "reset-parts",
    NULL,
};

/* Commands: name, kind, argument count range, and the usage shown on errors. */
typedef struct cmd_spec {
    const char *name;
    replay_kind_t kind;
    unsigned min_args, max_args;
    const char *usage;
} cmd_spec_t;

static const cmd_spec_t cmd_specs[] = {
    {"size", REPLAY_SIZE, 2, 2, "W H"},
    {"down", REPLAY_DOWN, 3, 3, "SLOT X Y"},
    {"move", REPLAY_MOVE, 3, 3, "SLOT X Y"},
    {"up", REPLAY_UP, 1, 1, "SLOT"},
    {"cancel", REPLAY_CANCEL, 1, 1, "SLOT"},
    {"ui", REPLAY_UI, 1, 2, "NAME [on|off|VALUE]"},
    {"capture", REPLAY_CAPTURE, 1, 1, "FILE.png"},
    {"wait", REPLAY_WAIT, 0, 0, ""},
    {"end", REPLAY_END, 0, 0, ""},
};
#define CMD_SPEC_COUNT (sizeof cmd_specs / sizeof cmd_specs[0])

static const cmd_spec_t *spec_of(replay_kind_t k)
{
    for (size_t i = 0; i < CMD_SPEC_COUNT; i++)
        if (cmd_specs[i].kind == k)
            return &cmd_specs[i];
    return NULL;
}

/* ---- The rules shared by the parser and the writer ---------------------- */

enum { SLOT_NEVER, SLOT_DOWN, SLOT_RELEASED };

typedef struct check_state {
    double last_time;
    uint32_t end_line; /* where `end` was, 0 if not yet */
    bool ended;
    uint8_t slot_state[INPUT_MAX_SLOTS];
    uint32_t slot_line[INPUT_MAX_SLOTS]; /* line (or index) of the last change */
    /* The last REPLAY_MAX_DOWNS_PER_STEP downs (a ring), for the per-step bound. */
    double down_time[REPLAY_MAX_DOWNS_PER_STEP];
    uint32_t down_at[REPLAY_MAX_DOWNS_PER_STEP];
    uint64_t downs;
} check_state_t;

static const char *ui_lookup(const char *s, size_t n)
{
    for (size_t i = 0; replay_ui_names[i]; i++)
        if (strlen(replay_ui_names[i]) == n && memcmp(replay_ui_names[i], s, n) == 0)
            return replay_ui_names[i];
    return NULL;
}

/* A capture path: relative to the capture dir, so it can never escape it
 * (no leading '/', no ".." component), no empty component, no characters the
 * tokenizer or a shell would split on, and a ".png" name. Returns NULL or why. */
static const char *capture_path_problem(const char *p)
{
    size_t n = strlen(p);
    if (n == 0)
        return "is empty";
    if (n >= 256)
        return "is longer than 255 bytes";
    if (p[0] == '/')
        return "is absolute (it must be relative to the capture dir)";
    for (size_t i = 0; i < n; i++) {
        unsigned char c = (unsigned char)p[i];
        if (c <= ' ' || c == 0x7f || c == '#' || c == '\\')
            return "contains a space, control character, '#' or '\\'";
    }
    for (const char *c = p;;) {
        const char *slash = strchr(c, '/');
        size_t len = slash ? (size_t)(slash - c) : strlen(c);
        if (len == 0)
            return "has an empty path component";
        if (len == 2 && c[0] == '.' && c[1] == '.')
            return "contains '..' (it must stay inside the capture dir)";
        if (!slash)
            break;
        c = slash + 1;
    }
    if (n < 5 || strcmp(p + n - 4, ".png") != 0 || p[n - 5] == '/')
        return "does not name a .png file";
    return NULL;
}

/* Checks `c` against the rules and the state so far, then records it. `where`
 * is "line N" (parser) or "command N" (writer); `at` is the number that goes
 * into later messages ("released on line 4"). */
static int check_cmd(check_state_t *st, const replay_cmd_t *c, const char *where, uint32_t at,
                     mt_diag_t *d)
{
    const cmd_spec_t *spec = spec_of(c->kind);
    if (!spec)
        return mt_diag_set(d, MT_ERR_FORMAT, "%s: unknown command kind %d", where, (int)c->kind);
    if (st->ended)
        return mt_diag_set(d, MT_ERR_FORMAT, "%s: '%s' after 'end' (%u); nothing may follow it",
                           where, spec->name, st->end_line);
    if (!isfinite(c->time_ms) || c->time_ms < 0 || c->time_ms > REPLAY_MAX_TIME_MS)
        return mt_diag_set(d, MT_ERR_RANGE, "%s: time %.17g ms out of range (0 to %.0f ms)", where,
                           c->time_ms, REPLAY_MAX_TIME_MS);
    if (c->time_ms < st->last_time)
        return mt_diag_set(d, MT_ERR_FORMAT,
                           "%s: time %.17g ms goes backwards (the previous command is at %.17g ms)",
                           where, c->time_ms, st->last_time);
    switch (c->kind) {
    case REPLAY_SIZE:
        if (c->width < 1 || c->width > REPLAY_MAX_SIZE || c->height < 1 ||
            c->height > REPLAY_MAX_SIZE)
            return mt_diag_set(d, MT_ERR_RANGE, "%s: size %ux%u out of range (1 .. %d each)",
                               where, c->width, c->height, REPLAY_MAX_SIZE);
        break;
    case REPLAY_DOWN:
    case REPLAY_MOVE:
    case REPLAY_UP:
    case REPLAY_CANCEL: {
        if (c->slot >= INPUT_MAX_SLOTS)
            return mt_diag_set(d, MT_ERR_RANGE, "%s: slot %u out of range (0 .. %d)", where,
                               c->slot, INPUT_MAX_SLOTS - 1);
        if (c->kind == REPLAY_DOWN || c->kind == REPLAY_MOVE) {
            if (!(c->x >= 0.0f && c->x <= 1.0f && c->y >= 0.0f && c->y <= 1.0f))
                return mt_diag_set(d, MT_ERR_RANGE,
                                   "%s: position (%.9g, %.9g) outside [0,1]² (x, y from the "
                                   "top-left)",
                                   where, (double)c->x, (double)c->y);
        }
        uint8_t s = st->slot_state[c->slot];
        if (c->kind == REPLAY_DOWN) {
            if (s == SLOT_DOWN)
                return mt_diag_set(d, MT_ERR_FORMAT,
                                   "%s: down on slot %u, which is already down (since %u)",
                                   where, c->slot, st->slot_line[c->slot]);
            /* One frame's touch queue holds every up and cancel only when at
             * most this many touches start in it (input/event_queue.h): a
             * script with more within one 60 Hz step is refused here rather
             * than losing fingers later. */
            uint32_t ring = (uint32_t)(st->downs % REPLAY_MAX_DOWNS_PER_STEP);
            if (st->downs >= REPLAY_MAX_DOWNS_PER_STEP && c->time_ms - st->down_time[ring] < REPLAY_STEP_MS)
                return mt_diag_set(d, MT_ERR_LIMIT,
                                   "%s: more than %u downs within one 60 Hz frame (%.1f ms, since %u); at most %u "
                                   "touches may start in one frame",
                                   where, REPLAY_MAX_DOWNS_PER_STEP, REPLAY_STEP_MS, st->down_at[ring],
                                   REPLAY_MAX_DOWNS_PER_STEP);
            st->down_time[ring] = c->time_ms;
            st->down_at[ring] = at;
            st->downs++;
            st->slot_state[c->slot] = SLOT_DOWN;
            st->slot_line[c->slot] = at;
        } else if (s == SLOT_NEVER) {
            return mt_diag_set(d, MT_ERR_FORMAT, "%s: %s on slot %u, which was never pressed",
                               where, spec->name, c->slot);
        } else if (s == SLOT_RELEASED) {
            return mt_diag_set(d, MT_ERR_FORMAT,
                               "%s: %s on slot %u, which was already released (%u)", where,
                               spec->name, c->slot, st->slot_line[c->slot]);
        } else if (c->kind != REPLAY_MOVE) {
            st->slot_state[c->slot] = SLOT_RELEASED;
            st->slot_line[c->slot] = at;
        }
        break;
    }
    case REPLAY_UI:
        if (!c->name || !ui_lookup(c->name, strlen(c->name)))
            return mt_diag_set(d, MT_ERR_FORMAT, "%s: unknown ui control '%.40s'", where,
                               c->name ? c->name : "(null)");
        if (c->value_kind > REPLAY_VALUE_NUMBER ||
            (c->value_kind == REPLAY_VALUE_NUMBER && !isfinite(c->value)))
            return mt_diag_set(d, MT_ERR_FORMAT, "%s: bad value for ui %s", where, c->name);
        /* A button that acts once: an on/off or a number would be a typo for another control. */
        if (!strcmp(c->name, "reset-parts") && c->value_kind != REPLAY_VALUE_NONE)
            return mt_diag_set(d, MT_ERR_FORMAT, "%s: ui reset-parts takes no value", where);
        break;
    case REPLAY_CAPTURE: {
        const char *why = c->path ? capture_path_problem(c->path) : "is missing";
        if (why)
            return mt_diag_set(d, MT_ERR_FORMAT, "%s: capture path '%.60s' %s", where,
                               c->path ? c->path : "", why);
        break;
    }
    case REPLAY_WAIT:
        break;
    case REPLAY_END:
        st->ended = true;
        st->end_line = at;
        break;
    }
    st->last_time = c->time_ms;
    return 0;
}

/* ---- Parser ------------------------------------------------------------ */

typedef struct tok {
    const char *s;
    size_t n;
} tok_t;

#define MAX_TOKENS 8

static bool tok_is(tok_t t, const char *w)
{
    return strlen(w) == t.n && memcmp(t.s, w, t.n) == 0;
}

/* A finite plain decimal number filling the whole token (core/parse.h: no
 * hex, inf or nan, which strtod alone would take). */
static bool parse_double(tok_t t, double *out)
{
    double v;
    if (!mt_parse_decimal(t.s, t.n, &v) || !isfinite(v))
        return false;
    *out = v;
    return true;
}

/* A non-negative decimal integer (digits only, at most 9 so it fits). */
static bool parse_uint(tok_t t, uint32_t *out)
{
    if (t.n == 0 || t.n > 9)
        return false;
    uint32_t v = 0;
    for (size_t i = 0; i < t.n; i++) {
        if (t.s[i] < '0' || t.s[i] > '9')
            return false;
        v = v * 10 + (uint32_t)(t.s[i] - '0');
    }
    *out = v;
    return true;
}

typedef struct parser {
    replay_script_t *out;
    size_t cap;
    size_t strings_used;
    check_state_t st;
} parser_t;

static int bad_number(mt_diag_t *d, uint32_t line, const char *what, tok_t t)
{
    return mt_diag_set(d, MT_ERR_FORMAT, "line %u: bad %s '%.*s' (expected %s)", line, what,
                       (int)(t.n > 40 ? 40 : t.n), t.s,
                       strcmp(what, "slot") == 0 || strcmp(what, "size") == 0
                           ? "a non-negative integer"
                           : "a finite decimal number");
}

static int parse_command(parser_t *ps, uint32_t line, const tok_t *tok, size_t ntok,
                         mt_diag_t *d)
{
    char where[32];
    snprintf(where, sizeof where, "line %u", line);
    replay_cmd_t c;
    memset(&c, 0, sizeof c);
    c.line = line;
    if (!parse_double(tok[0], &c.time_ms))
        return bad_number(d, line, "time", tok[0]);
    if (ntok < 2)
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: missing command after the time", line);
    const cmd_spec_t *spec = NULL;
    for (size_t i = 0; i < CMD_SPEC_COUNT; i++)
        if (tok_is(tok[1], cmd_specs[i].name))
            spec = &cmd_specs[i];
    if (!spec)
        return mt_diag_set(d, MT_ERR_FORMAT, "line %u: unknown command '%.*s'", line,
                           (int)(tok[1].n > 40 ? 40 : tok[1].n), tok[1].s);
    size_t nargs = ntok - 2;
    if (nargs < spec->min_args || nargs > spec->max_args) {
        if (spec->min_args == spec->max_args)
            return mt_diag_set(d, MT_ERR_FORMAT,
                               "line %u: '%s' takes %u argument%s%s%s%s, got %s%zu", line,
                               spec->name, spec->min_args, spec->min_args == 1 ? "" : "s",
                               spec->min_args ? " (" : "", spec->usage,
                               spec->min_args ? ")" : "",
                               ntok > MAX_TOKENS ? "more than " : "", nargs);
        return mt_diag_set(d, MT_ERR_FORMAT,
                           "line %u: '%s' takes %u to %u arguments (%s), got %s%zu", line,
                           spec->name, spec->min_args, spec->max_args, spec->usage,
                           ntok > MAX_TOKENS ? "more than " : "", nargs);
    }
    const tok_t *a = tok + 2;
    c.kind = spec->kind;
    switch (c.kind) {
    case REPLAY_SIZE:
        if (!parse_uint(a[0], &c.width))
            return bad_number(d, line, "size", a[0]);
        if (!parse_uint(a[1], &c.height))
            return bad_number(d, line, "size", a[1]);
        break;
    case REPLAY_DOWN:
    case REPLAY_MOVE: {
        double x, y;
        if (!parse_uint(a[0], &c.slot))
            return bad_number(d, line, "slot", a[0]);
        if (!parse_double(a[1], &x))
            return bad_number(d, line, "x", a[1]);
        if (!parse_double(a[2], &y))
            return bad_number(d, line, "y", a[2]);
        /* Range-check the double: casting an out-of-range one to float is undefined. */
        if (!(x >= 0 && x <= 1 && y >= 0 && y <= 1))
            return mt_diag_set(d, MT_ERR_RANGE,
                               "line %u: position (%g, %g) outside [0,1]² (x, y from the "
                               "top-left)",
                               line, x, y);
        c.x = (float)x;
        c.y = (float)y;
        break;
    }
    case REPLAY_UP:
    case REPLAY_CANCEL:
        if (!parse_uint(a[0], &c.slot))
            return bad_number(d, line, "slot", a[0]);
        break;
    case REPLAY_UI:
        c.name = ui_lookup(a[0].s, a[0].n);
        if (!c.name)
            return mt_diag_set(d, MT_ERR_FORMAT,
                               "line %u: unknown ui control '%.*s' (expected animation, volume, "
                               "parts, plain, reset-parts, reset, record, play, export, pin, widget, "
                               "widget-follow, next-model or layer-remove)",
                               line, (int)(a[0].n > 40 ? 40 : a[0].n), a[0].s);
        if (nargs == 2) {
            if (tok_is(a[1], "on")) {
                c.value_kind = REPLAY_VALUE_ON;
            } else if (tok_is(a[1], "off")) {
                c.value_kind = REPLAY_VALUE_OFF;
            } else if (parse_double(a[1], &c.value)) {
                c.value_kind = REPLAY_VALUE_NUMBER;
            } else {
                return mt_diag_set(d, MT_ERR_FORMAT,
                                   "line %u: bad value '%.*s' for ui %s (expected on, off or a "
                                   "finite number)",
                                   line, (int)(a[1].n > 40 ? 40 : a[1].n), a[1].s, c.name);
            }
        }
        break;
    case REPLAY_CAPTURE: {
        /* Paths are substrings of the input, so the arena (len + 1 bytes) always fits them. */
        char *dst = ps->out->strings + ps->strings_used;
        memcpy(dst, a[0].s, a[0].n);
        dst[a[0].n] = 0;
        ps->strings_used += a[0].n + 1;
        c.path = dst;
        break;
    }
    case REPLAY_WAIT:
    case REPLAY_END:
        break;
    }
    int err = check_cmd(&ps->st, &c, where, line, d);
    if (err)
        return err;
    replay_script_t *s = ps->out;
    if (s->count == ps->cap) {
        if (s->count >= REPLAY_MAX_COMMANDS)
            return mt_diag_set(d, MT_ERR_LIMIT, "line %u: more than %u commands", line,
                               REPLAY_MAX_COMMANDS);
        size_t cap = ps->cap ? ps->cap * 2 : 64;
        if (cap > REPLAY_MAX_COMMANDS)
            cap = REPLAY_MAX_COMMANDS;
        replay_cmd_t *p = realloc(s->cmds, cap * sizeof *p);
        if (!p)
            return mt_diag_set(d, MT_ERR_NOMEM, "line %u: out of memory for %zu commands", line,
                               cap);
        s->cmds = p;
        ps->cap = cap;
    }
    s->cmds[s->count++] = c;
    return 0;
}

static int parse_header(uint32_t line, const tok_t *tok, size_t ntok, mt_diag_t *d)
{
    if (ntok == 2 && tok_is(tok[0], "morphtable-replay")) {
        if (tok_is(tok[1], "1"))
            return 0;
        uint32_t v;
        if (parse_uint(tok[1], &v))
            return mt_diag_set(d, MT_ERR_UNSUPPORTED,
                               "line %u: replay version %u is not supported (this build reads "
                               "'morphtable-replay %d')",
                               line, v, REPLAY_VERSION);
    }
    return mt_diag_set(d, MT_ERR_FORMAT, "line %u: expected 'morphtable-replay %d'", line,
                       REPLAY_VERSION);
}

static int parse_all(parser_t *ps, const char *text, size_t len, mt_diag_t *d)
{
    size_t pos = 0;
    /* A UTF-8 byte order mark, as some editors write one. */
    if (len >= 3 && memcmp(text, "\xef\xbb\xbf", 3) == 0)
        pos = 3;
    uint32_t line = 0;
    char buf[REPLAY_LINE_MAX + 1];
    while (pos < len || line == 0) {
        line++;
        const char *start = text + pos;
        const char *nl = memchr(start, '\n', len - pos);
        size_t n = nl ? (size_t)(nl - start) : len - pos;
        pos = nl ? pos + n + 1 : len;
        if (n > 0 && start[n - 1] == '\r')
            n--;
        if (n > REPLAY_LINE_MAX)
            return mt_diag_set(d, MT_ERR_LIMIT, "line %u: longer than %d bytes", line,
                               REPLAY_LINE_MAX);
        if (n)
            memcpy(buf, start, n);
        buf[n] = 0;
        for (size_t i = 0; i < n; i++) {
            unsigned char ch = (unsigned char)buf[i];
            if ((ch < 0x20 && ch != '\t') || ch == 0x7f)
                return mt_diag_set(d, MT_ERR_FORMAT,
                                   "line %u: control character 0x%02x at column %zu", line, ch,
                                   i + 1);
        }
        char *hash = strchr(buf, '#');
        if (hash) {
            *hash = 0;
            n = (size_t)(hash - buf);
        }
        tok_t tok[MAX_TOKENS];
        size_t ntok = 0;
        for (size_t i = 0; i < n;) {
            while (i < n && (buf[i] == ' ' || buf[i] == '\t'))
                i++;
            if (i == n)
                break;
            size_t b = i;
            while (i < n && buf[i] != ' ' && buf[i] != '\t')
                i++;
            if (ntok < MAX_TOKENS)
                tok[ntok] = (tok_t){buf + b, i - b};
            ntok++; /* counts past MAX_TOKENS, for the argument-count message */
        }
        int err;
        if (line == 1)
            err = parse_header(line, tok, ntok, d);
        else if (ntok == 0)
            err = 0;
        else
            err = parse_command(ps, line, tok, ntok > MAX_TOKENS ? MAX_TOKENS + 1 : ntok, d);
        if (err)
            return err;
    }
    return 0;
}

int replay_parse(const char *text, size_t len, replay_script_t *out, mt_diag_t *d)
{
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "replay_parse: out is NULL");
    memset(out, 0, sizeof *out);
    if (!text && len)
        return mt_diag_set(d, MT_ERR_INVALID, "replay_parse: text is NULL");
    if (len > REPLAY_MAX_FILE_BYTES)
        return mt_diag_set(d, MT_ERR_LIMIT, "script is %zu bytes, more than the %zu byte limit",
                           len, REPLAY_MAX_FILE_BYTES);
    out->strings = malloc(len + 1);
    if (!out->strings)
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for a %zu byte script", len);
    parser_t ps;
    memset(&ps, 0, sizeof ps);
    ps.out = out;
    int err = parse_all(&ps, text ? text : "", len, d);
    if (err)
        replay_script_free(out);
    return err;
}

int replay_read_text(const char *path, char **text, size_t *len, mt_diag_t *d)
{
    if (text)
        *text = NULL;
    if (len)
        *len = 0;
    if (!text || !len)
        return mt_diag_set(d, MT_ERR_INVALID, "replay_read_text: text or len is NULL");
    if (!path || !*path)
        return mt_diag_set(d, MT_ERR_INVALID, "replay_read: empty path");
    /* The input rules (core/input_file.h): a regular file within the size
     * limit; a FIFO or a device is refused at once instead of hanging. */
    int err = mt_input_read(path, REPLAY_MAX_FILE_BYTES, text, len, d);
    if (err)
        mt_diag_prefix(d, path);
    return err;
}

int replay_read(const char *path, replay_script_t *out, mt_diag_t *d)
{
    if (out)
        memset(out, 0, sizeof *out);
    char *buf;
    size_t n;
    int err = replay_read_text(path, &buf, &n, d);
    if (err)
        return err;
    err = replay_parse(buf, n, out, d);
    free(buf);
    if (err)
        mt_diag_prefix(d, path);
    return err;
}

void replay_script_free(replay_script_t *s)
{
    if (!s)
        return;
    free(s->cmds);
    free(s->strings);
    memset(s, 0, sizeof *s);
}

/* ---- Writer ------------------------------------------------------------ */

/* The shortest decimal that reads back (through the parser's strtod) as the
 * same value; %.9g (float) / %.17g (double) always do. */
static void fmt_float(char *buf, size_t size, float v)
{
    for (int p = 6; p < 9; p++) {
        snprintf(buf, size, "%.*g", p, (double)v);
        if ((float)strtod(buf, NULL) == v)
            return;
    }
    snprintf(buf, size, "%.9g", (double)v);
}

static void fmt_double(char *buf, size_t size, double v)
{
    for (int p = 15; p < 17; p++) {
        snprintf(buf, size, "%.*g", p, v);
        if (strtod(buf, NULL) == v)
            return;
    }
    snprintf(buf, size, "%.17g", v);
}

/* Checks every command first, so nothing is written for a bad recording. */
static int check_all(const replay_cmd_t *cmds, size_t n, const char *who, mt_diag_t *d)
{
    if (!cmds && n)
        return mt_diag_set(d, MT_ERR_INVALID, "%s: cmds is NULL", who);
    if (n > REPLAY_MAX_COMMANDS)
        return mt_diag_set(d, MT_ERR_INVALID, "%s: %zu commands, more than %u", who, n, REPLAY_MAX_COMMANDS);
    check_state_t st;
    memset(&st, 0, sizeof st);
    for (size_t i = 0; i < n; i++) {
        char where[48];
        snprintf(where, sizeof where, "%s: command %zu", who, i);
        if (check_cmd(&st, &cmds[i], where, (uint32_t)i, d))
            return MT_ERR_INVALID;
    }
    return 0;
}

/* A comment as the parser will read it back: one line, no control
 * characters, bounded so that the line stays under REPLAY_LINE_MAX. */
static void put_comment(FILE *f, const char *text)
{
    fputs("# ", f);
    for (size_t i = 0; text[i] && i < REPLAY_NOTE_MAX; i++) {
        unsigned char ch = (unsigned char)text[i];
        fputc(ch < 0x20 || ch == 0x7f ? ' ' : ch, f);
    }
}

static void emit(FILE *f, const replay_cmd_t *cmds, size_t n, const replay_write_desc_t *desc)
{
    fprintf(f, "morphtable-replay %d\n", REPLAY_VERSION);
    if (desc && desc->preface && *desc->preface) {
        put_comment(f, desc->preface);
        fputc('\n', f);
    }
    for (size_t i = 0; i < n; i++) {
        const replay_cmd_t *c = &cmds[i];
        char t[40], a[40], b[40];
        fmt_double(t, sizeof t, c->time_ms);
        fprintf(f, "%s %s", t, spec_of(c->kind)->name);
        switch (c->kind) {
        case REPLAY_SIZE:
            fprintf(f, " %u %u", c->width, c->height);
            break;
        case REPLAY_DOWN:
        case REPLAY_MOVE:
            fmt_float(a, sizeof a, c->x);
            fmt_float(b, sizeof b, c->y);
            fprintf(f, " %u %s %s", c->slot, a, b);
            break;
        case REPLAY_UP:
        case REPLAY_CANCEL:
            fprintf(f, " %u", c->slot);
            break;
        case REPLAY_UI:
            fprintf(f, " %s", c->name);
            if (c->value_kind == REPLAY_VALUE_ON) {
                fputs(" on", f);
            } else if (c->value_kind == REPLAY_VALUE_OFF) {
                fputs(" off", f);
            } else if (c->value_kind == REPLAY_VALUE_NUMBER) {
                fmt_double(a, sizeof a, c->value);
                fprintf(f, " %s", a);
            }
            break;
        case REPLAY_CAPTURE:
            fprintf(f, " %s", c->path);
            break;
        case REPLAY_WAIT:
        case REPLAY_END:
            break;
        }
        if (desc && desc->note) {
            char note[REPLAY_NOTE_MAX + 1] = "";
            desc->note(desc->user, i, note, sizeof note);
            if (note[0]) {
                fputs("  ", f);
                put_comment(f, note);
            }
        }
        fputc('\n', f);
    }
}

int replay_format(const replay_cmd_t *cmds, size_t n, const replay_write_desc_t *desc, char **text, size_t *len,
                  mt_diag_t *d)
{
    if (!text || !len)
        return mt_diag_set(d, MT_ERR_INVALID, "replay_format: text or len is NULL");
    *text = NULL;
    *len = 0;
    int err = check_all(cmds, n, "replay_format", d);
    if (err)
        return err;
    char *buf = NULL;
    size_t size = 0;
    FILE *f = open_memstream(&buf, &size);
    if (!f)
        return mt_diag_set(d, MT_ERR_NOMEM, "replay_format: out of memory for %zu commands", n);
    emit(f, cmds, n, desc);
    bool bad = ferror(f) != 0;
    if (fclose(f) != 0 || bad || !buf) {
        free(buf);
        return mt_diag_set(d, MT_ERR_NOMEM, "replay_format: out of memory for %zu commands", n);
    }
    *text = buf;
    *len = size;
    return 0;
}

int replay_write_ex(const char *path, const replay_cmd_t *cmds, size_t n, const replay_write_desc_t *desc,
                    mt_diag_t *d)
{
    if (!path || !*path)
        return mt_diag_set(d, MT_ERR_INVALID, "replay_write: empty path");
    int err = check_all(cmds, n, "replay_write", d);
    if (err)
        return err;
    atomic_file_t af;
    if ((err = atomic_file_open(&af, path, d)))
        return err;
    emit(af.f, cmds, n, desc);
    if (ferror(af.f)) {
        atomic_file_abort(&af);
        return mt_diag_set(d, MT_ERR_IO, "%s: write failed", path);
    }
    return atomic_file_commit(&af, d);
}

int replay_write(const char *path, const replay_cmd_t *cmds, size_t n, mt_diag_t *d)
{
    return replay_write_ex(path, cmds, n, NULL, d);
}

/* ---- Player ------------------------------------------------------------ */

/* Tolerance when comparing a command's time with a step's: k*dt is rounded,
 * and a command exactly on a step boundary (100 ms at dt = 1/60 s, k = 6)
 * must land in that step, not the next. */
#define DUE_EPS_MS 1e-6

int replay_player_init(replay_player_t *p, const replay_cmd_t *cmds, size_t n, double dt,
                       mt_diag_t *d)
{
    if (!p)
        return mt_diag_set(d, MT_ERR_INVALID, "replay_player_init: player is NULL");
    memset(p, 0, sizeof *p);
    if (!cmds && n)
        return mt_diag_set(d, MT_ERR_INVALID, "replay_player_init: cmds is NULL");
    if (!isfinite(dt) || dt <= 0)
        return mt_diag_set(d, MT_ERR_INVALID,
                           "replay_player_init: time step %g s must be finite and > 0", dt);
    p->cmds = cmds;
    p->count = n;
    p->dt = dt;
    return 0;
}

int replay_events_until(replay_player_t *p, double t_end, replay_callback_t cb, void *user)
{
    if (!p || !cb || p->dt <= 0 || !isfinite(t_end))
        return MT_ERR_INVALID;
    for (;;) {
        double t = (double)p->step * p->dt;
        if (t > t_end + 1e-9)
            return 0;
        while (p->next < p->count && p->cmds[p->next].time_ms <= t * 1000.0 + DUE_EPS_MS) {
            const replay_cmd_t *c = &p->cmds[p->next++];
            input_event_t ev = {.slot = c->slot, .time = c->time_ms / 1000.0};
            bool touch = true;
            switch (c->kind) {
            case REPLAY_DOWN:
                ev.type = INPUT_DOWN;
                ev.x = c->x;
                ev.y = c->y;
                break;
            case REPLAY_MOVE:
                ev.type = INPUT_MOTION;
                ev.x = c->x;
                ev.y = c->y;
                break;
            case REPLAY_UP:
                ev.type = INPUT_UP;
                break;
            case REPLAY_CANCEL:
                ev.type = INPUT_CANCEL;
                break;
            default:
                touch = false;
                break;
            }
            int r = cb(user, touch ? &ev : NULL, c);
            if (r)
                return r;
        }
        p->step++;
        input_event_t frame = {.type = INPUT_FRAME, .time = t};
        int r = cb(user, &frame, NULL);
        if (r)
            return r;
    }
}

bool replay_player_done(const replay_player_t *p)
{
    return !p || p->next >= p->count;
}
