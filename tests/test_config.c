/* Kiosk config (src/kiosk_config.h): valid files, each invalid key and value, main's --kiosk. */
#include "helpers.h"

#include "app/kiosk_config.h"
#include "solver/registry.h"
#include "ui/ui.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

static int parse(const char *text, kiosk_config_t *c, mt_diag_t *d)
{
    memset(d, 0, sizeof *d);
    return kiosk_config_parse(text, strlen(text), "t.ini", NULL, c, d);
}

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

/* The playlist's per-entry up axis and the `up` key for the others (docs/kiosk.md). */
static void test_config_playlist_up_axes(void **state)
{
    (void)state;
    kiosk_config_t c = {0};
    mt_diag_t d;
    assert_int_equal(parse("[kiosk]\nplaylist = a.obj, scans/my statue.ply up=z, b.stl up=-X\nup = x\n", &c, &d), 0);
    assert_int_equal(c.playlist_count, 3);
    assert_string_equal(c.playlist[1], "scans/my statue.ply");
    assert_string_equal(c.playlist[2], "b.stl");
    assert_int_equal(c.playlist_up[0], MESH_UP_POS_X); /* from `up`, which came after the playlist */
    assert_int_equal(c.playlist_up[1], MESH_UP_POS_Z);
    assert_int_equal(c.playlist_up[2], MESH_UP_NEG_X);
    kiosk_config_free(&c);
    /* Without `up`: +y. */
    assert_int_equal(parse("[kiosk]\nplaylist = a.obj\n", &c, &d), 0);
    assert_int_equal(c.playlist_up[0], MESH_UP_POS_Y);
    kiosk_config_free(&c);
    /* A bad axis names the entry; an up= with no model is an error. */
    assert_int_equal(parse("[kiosk]\nplaylist = a.obj, b.obj up=w\n", &c, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "entry 2"));
    kiosk_config_free(&c);
    assert_int_equal(parse("[kiosk]\nplaylist = up=z\n", &c, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "no model"));
    kiosk_config_free(&c);
    assert_int_equal(parse("[kiosk]\nup = sideways\n", &c, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "t.ini:2: up 'sideways'"));
    kiosk_config_free(&c);
}

static void test_config_valid_full_file(void **state)
{
    (void)state;
    const char *text = "# The museum's table\n"
                       "[kiosk]\n"
                       "playlist = models/spot.obj, /srv/models/bunny.ply ,cat.glb\n"
                       "idle_timeout = 45.5\n"
                       "touch_device = /dev/input/by-id/usb-ILITEK-event-touch\n"
                       "calibration = 0, -1, 1, 1, 0, 0\n"
                       "rotation = 270\n"
                       "controls = animation, reset,next-model\n"
                       "solver = arap\n"
                       "solver_plugin = mods/biharmonic.so\n"
                       "attract = loop.replay\n"
                       "monitor = 1\n";
    kiosk_config_t c = {0};
    mt_diag_t d = {{0}};
    assert_int_equal(kiosk_config_parse(text, strlen(text), "t.ini", "/etc/morphtable", &c, &d), 0);
    assert_int_equal(c.playlist_count, 3);
    /* Relative paths are relative to the file's folder, absolute ones stay. */
    assert_string_equal(c.playlist[0], "/etc/morphtable/models/spot.obj");
    assert_string_equal(c.playlist[1], "/srv/models/bunny.ply");
    assert_string_equal(c.playlist[2], "/etc/morphtable/cat.glb");
    assert_true(c.idle_timeout_s == 45.5);
    assert_string_equal(c.touch_device, "/dev/input/by-id/usb-ILITEK-event-touch");
    assert_true(c.have_calibration);
    const float cal[6] = {0, -1, 1, 1, 0, 0};
    assert_memory_equal(c.calibration, cal, sizeof cal);
    assert_int_equal(c.rotation, 270);
    assert_int_equal(c.controls, (1u << UI_CONTROL_ANIMATION) | (1u << UI_CONTROL_RESET) |
                                     (1u << UI_CONTROL_NEXT));
    assert_string_equal(c.solver, "arap");
    assert_string_equal(c.solver_plugin, "/etc/morphtable/mods/biharmonic.so");
    assert_string_equal(c.attract, "/etc/morphtable/loop.replay");
    assert_string_equal(c.monitor, "1");
    assert_int_equal(c.monitor_index, 1);
    assert_int_equal(c.line[KIOSK_KEY_PLAYLIST], 3);
    assert_int_equal(c.line[KIOSK_KEY_SOLVER_PLUGIN], 10);
    assert_int_equal(c.line[KIOSK_KEY_MONITOR], 12);
    kiosk_config_free(&c);
    assert_null(c.playlist[0]);

    /* Space-separated calibration (as udev's LIBINPUT_CALIBRATION_MATRIX), all/none, a monitor
     * name. */
    assert_int_equal(
        parse("[kiosk]\ncalibration = 1 0 0  0\t1 0\ncontrols = none\nmonitor = HDMI-A\n", &c, &d),
        0);
    assert_true(c.have_calibration && c.calibration[0] == 1 && c.calibration[4] == 1);
    assert_int_equal(c.controls, 0);
    assert_string_equal(c.monitor, "HDMI-A");
    assert_int_equal(c.monitor_index, -1);
    assert_int_equal(parse("[kiosk]\ncontrols = all\n", &c, &d), 0);
    assert_int_equal(c.controls, kiosk_controls_all());
    /* Every built-in solver is accepted, and so is any solver name: a plugin
     * may provide it (kiosk_config_select_solver decides). */
    assert_int_equal(parse("[kiosk]\nsolver = my-mod_2.1\n", &c, &d), 0);
    assert_string_equal(c.solver, "my-mod_2.1");
    for (uint32_t i = 0; i < solver_count(); i++) {
        char t[128];
        snprintf(t, sizeof t, "[kiosk]\nsolver = %s\n", solver_at(i)->name);
        assert_int_equal(parse(t, &c, &d), 0);
        assert_string_equal(c.solver, solver_at(i)->name);
    }
    kiosk_config_free(&c);
}

/* The commented example that docs/kiosk.md points to stays valid. */
static void test_config_example_file_parses(void **state)
{
    (void)state;
    size_t len;
    char *text = mt_test_read_file("assets/kiosk.example.ini", &len);
    assert_non_null(text);
    kiosk_config_t c = {0};
    mt_diag_t d = {{0}};
    if (kiosk_config_parse(text, len, "assets/kiosk.example.ini", NULL, &c, &d))
        fail_msg("%s", d.msg);
    assert_int_equal(c.playlist_count, 3);
    assert_true(c.idle_timeout_s == 90.0);
    assert_non_null(c.touch_device);
    assert_true(c.have_calibration);
    assert_string_equal(c.solver, "laplacian");
    assert_false(c.controls & (1u << UI_CONTROL_RECORD));
    assert_null(c.attract);
    kiosk_config_free(&c);
    free(text);
}

static void test_config_empty_gives_defaults(void **state)
{
    (void)state;
    const char *texts[] = {"", "\n\n", "# only a comment\n; and another\n", "[kiosk]\n",
                           "\xEF\xBB\xBF[kiosk]\r\n"};
    for (size_t i = 0; i < sizeof texts / sizeof texts[0]; i++) {
        kiosk_config_t c = {0};
        mt_diag_t d = {{0}};
        assert_int_equal(parse(texts[i], &c, &d), 0);
        assert_int_equal(c.playlist_count, 0);
        assert_true(c.idle_timeout_s == KIOSK_DEFAULT_IDLE_TIMEOUT_S);
        assert_null(c.touch_device);
        assert_false(c.have_calibration);
        assert_int_equal(c.rotation, 0);
        assert_int_equal(c.controls, kiosk_controls_all());
        assert_int_equal(__builtin_popcount(c.controls), UI_CONTROL_COUNT);
        assert_null(c.solver);
        assert_null(c.attract);
        assert_null(c.monitor);
        assert_int_equal(c.monitor_index, -1);
        kiosk_config_free(&c);
    }
    /* NULL text with length 0 is an empty file too. */
    kiosk_config_t c = {0};
    assert_int_equal(kiosk_config_parse(NULL, 0, NULL, NULL, &c, NULL), 0);
    kiosk_config_free(&c);
}

static void test_config_crlf_comments_whitespace(void **state)
{
    (void)state;
    const char *text = "\xEF\xBB\xBF; a BOM, then CRLF everywhere\r\n"
                       "  # indented comment\r\n"
                       "\r\n"
                       "  [ kiosk ]   # trailing comment\r\n"
                       "\tidle_timeout\t=\t30   ; thirty seconds\r\n"
                       "playlist = a#b.obj, c.obj # the '#' inside a name stays\r\n"
                       "rotation=90";
    kiosk_config_t c = {0};
    mt_diag_t d = {{0}};
    assert_int_equal(parse(text, &c, &d), 0);
    assert_true(c.idle_timeout_s == 30.0);
    assert_int_equal(c.playlist_count, 2);
    assert_string_equal(c.playlist[0], "a#b.obj");
    assert_string_equal(c.playlist[1], "c.obj");
    assert_int_equal(c.rotation, 90); /* the last line has no line ending */
    assert_int_equal(c.line[KIOSK_KEY_ROTATION], 7);
    kiosk_config_free(&c);
}

/* One line under [kiosk] (line 2), the error, and words the message must hold. */
typedef struct bad_case {
    const char *line;
    int err;
    const char *words;
} bad_case_t;

static const bad_case_t bad_cases[] = {
    /* syntax */
    {"just some words", MT_ERR_FORMAT, "expected 'key = value'"},
    {"= 5", MT_ERR_FORMAT, "no key before '='"},
    {"idle_timout = 30", MT_ERR_FORMAT,
     "unknown key 'idle_timout' in [kiosk] (known: playlist, idle_timeout"},
    {"Playlist = a.obj", MT_ERR_FORMAT, "unknown key 'Playlist'"},
    {"[display]", MT_ERR_FORMAT, "unknown section [display]"},
    {"[kiosk", MT_ERR_FORMAT, "no closing ']'"},
    {"[kiosk] rotation = 90", MT_ERR_FORMAT, "text after the section header"},
    {"rotation = 90\x01", MT_ERR_FORMAT, "control character 0x01 in column 14"},
    {"rotation\r = 90", MT_ERR_FORMAT,
     "control character 0x0d in column 9"}, /* a stray CR (CRLF is stripped) */
    {"solver =", MT_ERR_FORMAT, "key 'solver' has no value"},
    {"solver = # nothing", MT_ERR_FORMAT, "key 'solver' has no value"},
    /* playlist */
    {"playlist = a.obj,,b.obj", MT_ERR_FORMAT, "playlist: entry 2 is empty"},
    {"playlist = a.obj,", MT_ERR_FORMAT, "playlist: entry 2 is empty"},
    {"playlist = , a.obj", MT_ERR_FORMAT, "playlist: entry 1 is empty"},
    /* idle_timeout */
    {"idle_timeout = abc", MT_ERR_FORMAT, "idle_timeout 'abc': expected a number of seconds"},
    {"idle_timeout = 30s", MT_ERR_FORMAT, "idle_timeout '30s'"},
    {"idle_timeout = nan", MT_ERR_FORMAT, "idle_timeout 'nan'"},
    {"idle_timeout = inf", MT_ERR_FORMAT, "idle_timeout 'inf'"},
    {"idle_timeout = 0x10", MT_ERR_FORMAT, "idle_timeout '0x10'"},
    {"idle_timeout = 1e999", MT_ERR_RANGE, "idle_timeout 1e999: expected seconds in (0, 86400]"},
    {"idle_timeout = 0", MT_ERR_RANGE, "idle_timeout 0: expected seconds in (0, 86400]"},
    {"idle_timeout = -5", MT_ERR_RANGE, "idle_timeout -5"},
    {"idle_timeout = 86401", MT_ERR_RANGE, "idle_timeout 86401"},
    /* touch_device */
    {"touch_device = event5", MT_ERR_INVALID, "touch_device 'event5': expected an absolute path"},
    /* calibration */
    {"calibration = 1,0,0,0,1", MT_ERR_FORMAT, "calibration: expected six numbers"},
    {"calibration = 1,0,0,0,1,0,0", MT_ERR_FORMAT, "got 7"},
    {"calibration = 1,0,0,,1,0", MT_ERR_FORMAT, "calibration: number 4 is empty"},
    {"calibration = 1,0,0,0,1,", MT_ERR_FORMAT, "calibration: number 6 is empty"},
    {"calibration = 1,0,x,0,1,0", MT_ERR_FORMAT, "calibration: 'x' is not a number"},
    {"calibration = 1,0,nan,0,1,0", MT_ERR_FORMAT, "calibration: 'nan' is not a number"},
    {"calibration = 1,0,1e39,0,1,0", MT_ERR_RANGE, "calibration: 1e39 is not a finite float"},
    {"calibration = 1,1,0,1,1,0", MT_ERR_RANGE, "calibration: the matrix is singular"},
    {"calibration = 0,0,0,0,0,0", MT_ERR_RANGE, "singular"},
    /* rotation */
    {"rotation = 45", MT_ERR_RANGE, "rotation 45: expected 0, 90, 180 or 270"},
    {"rotation = 360", MT_ERR_RANGE, "rotation 360"},
    {"rotation = -90", MT_ERR_FORMAT, "rotation '-90'"},
    {"rotation = right", MT_ERR_FORMAT, "rotation 'right': expected 0, 90, 180 or 270"},
    {"rotation = 90.0", MT_ERR_FORMAT, "rotation '90.0'"},
    /* controls */
    {"controls = animation, fly", MT_ERR_INVALID,
     "controls: unknown control 'fly' (known: animation, volume"},
    {"controls = widget", MT_ERR_INVALID, "unknown control 'widget'"},
    {"controls = reset, reset", MT_ERR_INVALID, "controls: 'reset' is listed twice"},
    {"controls = reset,,pin", MT_ERR_FORMAT, "controls: entry 2 is empty"},
    {"controls = all, reset", MT_ERR_INVALID, "unknown control 'all'"},
    /* solver (a name; which names exist is known once the plugins load) */
    {"solver = two words", MT_ERR_INVALID,
     "solver 'two words': not a solver name (1..64 characters of A-Z a-z 0-9 . _ -; built in: laplacian, "
     "laplacian-rot, arap"},
    {"solver = ../lib/x", MT_ERR_INVALID, "solver '../lib/x': not a solver name"},
    {"solver_plugin =", MT_ERR_FORMAT, "key 'solver_plugin' has no value"},
    /* monitor */
    {"monitor = 64", MT_ERR_RANGE, "monitor 64: expected an index 0..63"},
    {"monitor = 99999999999", MT_ERR_RANGE, "monitor 99999999999"},
};

static void test_config_invalid_values(void **state)
{
    (void)state;
    for (size_t i = 0; i < sizeof bad_cases / sizeof bad_cases[0]; i++) {
        const bad_case_t *b = &bad_cases[i];
        char text[512];
        snprintf(text, sizeof text, "[kiosk]\n%s\n", b->line);
        kiosk_config_t c = {0};
        mt_diag_t d = {{0}};
        int err = parse(text, &c, &d);
        if (err != b->err || strncmp(d.msg, "t.ini:2: ", 9) != 0 || !strstr(d.msg, b->words) ||
            strchr(d.msg, '\n'))
            fail_msg("case %zu '%s': got %s '%s', expected %s with '%s'", i, b->line,
                     mt_err_name(err), d.msg, mt_err_name(b->err), b->words);
        kiosk_config_free(&c);
    }
}

static void test_config_structure_errors(void **state)
{
    (void)state;
    kiosk_config_t c = {0};
    mt_diag_t d = {{0}};
    assert_int_equal(parse("rotation = 90\n[kiosk]\n", &c, &d), MT_ERR_FORMAT);
    assert_string_equal(d.msg, "t.ini:1: key 'rotation' before any section (put it under [kiosk])");
    assert_int_equal(parse("[kiosk]\nrotation = 90\n\nrotation = 180\n", &c, &d), MT_ERR_FORMAT);
    assert_string_equal(d.msg, "t.ini:4: key 'rotation' given twice (first on line 2)");
    /* Keys of an unknown section are never read: the section itself fails. */
    assert_int_equal(parse("[kiosk]\nrotation = 90\n[Kiosk]\nfoo = 1\n", &c, &d), MT_ERR_FORMAT);
    assert_string_equal(d.msg, "t.ini:3: unknown section [Kiosk] (the only section is [kiosk])");
    /* A NUL byte inside the text. */
    const char nul[] = "[kiosk]\nrota\0tion = 90\n";
    assert_int_equal(kiosk_config_parse(nul, sizeof nul - 1, "t.ini", NULL, &c, &d), MT_ERR_FORMAT);
    assert_string_equal(d.msg, "t.ini:2: control character 0x00 in column 5");
    kiosk_config_free(&c);
}

static void test_config_limits(void **state)
{
    (void)state;
    kiosk_config_t c = {0};
    mt_diag_t d = {{0}};
    /* An overlong line. */
    size_t n = KIOSK_LINE_MAX + 20;
    char *text = malloc(n + 32);
    assert_non_null(text);
    int k = snprintf(text, n + 32, "[kiosk]\nplaylist = ");
    memset(text + k, 'a', n - (size_t)k);
    text[n] = 0;
    assert_int_equal(kiosk_config_parse(text, n, "t.ini", NULL, &c, &d), MT_ERR_LIMIT);
    assert_non_null(strstr(d.msg, "t.ini:2: a line of"));
    free(text);
    /* A line of exactly KIOSK_LINE_MAX bytes is fine (a path too long for a path, though). */
    /* More playlist entries than KIOSK_MAX_MODELS. */
    char list[2048] = "[kiosk]\nplaylist = m0.obj";
    for (uint32_t i = 1; i <= KIOSK_MAX_MODELS; i++)
        snprintf(list + strlen(list), sizeof list - strlen(list), ",m%u.obj", i);
    assert_int_equal(parse(list, &c, &d), MT_ERR_LIMIT);
    assert_non_null(strstr(d.msg, "t.ini:2: playlist: more than 64 models"));
    /* Exactly KIOSK_MAX_MODELS entries are fine. */
    *strrchr(list, ',') = 0;
    assert_int_equal(parse(list, &c, &d), 0);
    assert_int_equal(c.playlist_count, KIOSK_MAX_MODELS);
    /* A path longer than KIOSK_PATH_MAX. */
    char *longp = malloc(KIOSK_PATH_MAX + 64);
    assert_non_null(longp);
    k = snprintf(longp, KIOSK_PATH_MAX + 64, "[kiosk]\nattract = /");
    memset(longp + k, 'p', KIOSK_PATH_MAX + 1);
    longp[k + KIOSK_PATH_MAX + 1] = 0;
    assert_int_equal(parse(longp, &c, &d), MT_ERR_LIMIT);
    assert_non_null(strstr(d.msg, "attract: a path of 4097 bytes"));
    free(longp);
    /* A file over the size limit fails before any parsing. */
    size_t big = KIOSK_MAX_FILE_BYTES + 1;
    char *huge = malloc(big);
    assert_non_null(huge);
    memset(huge, '\n', big);
    assert_int_equal(kiosk_config_parse(huge, big, "t.ini", NULL, &c, &d), MT_ERR_LIMIT);
    assert_non_null(strstr(d.msg, "more than a config file may have"));
    free(huge);
    kiosk_config_free(&c);
}

static void test_config_files(void **state)
{
    (void)state;
    kiosk_config_t c = {0};
    mt_diag_t d = {{0}};
    /* Missing file. */
    assert_int_equal(kiosk_config_load("/nonexistent-morphtable/kiosk.ini", &c, &d), MT_ERR_NOENT);
    assert_string_equal(
        d.msg, "/nonexistent-morphtable/kiosk.ini: cannot open: No such file or directory");
    /* A folder. */
    char dir[4096], p[4300], model[4300], attract[4300];
    snprintf(dir, sizeof dir, "%s", mt_test_tmpdir());
    assert_int_equal(kiosk_config_load(dir, &c, &d), MT_ERR_IO);
    assert_non_null(strstr(d.msg, "is a folder, not a regular file"));
    /* Empty file: defaults. */
    snprintf(p, sizeof p, "%s/kiosk.ini", dir);
    write_file(p, "");
    assert_int_equal(kiosk_config_load(p, &c, &d), 0);
    assert_string_equal(c.path, p);
    assert_int_equal(c.playlist_count, 0);
    /* Relative playlist entries are found next to the file, whatever the working directory. */
    snprintf(model, sizeof model, "%s/spot.obj", dir);
    write_file(model, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    snprintf(attract, sizeof attract, "%s/attract.replay", dir);
    write_file(attract, "morphtable-replay 1\n0 ui animation on\n1000 wait\n");
    write_file(p, "[kiosk]\nplaylist = spot.obj\nattract = attract.replay\n");
    assert_int_equal(kiosk_config_load(p, &c, &d), 0);
    assert_string_equal(c.playlist[0], model);
    assert_string_equal(c.attract, attract);
    /* A playlist entry that is not there names the line, the entry and the errno text. */
    write_file(p, "[kiosk]\n\nplaylist = spot.obj, gone.obj\n");
    assert_int_equal(kiosk_config_load(p, &c, &d), MT_ERR_NOENT);
    char expect[9000];
    snprintf(expect, sizeof expect,
             "%s:3: playlist entry 2 '%s/gone.obj': cannot open: No such file or directory", p,
             dir);
    assert_string_equal(d.msg, expect);
    /* An attract script that does not parse. */
    write_file(attract, "morphtable-replay 1\n0 frobnicate\n");
    write_file(p, "[kiosk]\nattract = attract.replay\n");
    assert_int_equal(kiosk_config_load(p, &c, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, ":2: attract: "));
    assert_non_null(strstr(d.msg, "line 2: unknown command"));
    /* A syntax error in a loaded file is prefixed with the path. */
    write_file(p, "[kiosk]\nrotation = 45\n");
    assert_int_equal(kiosk_config_load(p, &c, &d), MT_ERR_RANGE);
    snprintf(expect, sizeof expect, "%s:2: rotation 45: expected 0, 90, 180 or 270", p);
    assert_non_null(strstr(d.msg, expect));
    /* Unreadable (skipped when running as root, who reads everything). */
    if (geteuid() != 0) {
        write_file(p, "[kiosk]\n");
        chmod(p, 0);
        assert_int_equal(kiosk_config_load(p, &c, &d), MT_ERR_IO);
        assert_non_null(strstr(d.msg, "cannot open: Permission denied"));
        chmod(p, 0644);
    }
    kiosk_config_free(&c);
}

static void test_config_default_locations(void **state)
{
    (void)state;
    char dir[4096], sub[4300], p[4400];
    snprintf(dir, sizeof dir, "%s", mt_test_tmpdir());
    kiosk_config_t c = {0};
    mt_diag_t d = {{0}};
    const char *old = getenv("XDG_CONFIG_HOME");
    char *saved = old ? strdup(old) : NULL;
    setenv("XDG_CONFIG_HOME", dir, 1);
    /* Nothing in XDG_CONFIG_HOME: the system file, or the defaults when there is none. */
    struct stat st;
    if (stat(KIOSK_SYSTEM_CONFIG, &st) != 0) {
        assert_int_equal(kiosk_config_load_default(&c, &d), 0);
        assert_null(c.path);
        assert_true(c.idle_timeout_s == KIOSK_DEFAULT_IDLE_TIMEOUT_S);
    }
    snprintf(sub, sizeof sub, "%s/morphtable", dir);
    assert_int_equal(mkdir(sub, 0755), 0);
    snprintf(p, sizeof p, "%s/kiosk.ini", sub);
    write_file(p, "[kiosk]\nidle_timeout = 12\n");
    assert_int_equal(kiosk_config_load_default(&c, &d), 0);
    assert_string_equal(c.path, p);
    assert_true(c.idle_timeout_s == 12.0);
    /* A broken user file is an error; it does not fall through to the system one. */
    write_file(p, "[kiosk]\nidle_timeout = never\n");
    assert_int_equal(kiosk_config_load_default(&c, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "kiosk.ini:2: idle_timeout 'never'"));
    if (saved) {
        setenv("XDG_CONFIG_HOME", saved, 1);
        free(saved);
    } else {
        unsetenv("XDG_CONFIG_HOME");
    }
    kiosk_config_free(&c);
}

/* ---- main.c: --kiosk, --config, --check through the binary ------------------- */

static int run_bin(const char *dir, const char *args, char **err_text)
{
    const char *bin = getenv("MORPHTABLE_BIN");
    if (!bin)
        skip();
    char cmd[8192], ep[4300];
    snprintf(cmd, sizeof cmd, "cd '%s' && XDG_CONFIG_HOME='%s' '%s' %s >out.txt 2>err.txt", dir,
             dir, bin, args);
    int s = system(cmd);
    snprintf(ep, sizeof ep, "%s/err.txt", dir);
    size_t len;
    *err_text = mt_test_read_file(ep, &len);
    assert_non_null(*err_text);
    return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

static void test_config_command_line(void **state)
{
    (void)state;
    char dir[4096], p[4300];
    snprintf(dir, sizeof dir, "%s", mt_test_tmpdir());
    char *err;
    /* Bad config: status 1, one line naming FILE:LINE. */
    snprintf(p, sizeof p, "%s/bad.ini", dir);
    write_file(p, "[kiosk]\nrotation = 45\n");
    assert_int_equal(run_bin(dir, "--kiosk --config bad.ini", &err), 1);
    assert_string_equal(err, "morphtable: bad.ini:2: rotation 45: expected 0, 90, 180 or 270 "
                             "(degrees clockwise, as xrandr)\n");
    free(err);
    assert_int_equal(run_bin(dir, "--kiosk --config missing.ini", &err), 1);
    assert_string_equal(err, "morphtable: missing.ini: cannot open: No such file or directory\n");
    free(err);
    /* Usage errors: status 2. */
    assert_int_equal(run_bin(dir, "--config bad.ini", &err), 2);
    assert_string_equal(err, "morphtable: --config needs --kiosk\n");
    free(err);
    assert_int_equal(run_bin(dir, "--kiosk --config", &err), 2);
    free(err);
    /* --check validates and prints; the command line wins over the file. */
    snprintf(p, sizeof p, "%s/good.ini", dir);
    write_file(p, "[kiosk]\nrotation = 90\nidle_timeout = 20\ncontrols = reset\n");
    assert_int_equal(run_bin(dir, "--kiosk --config good.ini --check --touch-rotation 180", &err),
                     0);
    free(err);
    char op[4300];
    snprintf(op, sizeof op, "%s/out.txt", dir);
    size_t len;
    char *out = mt_test_read_file(op, &len);
    assert_non_null(out);
    assert_non_null(strstr(out, "config: good.ini\n"));
    assert_non_null(strstr(out, "idle_timeout: 20 s\n"));
    assert_non_null(strstr(out, "controls: reset\n"));
    free(out);
    /* --kiosk --check with no file anywhere (XDG_CONFIG_HOME is the empty temp dir): the defaults.
     */
    struct stat st;
    if (stat(KIOSK_SYSTEM_CONFIG, &st) != 0) {
        char empty[4096];
        snprintf(empty, sizeof empty, "%s", mt_test_tmpdir());
        assert_int_equal(run_bin(empty, "--kiosk --check", &err), 0);
        free(err);
    }
}

/* ---- solver_plugin: kiosk_config_select_solver --------------------------------- */

static void link_file(const char *target, const char *path)
{
    unlink(path);
    assert_int_equal(symlink(target, path), 0);
}

/* Loads the file at p and selects its solver; returns the status, *name the solver. */
static int select_from(const char *p, const char *text, const mt_solver_vtable_t **vt, mt_diag_t *d)
{
    write_file(p, text);
    kiosk_config_t c = {0};
    memset(d, 0, sizeof *d);
    *vt = NULL;
    int err = kiosk_config_load(p, &c, d);
    if (!err)
        err = kiosk_config_select_solver(&c, vt, d);
    kiosk_config_free(&c);
    return err;
}

static void test_config_solver_plugin(void **state)
{
    const char *good = getenv("MORPHTABLE_TEST_PLUGIN_GOOD"), *bad_abi = getenv("MORPHTABLE_TEST_PLUGIN_BAD_ABI");
    if (!good || !bad_abi)
        skip(); /* the test plugins come from tests/plugins (meson test) */
    char dir[4096], p[4300], mods[4300], plugin[4400], data[4096], installed[4400];
    snprintf(dir, sizeof dir, "%s", mt_test_tmpdir());
    snprintf(data, sizeof data, "%s", mt_test_tmpdir());
    setenv("XDG_DATA_HOME", data, 1); /* nothing installed */
    snprintf(mods, sizeof mods, "%s/mods", dir);
    assert_int_equal(mkdir(mods, 0755), 0);
    snprintf(plugin, sizeof plugin, "%s/translate.so", mods);
    link_file(good, plugin);
    snprintf(p, sizeof p, "%s/kiosk.ini", dir);
    const mt_solver_vtable_t *vt;
    mt_diag_t d;

    /* The plugin alone: its solver, loaded from the path relative to the file. */
    assert_int_equal(select_from(p, "[kiosk]\nsolver_plugin = mods/translate.so\n", &vt, &d), 0);
    assert_string_equal(vt->name, "test-translate");
    assert_string_equal(solver_plugin_path(vt), plugin);
    solver_unload_all();
    /* `solver` may name the plugin's solver, or another one. */
    assert_int_equal(select_from(p, "[kiosk]\nsolver = test-translate\nsolver_plugin = mods/translate.so\n", &vt, &d), 0);
    assert_string_equal(vt->name, "test-translate");
    solver_unload_all();
    assert_int_equal(select_from(p, "[kiosk]\nsolver = arap\nsolver_plugin = mods/translate.so\n", &vt, &d), 0);
    assert_ptr_equal(vt, solver_find("arap"));
    solver_unload_all();
    /* An unknown name is an error naming the line, the key and what there is. */
    assert_int_equal(select_from(p, "[kiosk]\nsolver = cholesky\nsolver_plugin = mods/translate.so\n", &vt, &d),
                     MT_ERR_INVALID);
    char want[9000];
    snprintf(want, sizeof want,
             "%s:2: solver: unknown solver 'cholesky' (available: laplacian, laplacian-rot, arap, arap-reach, test-translate; ", p);
    if (strncmp(d.msg, want, strlen(want)))
        fail_msg("got '%s'", d.msg);
    assert_null(vt);
    solver_unload_all();
    /* A plugin that is not there, or does not load, stops the kiosk. */
    assert_int_equal(select_from(p, "[kiosk]\nsolver_plugin = mods/gone.so\n", &vt, &d), MT_ERR_NOENT);
    snprintf(want, sizeof want, "%s:2: solver_plugin '%s/gone.so': cannot open: No such file or directory", p, mods);
    assert_string_equal(d.msg, want);
    link_file(bad_abi, plugin);
    assert_int_equal(select_from(p, "[kiosk]\n\nsolver_plugin = mods/translate.so\n", &vt, &d), MT_ERR_UNSUPPORTED);
    snprintf(want, sizeof want, "%s:3: solver_plugin: solver plugin %s was built for solver ABI 2, this morphtable speaks 1",
             p, plugin);
    assert_non_null(strstr(d.msg, want));
    assert_int_equal(solver_count(), 4); /* the built-ins only */
    /* An installed plugin by name, without solver_plugin. */
    snprintf(installed, sizeof installed, "%s/morphtable", data);
    assert_int_equal(mkdir(installed, 0755), 0);
    snprintf(installed, sizeof installed, "%s/morphtable/solvers", data);
    assert_int_equal(mkdir(installed, 0755), 0);
    snprintf(installed, sizeof installed, "%s/morphtable/solvers/test-translate.so", data);
    link_file(good, installed);
    assert_int_equal(select_from(p, "[kiosk]\nsolver = test-translate\n", &vt, &d), 0);
    assert_string_equal(solver_plugin_path(vt), installed);
    solver_unload_all();
    /* No file at all: the default. */
    kiosk_config_t c = {0};
    kiosk_config_reset(&c);
    assert_int_equal(kiosk_config_select_solver(&c, &vt, &d), 0);
    assert_ptr_equal(vt, solver_find(SOLVER_DEFAULT_NAME));
    kiosk_config_free(&c);
    unsetenv("XDG_DATA_HOME");
}

/* --kiosk --check loads the plugin and says which solver the kiosk will run. */
static void test_config_check_loads_solver_plugin(void **state)
{
    const char *good = getenv("MORPHTABLE_TEST_PLUGIN_GOOD"), *bad_abi = getenv("MORPHTABLE_TEST_PLUGIN_BAD_ABI");
    if (!good || !bad_abi)
        skip();
    char dir[4096], p[4300], plugin[4300], op[4300];
    snprintf(dir, sizeof dir, "%s", mt_test_tmpdir());
    snprintf(plugin, sizeof plugin, "%s/translate.so", dir);
    link_file(good, plugin);
    snprintf(p, sizeof p, "%s/k.ini", dir);
    write_file(p, "[kiosk]\nsolver_plugin = translate.so\n");
    snprintf(op, sizeof op, "%s/out.txt", dir);
    char *err, *out;
    size_t len;
    assert_int_equal(run_bin(dir, "--kiosk --config k.ini --check", &err), 0);
    free(err);
    out = mt_test_read_file(op, &len);
    assert_non_null(out);
    /* The file is named relative to the working folder, so is the plugin. */
    const char *want = "solver: test-translate (plugin translate.so, solver ABI 1)\nsolver_plugin: translate.so\n";
    if (!strstr(out, want))
        fail_msg("--check printed:\n%s", out);
    free(out);
    /* The command line's solver replaces the file's, and says so. */
    assert_int_equal(run_bin(dir, "--kiosk --config k.ini --check --solver arap", &err), 0);
    free(err);
    out = mt_test_read_file(op, &len);
    assert_non_null(strstr(out, "solver: arap (built-in)\n"));
    assert_non_null(strstr(out, "(the command line's solver replaces the file's)\n"));
    free(out);
    /* A plugin for another ABI: status 1, one line naming the file and the line. */
    link_file(bad_abi, plugin);
    assert_int_equal(run_bin(dir, "--kiosk --config k.ini --check", &err), 1);
    assert_int_equal(mt_test_count_lines(err), 1);
    assert_non_null(strstr(err, "morphtable: k.ini:2: solver_plugin: solver plugin "));
    assert_non_null(strstr(err, "was built for solver ABI 2, this morphtable speaks 1"));
    free(err);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config_valid_full_file),
        cmocka_unit_test(test_config_playlist_up_axes),
        cmocka_unit_test(test_config_example_file_parses),
        cmocka_unit_test(test_config_empty_gives_defaults),
        cmocka_unit_test(test_config_crlf_comments_whitespace),
        cmocka_unit_test(test_config_invalid_values),
        cmocka_unit_test(test_config_structure_errors),
        cmocka_unit_test(test_config_limits),
        cmocka_unit_test(test_config_files),
        cmocka_unit_test(test_config_default_locations),
        cmocka_unit_test(test_config_command_line),
        cmocka_unit_test(test_config_solver_plugin),
        cmocka_unit_test(test_config_check_loads_solver_plugin),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
