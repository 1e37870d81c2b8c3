/* Recordings (DESIGN §6): a performance as layers of replay commands, their merge into one replay stream, and the recording file (a replay script whose lines say their layer). Pure: no ECS. */
#ifndef MT_ANIM_RECORDING_H
#define MT_ANIM_RECORDING_H

#include "core/error.h"
#include "input/replay.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* What a recording is. Record captures, per frame of the fixed time step,
 * the touch events the touch system handled (down / move / up / cancel with
 * the slot it saw, positions in [0,1]²) and the `ui` commands that changed a
 * setting; everything the app shows (handle targets, the widget and global
 * transform, modes) follows from them deterministically, so playing the
 * events back re-simulates the performance exactly (DESIGN §6, "play it back
 * exactly"). A layer is one take; layers recorded while the others play are
 * merged by time.
 *
 * Time: every command time is on the recording's clock in milliseconds, which
 * is also the time in the recording's replay script: the performance starts at
 * RECORDING_LEAD_MS (the lead-in gives a freshly started headless app the
 * frames it needs to prepare the parts, as the live app had when Record was
 * pressed) and a command at time t happened t − RECORDING_LEAD_MS after the
 * start. Commands keep the time of the frame they were handled in, so a
 * replay puts each in the same frame.
 *
 * The file (docs/replay-format.md, "Recordings"):
 *
 *     morphtable-replay 1
 *     # morphtable recording: 2 layers, 3.25 s. Lines ending in '# L<n>' ...
 *     0 size 1280 800
 *     0 ui reset
 *     0 ui animation on          (the settings at the start: the preamble)
 *     500 wait  # start
 *     500 wait  # L1             (a layer's first and last lines are waits:
 *     516.66 down 0 0.5 0.4  # L1  its extent on the timeline)
 *     ...
 *
 * Thread-safety: every function is safe on distinct objects. */

#define RECORDING_LEAD_MS 500.0
#define RECORDING_MAX_LAYERS 16u
#define RECORDING_PREAMBLE_MAX 24u
#define RECORDING_MAX_TAG 999999 /* the largest n of a '# L<n>' tag */

/* One take: commands in time order, kinds DOWN, MOVE, UP, CANCEL and UI
 * (`name` one of replay_ui_names). Each finger goes down and up inside the
 * layer. */
typedef struct recording_layer {
    replay_cmd_t *cmds; /* owned */
    size_t count, cap;
    double start_ms, end_ms; /* extent, start_ms <= every command time <= end_ms */
    uint32_t down_mask;      /* slots down after the last command */
} recording_layer_t;

typedef struct recording {
    /* At time 0, before the lead-in: `size`, then `ui` commands that put a
     * fresh app in the state the performance starts from. */
    replay_cmd_t preamble[RECORDING_PREAMBLE_MAX];
    uint32_t preamble_count;
    recording_layer_t layers[RECORDING_MAX_LAYERS]; /* oldest first */
    uint32_t layer_count;
} recording_t;

/* ---- layers ---------------------------------------------------------------- */

/* An empty layer starting at `start_ms`. */
void recording_layer_init(recording_layer_t *l, double start_ms);
/* Frees the commands and zeroes *l. NULL-safe. */
void recording_layer_free(recording_layer_t *l);
/* Appends a copy of `c` (its `line` is cleared, `path` must be NULL). Returns
 * 0; MT_ERR_INVALID for a kind a layer does not hold, a time before the last
 * command's or the start, a non-finite time, a slot >= INPUT_MAX_SLOTS, a
 * down on a slot that is down or a move/up/cancel on one that is not (`d`
 * says which); MT_ERR_LIMIT past REPLAY_MAX_COMMANDS; MT_ERR_NOMEM. */
int recording_layer_append(recording_layer_t *l, const replay_cmd_t *c, mt_diag_t *d);
/* Ends the take at `end_ms` (>= the last command): every finger still down
 * gets an `up` there, so that the layer is complete on its own. Returns 0,
 * MT_ERR_INVALID or MT_ERR_NOMEM. */
int recording_layer_close(recording_layer_t *l, double end_ms, mt_diag_t *d);

/* ---- recordings ------------------------------------------------------------ */

/* Zeroes *r (no layers, no preamble). */
void recording_init(recording_t *r);
/* Frees every layer and zeroes *r. NULL-safe. */
void recording_free(recording_t *r);
/* Appends a preamble command (kind SIZE or UI; its time is set to 0).
 * MT_ERR_INVALID or MT_ERR_LIMIT (RECORDING_PREAMBLE_MAX). */
int recording_preamble_add(recording_t *r, const replay_cmd_t *c, mt_diag_t *d);
/* Moves *l in as the newest layer (*l is zeroed). MT_ERR_LIMIT when
 * RECORDING_MAX_LAYERS are there (then *l is left to the caller). */
int recording_add_layer(recording_t *r, recording_layer_t *l, mt_diag_t *d);
/* Removes layer `index` (0 = oldest) and frees it; the newer ones move down.
 * MT_ERR_RANGE for an index >= layer_count. */
int recording_remove_layer(recording_t *r, uint32_t index, mt_diag_t *d);
/* The end of the latest layer; RECORDING_LEAD_MS with no layers. */
double recording_end_ms(const recording_t *r);
/* Commands in all layers. */
size_t recording_command_count(const recording_t *r);

/* ---- the merged stream ------------------------------------------------------
 * All layers as one time-ordered stream: sorted by time, and at equal times
 * the newest layer first (a take sees its own live events before the
 * layers it plays over, in the same frame) and each layer in its own order.
 * Each layer's start and end are in it as `wait` commands (index
 * RECORDING_MARK_START / _END). Slots: a finger keeps its layer's slot when
 * no finger of another layer holds it at its down, else it gets the lowest
 * free slot for its whole life (layers recorded apart may use the same
 * slots); a finger that finds all INPUT_MAX_SLOTS held is left out (counted
 * in `dropped`). */
#define RECORDING_MARK_START UINT32_MAX
#define RECORDING_MARK_END (UINT32_MAX - 1u)

typedef struct recording_stream {
    replay_cmd_t *cmds; /* count commands, slots remapped */
    uint8_t *layer;     /* layer of each command */
    uint32_t *index;    /* its index in that layer, or a RECORDING_MARK_* */
    size_t count;
    uint32_t remapped;  /* fingers moved to another slot */
    uint32_t dropped;   /* fingers left out (no free slot) */
} recording_stream_t;

/* Builds the stream of `r` into *out (zeroed first; freed by
 * recording_stream_free, also after a failure). `layer_mask` selects the
 * layers (bit i: layer i; UINT32_MAX: all). Returns 0 or MT_ERR_NOMEM. */
int recording_merge(const recording_t *r, uint32_t layer_mask, recording_stream_t *out, mt_diag_t *d);
void recording_stream_free(recording_stream_t *s);

/* ---- the file -------------------------------------------------------------- */

/* The replay script of `r`: the preamble, `LEAD wait # start`, the merged
 * stream with each line tagged "# L<n>" (n = layer index + 1), in memory
 * (*text malloc'd, NUL-terminated; *len bytes). Returns 0, MT_ERR_INVALID (the
 * commands break a replay rule, `d` says which) or MT_ERR_NOMEM. */
int recording_format(const recording_t *r, char **text, size_t *len, mt_diag_t *d);
/* The same, written to `path` all-or-nothing (replay_write's atomic file). */
int recording_write(const char *path, const recording_t *r, mt_diag_t *d);

/* Reads a recording back (*out is initialised first; recording_free it, also
 * after a failure). The text is first checked by replay_parse, so a broken
 * or truncated file gives its error with the line number ("line 7: up on slot
 * 0, which was never pressed"). Then: lines before the `# start` line must
 * be `size` or `ui` (the preamble); a line tagged "# L<n>" belongs to layer n
 * (layers are numbered in order of their tags); an untagged touch or ui line
 * after the start belongs to layer 1; other untagged lines (`wait`,
 * `capture`, `end`) are not part of any layer. A script with no `# start`
 * line (any replay script) is one layer: its `ui`/`size` lines at time 0 are
 * the preamble. Each layer on its own must press a slot before it moves or
 * lifts it. A comment that is one word starting with 'L' is a layer tag and
 * must name a layer number 1..RECORDING_MAX_TAG ("# L0", "# Lx" and
 * "# L4294967297" are errors). Errors: those of replay_parse; MT_ERR_FORMAT
 * "line N: ..." for a touch or a layer line before the start, a bad tag, a
 * layer that lifts a slot it never pressed; MT_ERR_LIMIT for more than RECORDING_MAX_LAYERS layers or
 * RECORDING_PREAMBLE_MAX preamble lines. */
int recording_parse(const char *text, size_t len, recording_t *out, mt_diag_t *d);
/* recording_parse of the file at `path`; `d` starts with the path. Also
 * MT_ERR_NOENT / MT_ERR_IO / MT_ERR_LIMIT (replay_read's limits). */
int recording_read(const char *path, recording_t *out, mt_diag_t *d);

#endif
