/* The kiosk config file (--kiosk --config FILE, docs/kiosk.md): INI text -> kiosk_config_t. */
#ifndef MT_APP_KIOSK_CONFIG_H
#define MT_APP_KIOSK_CONFIG_H

#include "core/error.h"
#include "solver/solver_abi.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "mesh/mesh.h"

/* Limits of the format, checked by the parser (MT_ERR_LIMIT when exceeded). */
#define KIOSK_MAX_FILE_BYTES ((size_t)64 << 10) /* a config file is a few hundred bytes */
#define KIOSK_LINE_MAX 8192                     /* bytes per line, without the line ending */
#define KIOSK_MAX_MODELS 64u                    /* playlist entries (= APP_MAX_MODELS) */
#define KIOSK_PATH_MAX 4095                     /* bytes per path (PATH_MAX - 1) */
#define KIOSK_MAX_MONITOR 63u                   /* `monitor = N`: 0 .. this */

/* Defaults for keys a file leaves out (and for `--kiosk` without any file). */
#define KIOSK_DEFAULT_IDLE_TIMEOUT_S 90.0
#define KIOSK_MAX_IDLE_TIMEOUT_S 86400.0 /* one day */

/* The keys of the [kiosk] section, in the documented order. */
typedef enum kiosk_key {
    KIOSK_KEY_PLAYLIST,
    KIOSK_KEY_IDLE_TIMEOUT,
    KIOSK_KEY_TOUCH_DEVICE,
    KIOSK_KEY_CALIBRATION,
    KIOSK_KEY_ROTATION,
    KIOSK_KEY_CONTROLS,
    KIOSK_KEY_SOLVER,
    KIOSK_KEY_SOLVER_PLUGIN,
    KIOSK_KEY_ATTRACT,
    KIOSK_KEY_MONITOR,
    KIOSK_KEY_UP,
    KIOSK_KEY_COUNT,
} kiosk_key_t;

/* "playlist", "idle_timeout", ... ; "unknown" out of range. Thread-safe. */
const char *kiosk_key_name(kiosk_key_t k);

/* A validated configuration. Strings are owned (kiosk_config_free); NULL
 * means "not set, use the default" as noted on each field. */
typedef struct kiosk_config {
    char *playlist[KIOSK_MAX_MODELS]; /* model paths in order; none: the embedded model */
    uint32_t playlist_count;
    mesh_up_t playlist_up[KIOSK_MAX_MODELS]; /* each entry's up axis: its " up=AXIS", else `up` */
    mesh_up_t up;                   /* `up`: the up axis of entries that name none; default +y */
    double idle_timeout_s;          /* (0, KIOSK_MAX_IDLE_TIMEOUT_S]; default 90 */
    char *touch_device;             /* absolute evdev path; NULL: every touch device of seat0 */
    float calibration[6];           /* libinput's row-major 2×3 matrix on [0,1] coordinates */
    bool have_calibration;          /* false: the device's own calibration */
    uint32_t rotation;              /* 0, 90, 180, 270 (clockwise, as xrandr) */
    uint32_t controls;              /* enabled controls: bit (1u << ui_control_t); default all */
    char *solver;                   /* a solver name (built in, solver_plugin's or installed); NULL: see below */
    char *solver_plugin;            /* a solver plugin (.so) to load; NULL: none. solver NULL: its solver */
    char *attract;                  /* attract-loop replay script; NULL: the shipped one */
    char *monitor;                  /* as written (index or name substring); NULL: the primary */
    int32_t monitor_index;          /* `monitor` as a whole number 0..63; -1: a name or unset */
    char *path;                     /* the file it came from; NULL: built-in defaults */
    uint32_t line[KIOSK_KEY_COUNT]; /* the line that set each key; 0: left at its default */
} kiosk_config_t;

/* The mask with every control enabled (UI_CONTROL_COUNT bits). */
uint32_t kiosk_controls_all(void);

/* Frees what `c` owns and fills it with the defaults (also the way to
 * initialise one). NULL-safe. Not thread-safe for the same `c`. */
void kiosk_config_reset(kiosk_config_t *c);
void kiosk_config_free(kiosk_config_t *c);

/* Parses `len` bytes of INI text (no NUL needed; never reads past `len`)
 * into `out`, which is reset to the defaults first and owns what it gets
 * (kiosk_config_free, also after a failure). `name` is the file name used in
 * messages (NULL: "config"). `base_dir`, when not NULL, is prefixed to
 * relative paths in playlist and attract (the config file's folder, so a
 * config works whatever the working directory); NULL keeps them as written.
 * Touches no file: the pure part, fuzzed by tests/fuzz/fuzz_config.c.
 *
 * Syntax: `[section]` headers, `key = value` lines, `#` or `;` comments on
 * their own line or after whitespace, blank lines, LF or CRLF, an optional
 * UTF-8 BOM. Only [kiosk] and its keys (kiosk_key_t) exist. The first
 * problem fails the whole file, `d` saying "NAME:LINE: ..." with the key:
 *   MT_ERR_FORMAT   a line that is neither a section, a key = value, a comment
 *                   nor blank; a control character; a key outside [kiosk] or
 *                   before any section; an unknown section or key (the
 *                   message lists the known ones); a key given twice; an empty
 *                   value; an empty playlist/controls entry; a malformed number
 *   MT_ERR_RANGE    idle_timeout not in (0, 86400]; rotation not 0/90/180/270;
 *                   a calibration number not finite; monitor index > 63
 *   MT_ERR_INVALID  an unknown control, a control listed twice, a solver
 *                   that is not a solver name (1..64 of [A-Za-z0-9._-]; whether
 *                   such a solver exists is kiosk_config_select_solver's
 *                   question), a touch_device that is not an absolute path, a
 *                   path with a control character
 *   MT_ERR_LIMIT    more than KIOSK_MAX_FILE_BYTES, a line over KIOSK_LINE_MAX,
 *                   more than KIOSK_MAX_MODELS playlist entries, a path over
 *                   KIOSK_PATH_MAX
 *   MT_ERR_NOMEM
 * Thread-safe (no shared state). */
int kiosk_config_parse(const char *text, size_t len, const char *name, const char *base_dir,
                       kiosk_config_t *out, mt_diag_t *d);

/* Reads the file at `path` (by the input rules of core/input_file.h: a
 * regular file of at most KIOSK_MAX_FILE_BYTES, opened without blocking),
 * parses it with its folder as base_dir, then checks what only the file
 * system can tell, with the loaders' own rules: every playlist file is a
 * regular file within mesh_load's size limit, and the attract script is one
 * that record_load plays (recording_read: a replay script, plus the recording
 * rules); the solver plugin can be opened (kiosk_config_select_solver loads
 * it). Also MT_ERR_NOENT ("NAME: cannot open: No such file or
 * directory"), MT_ERR_IO (unreadable, or a folder, FIFO, socket or device),
 * MT_ERR_LIMIT (file too big); a playlist or attract file that fails is
 * reported with the config's line and the key. `out->path` is set to
 * `path`. Not thread-safe only in that it reads files. */
int kiosk_config_load(const char *path, kiosk_config_t *out, mt_diag_t *d);

/* The solver the kiosk runs with: loads `solver_plugin` when set (it is
 * registered until solver_unload_all), then picks `solver` -- a built-in, the
 * plugin's solver or an installed plugin (solver_resolve) -- or, when `solver`
 * is not set, the plugin's solver, else the default. Returns 0 with *out set,
 * or the refusal with one line in `d` naming the file, the line and the key
 * ("FILE:LINE: solver_plugin: solver plugin PATH: ...", "FILE:LINE: solver:
 * unknown solver 'x' (available: ...)"): the codes of solver_load_plugin,
 * MT_ERR_INVALID for an unknown solver name. `--kiosk --check` runs it too, so
 * a plugin that does not load stops the kiosk before X starts. Main thread,
 * start-up only (it registers plugins). */
int kiosk_config_select_solver(const kiosk_config_t *c, const mt_solver_vtable_t **out, mt_diag_t *d);

/* `--kiosk --check`: what kiosk_config_load leaves to the start, done now:
 * every playlist entry is loaded with mesh_load (parsed and validated, then
 * freed), so a config that passes is one the kiosk starts with. The first
 * failure: "NAME:LINE: playlist entry N: <mesh_load's message>" with
 * mesh_load's code. Not thread-safe only in that it reads files. */
int kiosk_config_check(const kiosk_config_t *c, mt_diag_t *d);

/* `--kiosk` without `--config`: the first file of
 *   $XDG_CONFIG_HOME/morphtable/kiosk.ini ($HOME/.config when XDG_CONFIG_HOME is unset or empty),
 *   /etc/morphtable/kiosk.ini (KIOSK_SYSTEM_CONFIG)
 * that exists is loaded with kiosk_config_load (a broken one is an error, it
 * does not fall through to the next); none: the defaults with out->path NULL
 * and 0. Reads the environment: not thread-safe. */
#define KIOSK_SYSTEM_CONFIG "/etc/morphtable/kiosk.ini"
int kiosk_config_load_default(kiosk_config_t *out, mt_diag_t *d);

#endif
