/* Tests for src/input/replay: parsing, every bad-input error with its line and code, writing, playback. */
#include "helpers.h"

#include "input/replay.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static const char example[] = "morphtable-replay 1\n"
                              "0    size 1280 800\n"
                              "0    ui animation on\n"
                              "100  down 0 0.52 0.40\n"
                              "116  move 0 0.55 0.38\n"
                              "500  up 0\n"
                              "600  capture pose1.png\n";

static int parse_str(const char *s, replay_script_t *out, mt_diag_t *d)
{
    memset(d, 0, sizeof *d);
    return replay_parse(s, strlen(s), out, d);
}

static void test_replay_example_parses(void **state)
{
    (void)state;
    replay_script_t s;
    mt_diag_t d;
    assert_int_equal(parse_str(example, &s, &d), 0);
    assert_int_equal(s.count, 6);
    assert_int_equal(s.cmds[0].kind, REPLAY_SIZE);
    assert_int_equal(s.cmds[0].width, 1280);
    assert_int_equal(s.cmds[0].height, 800);
    assert_int_equal(s.cmds[0].line, 2);
    assert_int_equal(s.cmds[1].kind, REPLAY_UI);
    assert_string_equal(s.cmds[1].name, "animation");
    assert_int_equal(s.cmds[1].value_kind, REPLAY_VALUE_ON);
    assert_int_equal(s.cmds[2].kind, REPLAY_DOWN);
    assert_true(s.cmds[2].time_ms == 100.0);
    assert_int_equal(s.cmds[2].slot, 0);
    assert_true(s.cmds[2].x == 0.52f && s.cmds[2].y == 0.40f);
    assert_int_equal(s.cmds[3].kind, REPLAY_MOVE);
    assert_true(s.cmds[3].x == 0.55f && s.cmds[3].y == 0.38f);
    assert_int_equal(s.cmds[4].kind, REPLAY_UP);
    assert_int_equal(s.cmds[5].kind, REPLAY_CAPTURE);
    assert_string_equal(s.cmds[5].path, "pose1.png");
    assert_int_equal(s.cmds[5].line, 7);
    replay_script_free(&s);
    assert_null(s.cmds);
    replay_script_free(&s); /* twice is fine */
    replay_script_free(NULL);
}

static void test_replay_all_commands_comments_blank_lines(void **state)
{
    (void)state;
    const char *src = "morphtable-replay 1   # header comment\n"
                      "# a comment\n"
                      "\n"
                      "   \t \n"
                      "0 ui parts 7\n"
                      "0\tui reset   # tap the reset button\n"
                      "0 ui widget-follow off\n"
                      "10.5 down 15 0 1\n"
                      "20 cancel 15\n"
                      "20 down 15 1 0\n"
                      "30 up 15\n"
                      "40 capture shots/a.png\n"
                      "50 wait\n"
                      "60 end\n"
                      "# trailing comment\n";
    replay_script_t s;
    mt_diag_t d;
    assert_int_equal(parse_str(src, &s, &d), 0);
    assert_int_equal(s.count, 10);
    assert_int_equal(s.cmds[0].value_kind, REPLAY_VALUE_NUMBER);
    assert_true(s.cmds[0].value == 7.0);
    assert_int_equal(s.cmds[0].line, 5);
    assert_int_equal(s.cmds[1].value_kind, REPLAY_VALUE_NONE);
    assert_string_equal(s.cmds[1].name, "reset");
    assert_int_equal(s.cmds[2].value_kind, REPLAY_VALUE_OFF);
    assert_true(s.cmds[3].time_ms == 10.5);
    assert_int_equal(s.cmds[3].slot, 15);
    assert_int_equal(s.cmds[4].kind, REPLAY_CANCEL);
    assert_string_equal(s.cmds[7].path, "shots/a.png");
    assert_int_equal(s.cmds[8].kind, REPLAY_WAIT);
    assert_int_equal(s.cmds[9].kind, REPLAY_END);
    replay_script_free(&s);
}

static void test_replay_crlf(void **state)
{
    (void)state;
    const char *src = "morphtable-replay 1\r\n0 down 3 0.5 0.5\r\n\r\n# c\r\n8 up 3\r\n";
    replay_script_t s;
    mt_diag_t d;
    assert_int_equal(parse_str(src, &s, &d), 0);
    assert_int_equal(s.count, 2);
    assert_int_equal(s.cmds[1].kind, REPLAY_UP);
    assert_int_equal(s.cmds[1].line, 5);
    replay_script_free(&s);
    /* A stray CR inside a line is a control character. */
    assert_int_equal(parse_str("morphtable-replay 1\n0 wa\rit\n", &s, &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "line 2:"));
}

static void test_replay_no_trailing_newline(void **state)
{
    (void)state;
    replay_script_t s;
    mt_diag_t d;
    assert_int_equal(parse_str("morphtable-replay 1\n0 down 0 0.25 0.75\n5 up 0", &s, &d), 0);
    assert_int_equal(s.count, 2);
    assert_int_equal(s.cmds[1].kind, REPLAY_UP);
    replay_script_free(&s);
    assert_int_equal(parse_str("morphtable-replay 1", &s, &d), 0);
    assert_int_equal(s.count, 0);
    replay_script_free(&s);
    /* Not NUL-terminated: the parser must stop at len (ASan checks the overread). */
    const char text[] = "morphtable-replay 1\n0 capture a.png";
    char *exact = malloc(sizeof text - 1);
    memcpy(exact, text, sizeof text - 1);
    memset(&d, 0, sizeof d);
    assert_int_equal(replay_parse(exact, sizeof text - 1, &s, &d), 0);
    assert_string_equal(s.cmds[0].path, "a.png");
    replay_script_free(&s);
    free(exact);
}

typedef struct bad_case {
    const char *body; /* after a valid header line, unless header is set */
    bool header;      /* body is the whole script */
    int code;
    unsigned line;
    const char *needle; /* part of the message */
} bad_case_t;

static const bad_case_t bad_cases[] = {
    {"", true, MT_ERR_FORMAT, 1, "expected 'morphtable-replay 1'"},
    {"\n0 wait\n", true, MT_ERR_FORMAT, 1, "expected 'morphtable-replay 1'"},
    {"0 wait\n", true, MT_ERR_FORMAT, 1, "expected 'morphtable-replay 1'"},
    {"morphtable-replay\n", true, MT_ERR_FORMAT, 1, "expected"},
    {"morphtable-replay 1 x\n", true, MT_ERR_FORMAT, 1, "expected"},
    {"morphtable-replay 2\n", true, MT_ERR_UNSUPPORTED, 1, "version 2"},
    {"# comment\nmorphtable-replay 1\n", true, MT_ERR_FORMAT, 1, "expected"},
    {"0 frobnicate\n", false, MT_ERR_FORMAT, 2, "unknown command 'frobnicate'"},
    {"0 wait\n\n# x\n10 frobnicate 1 2\n", false, MT_ERR_FORMAT, 5, "unknown command"},
    {"0\n", false, MT_ERR_FORMAT, 2, "missing command"},
    {"abc wait\n", false, MT_ERR_FORMAT, 2, "bad time 'abc'"},
    {"10ms wait\n", false, MT_ERR_FORMAT, 2, "bad time '10ms'"},
    {"nan wait\n", false, MT_ERR_FORMAT, 2, "bad time"},
    {"inf wait\n", false, MT_ERR_FORMAT, 2, "bad time"},
    {"1e400 wait\n", false, MT_ERR_FORMAT, 2, "bad time"},
    {"-1 wait\n", false, MT_ERR_RANGE, 2, "time"},
    {"2e9 wait\n", false, MT_ERR_RANGE, 2, "time"},
    {"10 wait\n5 wait\n", false, MT_ERR_FORMAT, 3, "backwards"},
    {"0 down 0 0.5x 0.5\n", false, MT_ERR_FORMAT, 2, "bad x '0.5x'"},
    {"0 down 0 0.5 nan\n", false, MT_ERR_FORMAT, 2, "bad y 'nan'"},
    {"0 down 0 0.5 inf\n", false, MT_ERR_FORMAT, 2, "bad y"},
    {"0 down 1.5 0.5 0.5\n", false, MT_ERR_FORMAT, 2, "bad slot '1.5'"},
    {"0 down -1 0.5 0.5\n", false, MT_ERR_FORMAT, 2, "bad slot"},
    {"0 down 0 1.5 0.5\n", false, MT_ERR_RANGE, 2, "outside [0,1]"},
    {"0 down 0 0.5 -0.01\n", false, MT_ERR_RANGE, 2, "outside [0,1]"},
    {"0 down 0 1e300 0\n", false, MT_ERR_RANGE, 2, "outside [0,1]"},
    {"0 down 0 0.5 0.5\n1 move 0 0.5 2\n", false, MT_ERR_RANGE, 3, "outside [0,1]"},
    {"0 down 16 0.5 0.5\n", false, MT_ERR_RANGE, 2, "slot 16 out of range (0 .. 15)"},
    {"0 up 99\n", false, MT_ERR_RANGE, 2, "slot 99 out of range"},
    {"0 down 0 0.5\n", false, MT_ERR_FORMAT, 2, "'down' takes 3 arguments (SLOT X Y), got 2"},
    {"0 down 0 0.5 0.5 1\n", false, MT_ERR_FORMAT, 2, "takes 3 arguments"},
    {"0 up\n", false, MT_ERR_FORMAT, 2, "'up' takes 1 argument (SLOT), got 0"},
    {"0 wait 5\n", false, MT_ERR_FORMAT, 2, "'wait' takes 0 arguments, got 1"},
    {"0 ui\n", false, MT_ERR_FORMAT, 2, "'ui' takes 1 to 2 arguments"},
    {"0 ui animation on off\n", false, MT_ERR_FORMAT, 2, "takes 1 to 2"},
    {"0 size 1 2 3 4 5 6 7 8 9\n", false, MT_ERR_FORMAT, 2, "got more than"},
    {"0 size 1280\n", false, MT_ERR_FORMAT, 2, "takes 2 arguments"},
    {"0 size 1280 8x0\n", false, MT_ERR_FORMAT, 2, "bad size '8x0'"},
    {"0 size 0 800\n", false, MT_ERR_RANGE, 2, "size 0x800"},
    {"0 size 99999 800\n", false, MT_ERR_RANGE, 2, "out of range"},
    {"0 ui frobnicate\n", false, MT_ERR_FORMAT, 2, "unknown ui control 'frobnicate'"},
    {"0 ui animation maybe\n", false, MT_ERR_FORMAT, 2, "bad value 'maybe'"},
    {"0 ui parts nan\n", false, MT_ERR_FORMAT, 2, "bad value"},
    /* Reset parts is a button (issue 14): a value is a typo for another control. */
    {"0 ui parts 7\n10 ui reset-parts on\n", false, MT_ERR_FORMAT, 3, "ui reset-parts takes no value"},
    {"0 ui reset-parts 3\n", false, MT_ERR_FORMAT, 2, "ui reset-parts takes no value"},
    {"0 ui reset-parts now\n", false, MT_ERR_FORMAT, 2, "bad value 'now'"},
    {"0 ui reset_parts\n", false, MT_ERR_FORMAT, 2, "unknown ui control 'reset_parts'"},
    {"0 up 0\n", false, MT_ERR_FORMAT, 2, "never pressed"},
    {"0 move 3 0.5 0.5\n", false, MT_ERR_FORMAT, 2, "never pressed"},
    {"0 cancel 3\n", false, MT_ERR_FORMAT, 2, "never pressed"},
    {"0 down 0 0.5 0.5\n1 up 0\n2 up 0\n", false, MT_ERR_FORMAT, 4, "already released (3)"},
    {"0 down 0 0.5 0.5\n1 cancel 0\n2 move 0 0.1 0.1\n", false, MT_ERR_FORMAT, 4,
     "already released"},
    {"0 down 0 0.5 0.5\n1 down 0 0.5 0.5\n", false, MT_ERR_FORMAT, 3, "already down (since 2)"},
    {"0 capture /tmp/x.png\n", false, MT_ERR_FORMAT, 2, "absolute"},
    {"0 capture ../x.png\n", false, MT_ERR_FORMAT, 2, "'..'"},
    {"0 capture a/../../x.png\n", false, MT_ERR_FORMAT, 2, "'..'"},
    {"0 capture a//x.png\n", false, MT_ERR_FORMAT, 2, "empty path component"},
    {"0 capture x.jpg\n", false, MT_ERR_FORMAT, 2, ".png"},
    {"0 capture .png\n", false, MT_ERR_FORMAT, 2, ".png"},
    {"0 capture a\\b.png\n", false, MT_ERR_FORMAT, 2, "capture path"},
    {"0 end\n1 wait\n", false, MT_ERR_FORMAT, 3, "after 'end' (2)"},
    {"0 wait\x01\n", false, MT_ERR_FORMAT, 2, "control character 0x01"},
};

static void test_replay_bad_input_line_and_code(void **state)
{
    (void)state;
    for (size_t i = 0; i < sizeof bad_cases / sizeof bad_cases[0]; i++) {
        const bad_case_t *c = &bad_cases[i];
        char src[512];
        snprintf(src, sizeof src, "%s%s", c->header ? "" : "morphtable-replay 1\n", c->body);
        replay_script_t s;
        mt_diag_t d;
        int r = parse_str(src, &s, &d);
        char want[32];
        snprintf(want, sizeof want, "line %u: ", c->line);
        if (r != c->code || strncmp(d.msg, want, strlen(want)) != 0 ||
            !strstr(d.msg, c->needle) || strchr(d.msg, '\n')) {
            print_error("case %zu: %s\n  got %d (%s) '%s'\n  want %d '%s...%s'\n", i, src, r,
                        mt_err_name(r), d.msg, c->code, want, c->needle);
            fail();
        }
        assert_null(s.cmds);
        assert_int_equal(s.count, 0);
    }
}

static void test_replay_nul_byte(void **state)
{
    (void)state;
    const char src[] = "morphtable-replay 1\n0 wait\n0 wa\0it\n";
    replay_script_t s;
    mt_diag_t d = {{0}};
    assert_int_equal(replay_parse(src, sizeof src - 1, &s, &d), MT_ERR_FORMAT);
    assert_string_equal(d.msg, "line 3: control character 0x00 at column 5");
}

static void test_replay_line_too_long(void **state)
{
    (void)state;
    size_t n = 20 + 1 + 2 + REPLAY_LINE_MAX + 8;
    char *src = malloc(n + 1);
    strcpy(src, "morphtable-replay 1\n0 wait\n# ");
    size_t at = strlen(src);
    memset(src + at, 'x', n - at);
    src[n] = 0;
    replay_script_t s;
    mt_diag_t d;
    assert_int_equal(parse_str(src, &s, &d), MT_ERR_LIMIT);
    assert_non_null(strstr(d.msg, "line 3: longer than 1024 bytes"));
    /* Exactly REPLAY_LINE_MAX bytes (plus CRLF) is fine. */
    memset(src + at, 'x', REPLAY_LINE_MAX - 2);
    strcpy(src + at + REPLAY_LINE_MAX - 2, "\r\n");
    assert_int_equal(parse_str(src, &s, &d), 0);
    replay_script_free(&s);
    free(src);
}

static void test_replay_too_many_commands(void **state)
{
    (void)state;
    size_t n = (size_t)REPLAY_MAX_COMMANDS + 1;
    const char *head = "morphtable-replay 1\n";
    size_t len = strlen(head) + n * 7;
    char *src = malloc(len + 1);
    strcpy(src, head);
    char *p = src + strlen(head);
    for (size_t i = 0; i < n; i++, p += 7)
        memcpy(p, "0 wait\n", 7);
    *p = 0;
    replay_script_t s;
    mt_diag_t d = {{0}};
    assert_int_equal(replay_parse(src, len, &s, &d), MT_ERR_LIMIT);
    char want[64];
    snprintf(want, sizeof want, "line %zu: more than %u commands", n + 1, REPLAY_MAX_COMMANDS);
    assert_string_equal(d.msg, want);
    /* One fewer fits. */
    assert_int_equal(replay_parse(src, len - 7, &s, &d), 0);
    assert_int_equal(s.count, REPLAY_MAX_COMMANDS);
    replay_script_free(&s);
    free(src);
}

static bool cmd_equal(const replay_cmd_t *a, const replay_cmd_t *b)
{
    if (a->time_ms != b->time_ms || a->kind != b->kind || a->slot != b->slot || a->x != b->x ||
        a->y != b->y || a->width != b->width || a->height != b->height ||
        a->value_kind != b->value_kind || a->value != b->value)
        return false;
    if ((a->name == NULL) != (b->name == NULL) || (a->name && strcmp(a->name, b->name)))
        return false;
    if ((a->path == NULL) != (b->path == NULL) || (a->path && strcmp(a->path, b->path)))
        return false;
    return true;
}

static void test_replay_round_trip(void **state)
{
    (void)state;
    replay_cmd_t cmds[] = {
        {.time_ms = 0, .kind = REPLAY_SIZE, .width = 1280, .height = 800},
        {.time_ms = 0, .kind = REPLAY_UI, .name = "animation", .value_kind = REPLAY_VALUE_ON},
        {.time_ms = 0.1, .kind = REPLAY_UI, .name = "parts", .value_kind = REPLAY_VALUE_NUMBER,
         .value = 1.0 / 3.0},
        {.time_ms = 0.1, .kind = REPLAY_UI, .name = "reset"},
        {.time_ms = 0.1, .kind = REPLAY_UI, .name = "reset-parts"},
        {.time_ms = 16.666666666666668, .kind = REPLAY_DOWN, .slot = 3, .x = 1.0f / 3.0f,
         .y = 0.1f},
        {.time_ms = 33.3, .kind = REPLAY_MOVE, .slot = 3, .x = 0.99999994f, .y = 1e-30f},
        {.time_ms = 33.3, .kind = REPLAY_DOWN, .slot = 15, .x = 0, .y = 1},
        {.time_ms = 50, .kind = REPLAY_CANCEL, .slot = 15},
        {.time_ms = 1e6 + 0.125, .kind = REPLAY_UP, .slot = 3},
        {.time_ms = 1e6 + 0.125, .kind = REPLAY_CAPTURE, .path = "dir/pose1.png"},
        {.time_ms = 2e6, .kind = REPLAY_WAIT},
        {.time_ms = 2e6, .kind = REPLAY_END},
    };
    size_t n = sizeof cmds / sizeof cmds[0];
    char path[4096];
    snprintf(path, sizeof path, "%s/rec.replay", mt_test_tmpdir());
    mt_diag_t d = {{0}};
    assert_int_equal(replay_write(path, cmds, n, &d), 0);
    replay_script_t s;
    assert_int_equal(replay_read(path, &s, &d), 0);
    assert_int_equal(s.count, n);
    for (size_t i = 0; i < n; i++) {
        if (!cmd_equal(&cmds[i], &s.cmds[i])) {
            print_error("command %zu differs after the round trip\n", i);
            fail();
        }
        assert_int_equal(s.cmds[i].line, i + 2);
    }
    /* And parse(write(parse(x))) is the same text. */
    char path2[4096];
    snprintf(path2, sizeof path2, "%s/rec2.replay", mt_test_tmpdir());
    assert_int_equal(replay_write(path2, s.cmds, s.count, &d), 0);
    size_t l1, l2;
    char *t1 = mt_test_read_file(path, &l1), *t2 = mt_test_read_file(path2, &l2);
    assert_non_null(t1);
    assert_non_null(t2);
    assert_int_equal(l1, l2);
    assert_memory_equal(t1, t2, l1);
    assert_non_null(strstr(t1, "morphtable-replay 1\n0 size 1280 800\n"));
    free(t1);
    free(t2);
    replay_script_free(&s);
    /* The example survives too. */
    assert_int_equal(parse_str(example, &s, &d), 0);
    assert_int_equal(replay_write(path, s.cmds, s.count, &d), 0);
    replay_script_t s2;
    assert_int_equal(replay_read(path, &s2, &d), 0);
    assert_int_equal(s2.count, s.count);
    for (size_t i = 0; i < s.count; i++)
        assert_true(cmd_equal(&s.cmds[i], &s2.cmds[i]));
    replay_script_free(&s);
    replay_script_free(&s2);
}

static void test_replay_write_rejects_invalid(void **state)
{
    (void)state;
    char path[4096];
    snprintf(path, sizeof path, "%s/bad.replay", mt_test_tmpdir());
    replay_cmd_t cmds[] = {
        {.time_ms = 0, .kind = REPLAY_DOWN, .slot = 0, .x = 0.5f, .y = 0.5f},
        {.time_ms = 1, .kind = REPLAY_UP, .slot = 0},
        {.time_ms = 2, .kind = REPLAY_UP, .slot = 0},
    };
    mt_diag_t d = {{0}};
    assert_int_equal(replay_write(path, cmds, 3, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "command 2"));
    assert_non_null(strstr(d.msg, "already released"));
    struct stat st;
    assert_int_not_equal(stat(path, &st), 0); /* nothing written */
    replay_cmd_t bad_path = {.kind = REPLAY_CAPTURE, .path = "../x.png"};
    assert_int_equal(replay_write(path, &bad_path, 1, &d), MT_ERR_INVALID);
    replay_cmd_t bad_name = {.kind = REPLAY_UI, .name = "nope"};
    assert_int_equal(replay_write(path, &bad_name, 1, &d), MT_ERR_INVALID);
    replay_cmd_t reset_on = {.kind = REPLAY_UI, .name = "reset-parts", .value_kind = REPLAY_VALUE_ON};
    assert_int_equal(replay_write(path, &reset_on, 1, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "reset-parts takes no value"));
    replay_cmd_t nan_x = {.kind = REPLAY_DOWN, .x = NAN};
    assert_int_equal(replay_write(path, &nan_x, 1, &d), MT_ERR_INVALID);
    assert_int_not_equal(stat(path, &st), 0);
    /* An empty recording is just the header. */
    assert_int_equal(replay_write(path, NULL, 0, &d), 0);
    size_t len;
    char *t = mt_test_read_file(path, &len);
    assert_string_equal(t, "morphtable-replay 1\n");
    free(t);
}

static void test_replay_read_missing_file(void **state)
{
    (void)state;
    replay_script_t s;
    mt_diag_t d = {{0}};
    assert_int_equal(replay_read("/nonexistent/dir/x.replay", &s, &d), MT_ERR_NOENT);
    assert_non_null(strstr(d.msg, "/nonexistent/dir/x.replay: "));
    char path[4096];
    snprintf(path, sizeof path, "%s/bad.replay", mt_test_tmpdir());
    FILE *f = fopen(path, "wb");
    fputs("morphtable-replay 1\n0 frobnicate\n", f);
    fclose(f);
    assert_int_equal(replay_read(path, &s, &d), MT_ERR_FORMAT);
    char want[4200];
    snprintf(want, sizeof want, "%s: line 2: unknown command 'frobnicate'", path);
    assert_string_equal(d.msg, want);
}

/* Records what the player yields as a compact string, e.g. "D0@0.1 F@0.1". */
typedef struct trace {
    char buf[4096];
    size_t n;
    int stop_after; /* stop (return 7) after this many items; 0 = never */
    int items;
} trace_t;

static int record(void *user, const input_event_t *ev, const replay_cmd_t *cmd)
{
    trace_t *t = user;
    static const char letters[] = {'D', 'M', 'U', 'C', 'F'};
    if (ev && ev->type == INPUT_FRAME) {
        assert_null(cmd);
        t->n += (size_t)snprintf(t->buf + t->n, sizeof t->buf - t->n, "F@%g ", ev->time);
    } else if (ev) {
        assert_non_null(cmd);
        t->n += (size_t)snprintf(t->buf + t->n, sizeof t->buf - t->n, "%c%u@%g", letters[ev->type],
                                 ev->slot, ev->time);
        if (ev->type == INPUT_DOWN || ev->type == INPUT_MOTION)
            t->n += (size_t)snprintf(t->buf + t->n, sizeof t->buf - t->n, "(%g,%g)",
                                     (double)ev->x, (double)ev->y);
        t->buf[t->n++] = ' ';
    } else {
        assert_non_null(cmd);
        t->n += (size_t)snprintf(t->buf + t->n, sizeof t->buf - t->n, "cmd%d@%g ",
                                 (int)cmd->kind, cmd->time_ms);
    }
    t->buf[t->n] = 0;
    t->items++;
    return t->stop_after && t->items == t->stop_after ? 7 : 0;
}

static void test_replay_player_event_order(void **state)
{
    (void)state;
    const char *src = "morphtable-replay 1\n"
                      "0 size 64 32\n"
                      "0 down 0 0.5 0.25\n"
                      "100 down 1 1 0\n"    /* exactly on step 1 (dt 0.1 s) */
                      "120 move 0 0.75 0.5\n"
                      "150 move 0 1 1\n"    /* same step as 120: both before its FRAME */
                      "200 ui volume on\n"
                      "200 up 0\n"
                      "350 cancel 1\n"
                      "400 end\n";
    replay_script_t s;
    mt_diag_t d;
    assert_int_equal(parse_str(src, &s, &d), 0);
    replay_player_t p;
    assert_int_equal(replay_player_init(&p, s.cmds, s.count, 0.1, &d), 0);
    trace_t t = {.n = 0};
    assert_int_equal(replay_events_until(&p, 0.25, record, &t), 0);
    assert_string_equal(t.buf, "cmd0@0 D0@0(0.5,0.25) F@0 "
                               "D1@0.1(1,0) F@0.1 "
                               "M0@0.12(0.75,0.5) M0@0.15(1,1) cmd5@200 U0@0.2 F@0.2 ");
    assert_false(replay_player_done(&p));
    t.n = 0;
    t.buf[0] = 0;
    assert_int_equal(replay_events_until(&p, 0.25, record, &t), 0); /* nothing new */
    assert_string_equal(t.buf, "");
    assert_int_equal(replay_events_until(&p, 0.5, record, &t), 0);
    /* 350 ms is not due at step 3 (0.3 s), so it waits for step 4; 400 ms is exactly on
     * step 4 and lands before that frame despite 4 * 0.1 rounding. */
    assert_string_equal(t.buf, "F@0.3 C1@0.35 cmd8@400 F@0.4 F@0.5 ");
    assert_true(replay_player_done(&p));

    /* Deterministic and resumable: stopping after each item gives the same stream. */
    trace_t all = {.n = 0}, pieces = {.n = 0, .stop_after = 1};
    replay_player_t a, b;
    assert_int_equal(replay_player_init(&a, s.cmds, s.count, 1.0 / 60.0, &d), 0);
    assert_int_equal(replay_player_init(&b, s.cmds, s.count, 1.0 / 60.0, &d), 0);
    assert_int_equal(replay_events_until(&a, 0.5, record, &all), 0);
    int r;
    while ((r = replay_events_until(&b, 0.5, record, &pieces)) == 7)
        pieces.stop_after++;
    assert_int_equal(r, 0);
    assert_string_equal(all.buf, pieces.buf);
    /* At 60 Hz, 100 ms is step 6 exactly: the down lands before that frame. */
    assert_non_null(strstr(all.buf, "D1@0.1(1,0) F@0.1 "));
    replay_script_free(&s);
}

static void test_replay_player_bad_args(void **state)
{
    (void)state;
    replay_player_t p;
    mt_diag_t d = {{0}};
    assert_int_equal(replay_player_init(&p, NULL, 0, 0.0, &d), MT_ERR_INVALID);
    assert_int_equal(replay_player_init(&p, NULL, 0, NAN, &d), MT_ERR_INVALID);
    assert_int_equal(replay_player_init(&p, NULL, 3, 0.1, &d), MT_ERR_INVALID);
    assert_int_equal(replay_player_init(&p, NULL, 0, 0.1, &d), 0);
    trace_t t = {.n = 0};
    assert_int_equal(replay_events_until(&p, INFINITY, record, &t), MT_ERR_INVALID);
    assert_int_equal(replay_events_until(&p, 0.1, NULL, &t), MT_ERR_INVALID);
    assert_int_equal(replay_events_until(&p, 0.1, record, &t), 0);
    assert_string_equal(t.buf, "F@0 F@0.1 ");
    assert_true(replay_player_done(&p));
}

/* At most REPLAY_MAX_DOWNS_PER_STEP touches may start within one 60 Hz step
 * (the touch queue holds every up then): one more is refused with its line;
 * the same downs spread over more than a step are fine. */
static void test_replay_too_many_downs_in_one_step(void **state)
{
    (void)state;
    static char text[65536];
    for (int spread = 0; spread < 2; spread++) {
        size_t k = (size_t)snprintf(text, sizeof text, "morphtable-replay 1\n");
        for (uint32_t i = 0; i <= REPLAY_MAX_DOWNS_PER_STEP; i++) {
            double t = 100.0 + (spread ? 0.5 * i : 0.01 * i);
            k += (size_t)snprintf(text + k, sizeof text - k, "%.3f down %u 0.5 0.5\n%.3f up %u\n", t,
                                  i % INPUT_MAX_SLOTS, t, i % INPUT_MAX_SLOTS);
        }
        replay_script_t s;
        mt_diag_t d = {{0}};
        int err = parse_str(text, &s, &d);
        if (spread) {
            assert_int_equal(err, 0); /* 49 downs over 24 ms: two steps */
            replay_script_free(&s);
        } else {
            assert_int_equal(err, MT_ERR_LIMIT);
            char want[64];
            snprintf(want, sizeof want, "line %u: more than %u downs", 2 + 2 * REPLAY_MAX_DOWNS_PER_STEP,
                     REPLAY_MAX_DOWNS_PER_STEP);
            assert_non_null(strstr(d.msg, want));
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_replay_example_parses),
        cmocka_unit_test(test_replay_all_commands_comments_blank_lines),
        cmocka_unit_test(test_replay_crlf),
        cmocka_unit_test(test_replay_no_trailing_newline),
        cmocka_unit_test(test_replay_bad_input_line_and_code),
        cmocka_unit_test(test_replay_nul_byte),
        cmocka_unit_test(test_replay_line_too_long),
        cmocka_unit_test(test_replay_too_many_commands),
        cmocka_unit_test(test_replay_round_trip),
        cmocka_unit_test(test_replay_write_rejects_invalid),
        cmocka_unit_test(test_replay_read_missing_file),
        cmocka_unit_test(test_replay_player_event_order),
        cmocka_unit_test(test_replay_player_bad_args),
        cmocka_unit_test(test_replay_too_many_downs_in_one_step),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
