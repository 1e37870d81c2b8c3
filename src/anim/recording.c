/* Recordings: layers of replay commands, their merge into one stream (slots remapped), and the tagged replay-script file (see recording.h). */
#include "anim/recording.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- layers ------------------------------------------------------------------ */

void recording_layer_init(recording_layer_t *l, double start_ms)
{
    memset(l, 0, sizeof *l);
    l->start_ms = l->end_ms = start_ms;
}

void recording_layer_free(recording_layer_t *l)
{
    if (!l)
        return;
    free(l->cmds);
    memset(l, 0, sizeof *l);
}

static bool is_touch(replay_kind_t k)
{
    return k == REPLAY_DOWN || k == REPLAY_MOVE || k == REPLAY_UP || k == REPLAY_CANCEL;
}

int recording_layer_append(recording_layer_t *l, const replay_cmd_t *c, mt_diag_t *d)
{
    if (!l || !c)
        return mt_diag_set(d, MT_ERR_INVALID, "recording_layer_append: NULL argument");
    if (!is_touch(c->kind) && c->kind != REPLAY_UI)
        return mt_diag_set(d, MT_ERR_INVALID, "a layer holds touches and ui commands, not kind %d", (int)c->kind);
    double last = l->count ? l->cmds[l->count - 1].time_ms : l->start_ms;
    if (!isfinite(c->time_ms) || c->time_ms < last || c->time_ms > REPLAY_MAX_TIME_MS)
        return mt_diag_set(d, MT_ERR_INVALID, "time %.17g ms is before the layer's last command (%.17g ms) or out of range",
                           c->time_ms, last);
    if (c->kind == REPLAY_UI && !c->name)
        return mt_diag_set(d, MT_ERR_INVALID, "a ui command without a name");
    uint32_t bit = 0;
    if (is_touch(c->kind)) {
        if (c->slot >= INPUT_MAX_SLOTS)
            return mt_diag_set(d, MT_ERR_INVALID, "slot %u out of range (0 .. %d)", c->slot, INPUT_MAX_SLOTS - 1);
        bit = 1u << c->slot;
        bool down = (l->down_mask & bit) != 0;
        if (c->kind == REPLAY_DOWN ? down : !down)
            return mt_diag_set(d, MT_ERR_INVALID, "%s on slot %u, which is %s in this layer",
                               c->kind == REPLAY_DOWN ? "down" : "move/up/cancel", c->slot, down ? "down" : "not down");
    }
    if (l->count == l->cap) {
        if (l->count >= REPLAY_MAX_COMMANDS)
            return mt_diag_set(d, MT_ERR_LIMIT, "a layer holds at most %u commands", REPLAY_MAX_COMMANDS);
        size_t cap = l->cap ? 2 * l->cap : 256;
        replay_cmd_t *p = realloc(l->cmds, cap * sizeof *p);
        if (!p)
            return mt_diag_set(d, MT_ERR_NOMEM, "out of memory for %zu recorded commands", cap);
        l->cmds = p;
        l->cap = cap;
    }
    replay_cmd_t *dst = &l->cmds[l->count++];
    *dst = *c;
    dst->line = 0;
    dst->path = NULL;
    if (c->kind == REPLAY_DOWN)
        l->down_mask |= bit;
    else if (c->kind == REPLAY_UP || c->kind == REPLAY_CANCEL)
        l->down_mask &= ~bit;
    if (c->time_ms > l->end_ms)
        l->end_ms = c->time_ms;
    return 0;
}

int recording_layer_close(recording_layer_t *l, double end_ms, mt_diag_t *d)
{
    if (!l)
        return mt_diag_set(d, MT_ERR_INVALID, "recording_layer_close: NULL layer");
    double last = l->count ? l->cmds[l->count - 1].time_ms : l->start_ms;
    if (!(end_ms >= last))
        end_ms = last;
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++) {
        if (!(l->down_mask & (1u << s)))
            continue;
        replay_cmd_t up = {.time_ms = end_ms, .kind = REPLAY_UP, .slot = s};
        int err = recording_layer_append(l, &up, d);
        if (err)
            return err;
    }
    l->end_ms = end_ms;
    return 0;
}

/* ---- recordings ---------------------------------------------------------------- */

void recording_init(recording_t *r) { memset(r, 0, sizeof *r); }

void recording_free(recording_t *r)
{
    if (!r)
        return;
    for (uint32_t i = 0; i < r->layer_count; i++)
        recording_layer_free(&r->layers[i]);
    memset(r, 0, sizeof *r);
}

int recording_preamble_add(recording_t *r, const replay_cmd_t *c, mt_diag_t *d)
{
    if (!r || !c || (c->kind != REPLAY_SIZE && c->kind != REPLAY_UI) || (c->kind == REPLAY_UI && !c->name))
        return mt_diag_set(d, MT_ERR_INVALID, "the preamble holds `size` and `ui` commands only");
    if (r->preamble_count >= RECORDING_PREAMBLE_MAX)
        return mt_diag_set(d, MT_ERR_LIMIT, "more than %u preamble commands", RECORDING_PREAMBLE_MAX);
    replay_cmd_t *p = &r->preamble[r->preamble_count++];
    *p = *c;
    p->time_ms = 0.0;
    p->line = 0;
    p->path = NULL;
    return 0;
}

int recording_add_layer(recording_t *r, recording_layer_t *l, mt_diag_t *d)
{
    if (!r || !l)
        return mt_diag_set(d, MT_ERR_INVALID, "recording_add_layer: NULL argument");
    if (r->layer_count >= RECORDING_MAX_LAYERS)
        return mt_diag_set(d, MT_ERR_LIMIT, "a recording holds at most %u layers", RECORDING_MAX_LAYERS);
    r->layers[r->layer_count++] = *l;
    memset(l, 0, sizeof *l);
    return 0;
}

int recording_remove_layer(recording_t *r, uint32_t index, mt_diag_t *d)
{
    if (!r || index >= r->layer_count)
        return mt_diag_set(d, MT_ERR_RANGE, "no layer %u (the recording has %u)", index + 1, r ? r->layer_count : 0);
    recording_layer_free(&r->layers[index]);
    memmove(&r->layers[index], &r->layers[index + 1], sizeof r->layers[0] * (r->layer_count - index - 1));
    r->layer_count--;
    memset(&r->layers[r->layer_count], 0, sizeof r->layers[0]);
    return 0;
}

double recording_end_ms(const recording_t *r)
{
    double end = RECORDING_LEAD_MS;
    for (uint32_t i = 0; r && i < r->layer_count; i++)
        end = fmax(end, r->layers[i].end_ms);
    return end;
}

size_t recording_command_count(const recording_t *r)
{
    size_t n = 0;
    for (uint32_t i = 0; r && i < r->layer_count; i++)
        n += r->layers[i].count;
    return n;
}

/* ---- the merged stream ------------------------------------------------------- */

typedef struct entry {
    double time;
    uint32_t layer;
    uint32_t index; /* in the layer; the start mark sorts first, the end mark last */
    uint64_t order; /* index + 1, 0 for the start mark, count + 1 for the end mark */
} entry_t;

static int entry_cmp(const void *pa, const void *pb)
{
    const entry_t *a = pa, *b = pb;
    if (a->time != b->time)
        return a->time < b->time ? -1 : 1;
    if (a->layer != b->layer)
        return a->layer > b->layer ? -1 : 1; /* newest first */
    return a->order < b->order ? -1 : a->order > b->order;
}

void recording_stream_free(recording_stream_t *s)
{
    if (!s)
        return;
    free(s->cmds);
    free(s->layer);
    free(s->index);
    memset(s, 0, sizeof *s);
}

int recording_merge(const recording_t *r, uint32_t layer_mask, recording_stream_t *out, mt_diag_t *d)
{
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "recording_merge: out is NULL");
    memset(out, 0, sizeof *out);
    if (!r)
        return mt_diag_set(d, MT_ERR_INVALID, "recording_merge: recording is NULL");
    size_t n = 0;
    for (uint32_t i = 0; i < r->layer_count; i++)
        if (layer_mask & (1u << i))
            n += r->layers[i].count + 2;
    entry_t *e = malloc(sizeof *e * (n ? n : 1));
    out->cmds = malloc(sizeof *out->cmds * (n ? n : 1));
    out->layer = malloc(n ? n : 1);
    out->index = malloc(sizeof *out->index * (n ? n : 1));
    if (!e || !out->cmds || !out->layer || !out->index) {
        free(e);
        recording_stream_free(out);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory merging %zu recorded commands", n);
    }
    size_t k = 0;
    for (uint32_t i = 0; i < r->layer_count; i++) {
        const recording_layer_t *l = &r->layers[i];
        if (!(layer_mask & (1u << i)))
            continue;
        e[k++] = (entry_t){.time = l->start_ms, .layer = i, .index = RECORDING_MARK_START, .order = 0};
        for (size_t j = 0; j < l->count; j++)
            e[k++] = (entry_t){.time = l->cmds[j].time_ms, .layer = i, .index = (uint32_t)j, .order = j + 1};
        e[k++] = (entry_t){.time = l->end_ms, .layer = i, .index = RECORDING_MARK_END, .order = l->count + 1};
    }
    /* qsort is not stable, but the keys are unique (layer, order). */
    qsort(e, n, sizeof *e, entry_cmp);

    /* Slots: held[s] is the (layer, layer slot) of the finger on stream slot s. */
    int16_t map[RECORDING_MAX_LAYERS][INPUT_MAX_SLOTS]; /* layer slot -> stream slot, -1 up, -2 dropped */
    int16_t held[INPUT_MAX_SLOTS];                      /* stream slot -> layer * 64 + slot, -1 free */
    for (uint32_t i = 0; i < RECORDING_MAX_LAYERS; i++)
        for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
            map[i][s] = -1;
    for (uint32_t s = 0; s < INPUT_MAX_SLOTS; s++)
        held[s] = -1;
    size_t m = 0;
    for (size_t i = 0; i < n; i++) {
        const recording_layer_t *l = &r->layers[e[i].layer];
        replay_cmd_t c;
        if (e[i].index == RECORDING_MARK_START || e[i].index == RECORDING_MARK_END)
            c = (replay_cmd_t){.time_ms = e[i].time, .kind = REPLAY_WAIT};
        else
            c = l->cmds[e[i].index];
        if (is_touch(c.kind)) {
            int16_t *slot = &map[e[i].layer][c.slot];
            if (c.kind == REPLAY_DOWN) {
                int s = held[c.slot] < 0 ? (int)c.slot : -1;
                for (uint32_t t = 0; s < 0 && t < INPUT_MAX_SLOTS; t++)
                    if (held[t] < 0)
                        s = (int)t;
                if (s < 0) {
                    *slot = -2;
                    out->dropped++;
                    continue;
                }
                out->remapped += (uint32_t)s != c.slot;
                held[s] = (int16_t)(e[i].layer * 64 + c.slot);
                *slot = (int16_t)s;
            }
            if (*slot < 0) { /* a dropped finger (or, defensively, one never pressed) */
                if (c.kind == REPLAY_UP || c.kind == REPLAY_CANCEL)
                    *slot = -1;
                continue;
            }
            uint32_t s = (uint32_t)*slot;
            if (c.kind == REPLAY_UP || c.kind == REPLAY_CANCEL) {
                held[s] = -1;
                *slot = -1;
            }
            c.slot = s;
        }
        c.line = 0;
        out->cmds[m] = c;
        out->layer[m] = (uint8_t)e[i].layer;
        out->index[m] = e[i].index;
        m++;
    }
    out->count = m;
    free(e);
    return 0;
}

/* ---- the file -------------------------------------------------------------------- */

typedef struct script {
    replay_cmd_t *cmds;
    int32_t *tag; /* -1: none, -2: the start mark, else the layer index */
    size_t count;
} script_t;

static void script_free(script_t *s)
{
    free(s->cmds);
    free(s->tag);
    memset(s, 0, sizeof *s);
}

static int to_script(const recording_t *r, script_t *out, mt_diag_t *d)
{
    memset(out, 0, sizeof *out);
    recording_stream_t st;
    int err = recording_merge(r, UINT32_MAX, &st, d);
    if (err)
        return err;
    size_t n = r->preamble_count + 1 + st.count;
    out->cmds = malloc(sizeof *out->cmds * n);
    out->tag = malloc(sizeof *out->tag * n);
    if (!out->cmds || !out->tag) {
        recording_stream_free(&st);
        script_free(out);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory writing %zu commands", n);
    }
    for (uint32_t i = 0; i < r->preamble_count; i++) {
        out->cmds[out->count] = r->preamble[i];
        out->tag[out->count++] = -1;
    }
    /* A recording read from a script without a start line may begin before the lead-in. */
    double start = RECORDING_LEAD_MS;
    for (uint32_t i = 0; i < r->layer_count; i++)
        start = fmin(start, r->layers[i].start_ms);
    out->cmds[out->count] = (replay_cmd_t){.time_ms = start, .kind = REPLAY_WAIT};
    out->tag[out->count++] = -2;
    for (size_t i = 0; i < st.count; i++) {
        out->cmds[out->count] = st.cmds[i];
        out->tag[out->count++] = st.layer[i];
    }
    recording_stream_free(&st);
    return 0;
}

static void note_of(void *user, size_t i, char *buf, size_t size)
{
    const script_t *s = user;
    if (s->tag[i] == -2)
        snprintf(buf, size, "start");
    else if (s->tag[i] >= 0)
        snprintf(buf, size, "L%d", s->tag[i] + 1);
}

static void preface_of(const recording_t *r, char *buf, size_t size)
{
    snprintf(buf, size,
             "morphtable recording: %u layer%s, %.2f s. A line ending in '# L<n>' belongs to layer n; "
             "the performance starts at '# start'.",
             r->layer_count, r->layer_count == 1 ? "" : "s", (recording_end_ms(r) - RECORDING_LEAD_MS) / 1000.0);
}

int recording_format(const recording_t *r, char **text, size_t *len, mt_diag_t *d)
{
    if (!r)
        return mt_diag_set(d, MT_ERR_INVALID, "recording_format: recording is NULL");
    script_t s;
    int err = to_script(r, &s, d);
    if (err)
        return err;
    char preface[256];
    preface_of(r, preface, sizeof preface);
    replay_write_desc_t desc = {.preface = preface, .note = note_of, .user = &s};
    err = replay_format(s.cmds, s.count, &desc, text, len, d);
    script_free(&s);
    return err;
}

int recording_write(const char *path, const recording_t *r, mt_diag_t *d)
{
    if (!r)
        return mt_diag_set(d, MT_ERR_INVALID, "recording_write: recording is NULL");
    script_t s;
    int err = to_script(r, &s, d);
    if (err)
        return err;
    char preface[256];
    preface_of(r, preface, sizeof preface);
    replay_write_desc_t desc = {.preface = preface, .note = note_of, .user = &s};
    err = replay_write_ex(path, s.cmds, s.count, &desc, d);
    script_free(&s);
    return err;
}

/* ---- reading ---------------------------------------------------------------------- */

/* The tag of each line: -1 none, -2 "start", n >= 1 for "L<n>", TAG_BAD for a
 * comment that is one word starting with 'L' but not a layer number in
 * 1..RECORDING_MAX_TAG ("L0", "Lx", "L4294967297"): a typo there would
 * otherwise move the line into the wrong layer, or out of every layer,
 * without a word. Lines are split as the parser splits them (LF, an optional
 * CR before it). */
#define TAG_BAD (-3)
typedef struct tags {
    int32_t *of_line; /* index line - 1 */
    uint32_t lines;
} tags_t;

static int32_t parse_tag(const char *s, size_t n)
{
    const char *hash = memchr(s, '#', n);
    if (!hash)
        return -1;
    const char *p = hash + 1, *end = s + n;
    while (p < end && (*p == ' ' || *p == '\t'))
        p++;
    const char *q = end;
    while (q > p && (q[-1] == ' ' || q[-1] == '\t' || q[-1] == '\r'))
        q--;
    if (q - p == 5 && !memcmp(p, "start", 5))
        return -2;
    if (q == p || p[0] != 'L')
        return -1;
    for (const char *c = p; c < q; c++)
        if (*c == ' ' || *c == '\t')
            return -1; /* several words: an ordinary comment */
    int64_t v = 0;
    for (const char *c = p + 1; c < q; c++) {
        if (!isdigit((unsigned char)*c) || v > RECORDING_MAX_TAG)
            return TAG_BAD;
        v = v * 10 + (*c - '0');
    }
    return q - p >= 2 && v >= 1 && v <= RECORDING_MAX_TAG ? (int32_t)v : TAG_BAD;
}

static int tags_scan(const char *text, size_t len, tags_t *t)
{
    uint32_t lines = 1;
    for (size_t i = 0; i < len; i++)
        lines += text[i] == '\n';
    t->of_line = malloc(sizeof *t->of_line * lines);
    if (!t->of_line)
        return MT_ERR_NOMEM;
    t->lines = lines;
    size_t pos = 0;
    for (uint32_t l = 0; l < lines; l++) {
        const char *nl = pos < len ? memchr(text + pos, '\n', len - pos) : NULL;
        size_t n = nl ? (size_t)(nl - (text + pos)) : len - pos;
        t->of_line[l] = parse_tag(text + pos, n);
        pos += n + 1;
    }
    return 0;
}

/* Layer numbers as found ("L3") -> layer indices in order of the numbers. */
typedef struct layer_ids {
    int32_t number[RECORDING_MAX_LAYERS];
    uint32_t count;
} layer_ids_t;

/* The comment of line `line` (1-based), for a message: from its '#' to the
 * end of the line, at most 40 bytes. */
static void tag_text(const char *text, size_t len, uint32_t line, char *buf, size_t size)
{
    size_t pos = 0;
    for (uint32_t l = 1; l < line && pos < len; l++) {
        const char *nl = memchr(text + pos, '\n', len - pos);
        pos = nl ? (size_t)(nl - text) + 1 : len;
    }
    const char *nl = pos < len ? memchr(text + pos, '\n', len - pos) : NULL;
    size_t n = nl ? (size_t)(nl - (text + pos)) : len - pos;
    const char *hash = memchr(text + pos, '#', n);
    size_t k = hash ? n - (size_t)(hash - (text + pos)) : 0;
    while (k && (hash[k - 1] == '\r' || hash[k - 1] == ' ' || hash[k - 1] == '\t'))
        k--;
    snprintf(buf, size, "%.*s", (int)(k > 40 ? 40 : k), hash ? hash : "");
}

int recording_parse(const char *text, size_t len, recording_t *out, mt_diag_t *d)
{
    if (!out)
        return mt_diag_set(d, MT_ERR_INVALID, "recording_parse: out is NULL");
    recording_init(out);
    replay_script_t sc;
    int err = replay_parse(text, len, &sc, d);
    if (err)
        return err;
    tags_t tags = {0};
    if (tags_scan(text, len, &tags)) {
        replay_script_free(&sc);
        return mt_diag_set(d, MT_ERR_NOMEM, "out of memory reading a recording");
    }
#define TAG(c) ((c)->line >= 1 && (c)->line <= tags.lines ? tags.of_line[(c)->line - 1] : -1)
    /* The start mark, and the layer numbers in use (sorted). */
    size_t start = sc.count;
    for (size_t i = 0; i < sc.count && start == sc.count; i++)
        if (sc.cmds[i].kind == REPLAY_WAIT && TAG(&sc.cmds[i]) == -2)
            start = i;
    layer_ids_t ids = {.count = 0};
    for (size_t i = 0; i < sc.count && !err; i++) {
        int32_t t = TAG(&sc.cmds[i]);
        if (t == TAG_BAD) {
            char tag[48];
            tag_text(text, len, sc.cmds[i].line, tag, sizeof tag);
            err = mt_diag_set(d, MT_ERR_FORMAT, "line %u: bad layer tag '%s' (expected '# L<n>' with n from 1 to %d)",
                              sc.cmds[i].line, tag, RECORDING_MAX_TAG);
            break;
        }
        if (t < 1)
            continue;
        if (i < start && start < sc.count) {
            err = mt_diag_set(d, MT_ERR_FORMAT, "line %u: a layer line (# L%d) before the '# start' line (%u)",
                              sc.cmds[i].line, t, sc.cmds[start].line);
            break;
        }
        bool known = false;
        for (uint32_t k = 0; k < ids.count; k++)
            known |= ids.number[k] == t;
        if (known)
            continue;
        if (ids.count == RECORDING_MAX_LAYERS) {
            err = mt_diag_set(d, MT_ERR_LIMIT, "line %u: more than %u layers", sc.cmds[i].line, RECORDING_MAX_LAYERS);
            break;
        }
        uint32_t k = ids.count++;
        while (k > 0 && ids.number[k - 1] > t) {
            ids.number[k] = ids.number[k - 1];
            k--;
        }
        ids.number[k] = t;
    }
    /* Untagged touches or ui lines after the start: layer 1 (the lowest number). */
    bool untagged = false;
    size_t first = start < sc.count ? start + 1 : 0;
    for (size_t i = first; i < sc.count && !err; i++) {
        const replay_cmd_t *c = &sc.cmds[i];
        if (TAG(c) == -1 && (is_touch(c->kind) || (c->kind == REPLAY_UI && !(start == sc.count && c->time_ms == 0.0))))
            untagged = true;
    }
    if (!err && untagged && ids.count == 0)
        ids.number[ids.count++] = 1;
    uint32_t nl = ids.count;
    bool seen[RECORDING_MAX_LAYERS] = {false};
    double lo[RECORDING_MAX_LAYERS], hi[RECORDING_MAX_LAYERS];
    for (uint32_t k = 0; k < nl; k++) {
        recording_layer_init(&out->layers[k], 0.0);
        lo[k] = INFINITY;
        hi[k] = -INFINITY;
    }
    out->layer_count = nl;
    for (size_t i = 0; i < sc.count && !err; i++) {
        const replay_cmd_t *c = &sc.cmds[i];
        int32_t t = TAG(c);
        bool before = start < sc.count ? i < start : (c->time_ms == 0.0 && (c->kind == REPLAY_UI || c->kind == REPLAY_SIZE) &&
                                                      t == -1);
        if (i == start)
            continue;
        if (before) {
            if (is_touch(c->kind)) {
                err = mt_diag_set(d, MT_ERR_FORMAT,
                                  "line %u: a touch before the '# start' line (%u); the performance starts there",
                                  c->line, sc.cmds[start].line);
            } else if (c->kind == REPLAY_UI || c->kind == REPLAY_SIZE) {
                if ((err = recording_preamble_add(out, c, d)))
                    mt_diag_set(d, err, "line %u: more than %u preamble lines (before '# start')", c->line,
                                RECORDING_PREAMBLE_MAX);
            }
            continue;
        }
        uint32_t k = 0;
        if (t >= 1) {
            while (ids.number[k] != t)
                k++;
        } else if (!is_touch(c->kind) && c->kind != REPLAY_UI) {
            continue; /* untagged wait, capture, end, size: not part of a layer */
        } else if (c->kind == REPLAY_UI && start == sc.count && c->time_ms == 0.0) {
            continue; /* handled above as the preamble */
        }
        recording_layer_t *l = &out->layers[k];
        lo[k] = fmin(lo[k], c->time_ms);
        hi[k] = fmax(hi[k], c->time_ms);
        if (c->kind == REPLAY_WAIT || c->kind == REPLAY_CAPTURE || c->kind == REPLAY_END || c->kind == REPLAY_SIZE) {
            seen[k] = true;
            continue; /* a layer's waits mark its extent */
        }
        if (!seen[k]) {
            l->start_ms = l->end_ms = c->time_ms;
            seen[k] = true;
        }
        mt_diag_t why = {{0}};
        if ((err = recording_layer_append(l, c, &why))) {
            err = mt_diag_set(d, err == MT_ERR_INVALID ? MT_ERR_FORMAT : err, "line %u: layer %u: %s%s", c->line,
                              (unsigned)ids.number[k], why.msg,
                              err == MT_ERR_INVALID ? " (each layer presses and lifts its own fingers)" : "");
        }
    }
    for (uint32_t k = 0; k < nl && !err; k++) {
        recording_layer_t *l = &out->layers[k];
        if (isfinite(lo[k])) {
            l->start_ms = lo[k];
            l->end_ms = hi[k];
        }
    }
#undef TAG
    free(tags.of_line);
    replay_script_free(&sc);
    if (err)
        recording_free(out);
    return err;
}

int recording_read(const char *path, recording_t *out, mt_diag_t *d)
{
    if (out)
        recording_init(out);
    char *text;
    size_t len;
    int err = replay_read_text(path, &text, &len, d);
    if (err)
        return err;
    err = recording_parse(text, len, out, d);
    free(text);
    if (err)
        mt_diag_prefix(d, path);
    return err;
}
