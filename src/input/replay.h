/* Replay scripts: parse, validate, write and play back the plain-text touch/command format (docs/replay-format.md). */
#ifndef MT_INPUT_REPLAY_H
#define MT_INPUT_REPLAY_H

#include "core/error.h"
#include "input/event_queue.h"
#include "input/events.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Limits of the format, checked by the parser (MT_ERR_LIMIT when exceeded). */
#define REPLAY_VERSION 1
#define REPLAY_LINE_MAX 1024            /* bytes per line, without the line ending */
#define REPLAY_MAX_COMMANDS (1u << 20)  /* commands per script */
#define REPLAY_MAX_TIME_MS 1e9          /* about 11.5 days */
#define REPLAY_MAX_SIZE 16384           /* `size W H`: 1 .. this, each */
#define REPLAY_MAX_FILE_BYTES ((size_t)64 << 20)
/* The app's fixed step (ms), and the most touches that may start (`down`)
 * within any window of one step: one frame's touch queue then holds every
 * up and cancel (input/event_queue.h; moves are merged, never dropped). */
#define REPLAY_STEP_MS (1000.0 / 60.0)
#define REPLAY_MAX_DOWNS_PER_STEP INPUT_QUEUE_MAX_DOWNS

typedef enum replay_kind {
    REPLAY_SIZE,    /* size W H: the view size in pixels (width, height) */
    REPLAY_DOWN,    /* down SLOT X Y (slot, x, y) */
    REPLAY_MOVE,    /* move SLOT X Y (slot, x, y) */
    REPLAY_UP,      /* up SLOT (slot) */
    REPLAY_CANCEL,  /* cancel SLOT (slot) */
    REPLAY_UI,      /* ui NAME [on|off|VALUE] (name, value_kind, value) */
    REPLAY_CAPTURE, /* capture FILE.png (path, relative to the capture dir) */
    REPLAY_WAIT,    /* wait: nothing happens; keeps the replay running until then */
    REPLAY_END,     /* end: the replay stops here; nothing may follow */
} replay_kind_t;

/* The optional argument of `ui NAME [on|off|VALUE]`. */
typedef enum replay_value_kind {
    REPLAY_VALUE_NONE,   /* `ui reset`: a tap on the control */
    REPLAY_VALUE_ON,     /* `ui animation on` */
    REPLAY_VALUE_OFF,    /* `ui animation off` */
    REPLAY_VALUE_NUMBER, /* `ui parts 7`: the number is in `value` */
} replay_value_kind_t;

/* One command. Fields a kind does not use are zero / NULL. */
typedef struct replay_cmd {
    double time_ms;        /* >= 0, finite, non-decreasing along the script */
    replay_kind_t kind;
    uint32_t slot;         /* down/move/up/cancel: < INPUT_MAX_SLOTS */
    float x, y;            /* down/move: [0,1]², from the top-left */
    uint32_t width, height; /* size: 1 .. REPLAY_MAX_SIZE */
    const char *name;      /* ui: one of replay_ui_names (static storage) */
    replay_value_kind_t value_kind; /* ui */
    double value;          /* ui with REPLAY_VALUE_NUMBER: finite */
    const char *path;      /* capture: relative, no "..", ends in ".png"; owned by the script */
    uint32_t line;         /* 1-based source line (0 for commands not read from text) */
} replay_cmd_t;

/* The control names `ui` accepts, NULL-terminated. */
extern const char *const replay_ui_names[];

/* A parsed script. Owns `cmds` and the capture path strings they point to. */
typedef struct replay_script {
    replay_cmd_t *cmds;
    size_t count;
    char *strings; /* storage of the capture paths */
} replay_script_t;

/* Parses `len` bytes at `text` (no NUL needed; never reads past `len`) into
 * `out` (zeroed first; freed by replay_script_free, also after a failure).
 * Line endings LF or CRLF; the last line need not end in one. On failure
 * returns the error and `d` says "line N: ..." (the first problem only):
 *   MT_ERR_FORMAT       syntax: missing header, unknown command or ui name,
 *                       bad number, wrong argument count, time going
 *                       backwards, down on a slot already down, move/up/cancel
 *                       on a slot not down, bad capture path, text after `end`;
 *   MT_ERR_UNSUPPORTED  a header with another version;
 *   MT_ERR_RANGE        position outside [0,1], slot >= INPUT_MAX_SLOTS,
 *                       size or time out of its range;
 *   MT_ERR_LIMIT        a line longer than REPLAY_LINE_MAX, more than
 *                       REPLAY_MAX_COMMANDS commands, or more than
 *                       REPLAY_MAX_DOWNS_PER_STEP downs within REPLAY_STEP_MS;
 *   MT_ERR_NOMEM.
 * Thread-safe (no shared state). */
int replay_parse(const char *text, size_t len, replay_script_t *out, mt_diag_t *d);

/* Reads and parses the file at `path`; `d` is prefixed with the path. Also
 * MT_ERR_NOENT / MT_ERR_IO / MT_ERR_LIMIT (file over REPLAY_MAX_FILE_BYTES). */
int replay_read(const char *path, replay_script_t *out, mt_diag_t *d);
/* The bytes of the file at `path` with replay_read's checks (a regular file of
 * at most REPLAY_MAX_FILE_BYTES): *text malloc'd and NUL-terminated, *len bytes
 * without the NUL. Errors name the path. Thread-safe. */
int replay_read_text(const char *path, char **text, size_t *len, mt_diag_t *d);

/* Frees what `s` owns and zeroes it. NULL-safe; safe on a zeroed script. */
void replay_script_free(replay_script_t *s);

/* Writes `n` commands as a version-1 script to `path`, all-or-nothing (atomic
 * file: on any failure no file, or the old one, is left). The commands are
 * checked with the parser's rules first (MT_ERR_INVALID, `d` naming the
 * command index); `line` is ignored. Floats are written with %.9g and doubles
 * with %.17g, so replay_parse gives back exactly the same values. */
int replay_write(const char *path, const replay_cmd_t *cmds, size_t n, mt_diag_t *d);

/* Comments a writer may add (the parser skips them; a reader that wants them
 * finds them on the line that replay_cmd_t.line names). A comment is one
 * line: control characters become spaces and it is cut at REPLAY_NOTE_MAX
 * bytes. */
#define REPLAY_NOTE_MAX 200
typedef struct replay_write_desc {
    const char *preface; /* a comment line right after the header; NULL or "": none */
    /* Fills `buf` (size bytes, "" on entry) with the comment that ends
     * command i's line; leaving it empty writes none. May be NULL. */
    void (*note)(void *user, size_t i, char *buf, size_t size);
    void *user;
} replay_write_desc_t;

/* replay_write with comments (`desc` may be NULL). */
int replay_write_ex(const char *path, const replay_cmd_t *cmds, size_t n, const replay_write_desc_t *desc,
                    mt_diag_t *d);
/* The same text in memory: *text (malloc'd, NUL-terminated, *len bytes
 * without the NUL; the caller frees it). Returns 0, MT_ERR_INVALID (a command
 * breaks the rules, as replay_write) or MT_ERR_NOMEM. Thread-safe. */
int replay_format(const replay_cmd_t *cmds, size_t n, const replay_write_desc_t *desc, char **text, size_t *len,
                  mt_diag_t *d);

/* Plays parsed commands on a fixed time step. Step k happens at time k*dt
 * (seconds, computed by multiplication, so there is no drift); it delivers, in
 * script order, every not yet delivered command with time_ms/1000 <= k*dt,
 * then one INPUT_FRAME with time k*dt. Touch commands become input events
 * (their `time` is the command's own time); the others (size, ui, capture,
 * wait, end) are handed over as commands. Holds no allocation; the commands
 * must outlive the player. Not thread-safe (one player per thread). */
typedef struct replay_player {
    const replay_cmd_t *cmds;
    size_t count;
    size_t next;   /* index of the next command to deliver */
    uint64_t step; /* the next step to run */
    double dt;     /* seconds */
} replay_player_t;

/* Called for each item. Touch: `ev` is the event, `cmd` its command. FRAME:
 * `ev` set, `cmd` NULL. Other commands: `ev` NULL, `cmd` set. Returning
 * non-zero stops replay_events_until, which returns that value; the next call
 * resumes with the item after this one. */
typedef int (*replay_callback_t)(void *user, const input_event_t *ev, const replay_cmd_t *cmd);

/* MT_ERR_INVALID when dt is not finite and > 0, or cmds is NULL with n > 0. */
int replay_player_init(replay_player_t *p, const replay_cmd_t *cmds, size_t n, double dt,
                       mt_diag_t *d);

/* Runs every step with k*dt <= t_end (seconds; MT_ERR_INVALID if not finite).
 * Returns 0, or the callback's non-zero value. */
int replay_events_until(replay_player_t *p, double t_end, replay_callback_t cb, void *user);

/* True once every command has been delivered. */
bool replay_player_done(const replay_player_t *p);

#endif
