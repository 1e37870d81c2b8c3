/* Tests for src/anim/recording: layers, the merge (order, slot remapping), layer removal, the tagged script round trip and the errors of bad recordings. */
#include "helpers.h"

#include "anim/recording.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *ui_name(const char *n)
{
    for (size_t i = 0; replay_ui_names[i]; i++)
        if (!strcmp(replay_ui_names[i], n))
            return replay_ui_names[i];
    fail_msg("no ui name %s", n);
    return NULL;
}

static void add(recording_layer_t *l, double t, replay_kind_t k, uint32_t slot, float x, float y)
{
    mt_diag_t d = {{0}};
    replay_cmd_t c = {.time_ms = t, .kind = k, .slot = slot, .x = x, .y = y};
    if (recording_layer_append(l, &c, &d))
        fail_msg("append: %s", d.msg);
}

static void add_ui(recording_layer_t *l, double t, const char *name, replay_value_kind_t vk, double v)
{
    mt_diag_t d = {{0}};
    replay_cmd_t c = {.time_ms = t, .kind = REPLAY_UI, .name = ui_name(name), .value_kind = vk, .value = v};
    if (recording_layer_append(l, &c, &d))
        fail_msg("append: %s", d.msg);
}

/* Two layers: L1 drags slot 0 from 600 to 900 ms; L2 (recorded while L1
 * played) drags its own slot 0 from 700 to 800 ms, then taps at 1000. */
static void two_layers(recording_t *r)
{
    mt_diag_t d = {{0}};
    recording_init(r);
    replay_cmd_t size = {.kind = REPLAY_SIZE, .width = 640, .height = 400};
    replay_cmd_t anim = {.kind = REPLAY_UI, .name = ui_name("animation"), .value_kind = REPLAY_VALUE_ON};
    assert_int_equal(recording_preamble_add(r, &size, &d), 0);
    assert_int_equal(recording_preamble_add(r, &anim, &d), 0);
    recording_layer_t l;
    recording_layer_init(&l, 500.0);
    add(&l, 600, REPLAY_DOWN, 0, 0.5f, 0.5f);
    add(&l, 700, REPLAY_MOVE, 0, 0.55f, 0.45f);
    add_ui(&l, 750, "pin", REPLAY_VALUE_ON, 0);
    add(&l, 900, REPLAY_UP, 0, 0, 0);
    assert_int_equal(recording_layer_close(&l, 950.0, &d), 0);
    assert_int_equal(recording_add_layer(r, &l, &d), 0);
    assert_null(l.cmds);
    recording_layer_init(&l, 500.0);
    add(&l, 700, REPLAY_DOWN, 0, 0.3f, 0.2f);
    add(&l, 800, REPLAY_UP, 0, 0, 0);
    add(&l, 1000, REPLAY_DOWN, 0, 0.1f, 0.1f);
    add(&l, 1016.6666666666666, REPLAY_UP, 0, 0, 0);
    assert_int_equal(recording_layer_close(&l, 1100.0, &d), 0);
    assert_int_equal(recording_add_layer(r, &l, &d), 0);
}

static void test_recording_merge_orders_by_time_newest_layer_first(void **state)
{
    (void)state;
    recording_t r;
    two_layers(&r);
    recording_stream_t s;
    mt_diag_t d = {{0}};
    assert_int_equal(recording_merge(&r, UINT32_MAX, &s, &d), 0);
    /* 2 marks per layer + 4 + 4 commands. */
    assert_int_equal(s.count, 12);
    for (size_t i = 1; i < s.count; i++)
        assert_true(s.cmds[i].time_ms >= s.cmds[i - 1].time_ms);
    /* t = 500: both start marks, newest layer first. */
    assert_int_equal(s.cmds[0].kind, REPLAY_WAIT);
    assert_int_equal(s.layer[0], 1);
    assert_int_equal(s.index[0], RECORDING_MARK_START);
    assert_int_equal(s.layer[1], 0);
    /* t = 700: L2's down before L1's move. */
    size_t i700 = 0;
    while (s.cmds[i700].time_ms < 700)
        i700++;
    assert_int_equal(s.layer[i700], 1);
    assert_int_equal(s.cmds[i700].kind, REPLAY_DOWN);
    assert_int_equal(s.layer[i700 + 1], 0);
    assert_int_equal(s.cmds[i700 + 1].kind, REPLAY_MOVE);
    /* The ui command keeps its place and value. */
    assert_int_equal(s.cmds[i700 + 2].kind, REPLAY_UI);
    assert_string_equal(s.cmds[i700 + 2].name, "pin");
    /* Only layer 1 (mask): its own commands in order, slots untouched. */
    recording_stream_t one;
    assert_int_equal(recording_merge(&r, 1u << 0, &one, &d), 0);
    assert_int_equal(one.count, 6);
    assert_int_equal(one.remapped, 0);
    for (size_t i = 0; i < one.count; i++)
        assert_int_equal(one.layer[i], 0);
    recording_stream_free(&one);
    recording_stream_free(&s);
    recording_free(&r);
}

static void test_recording_merge_remaps_colliding_slots(void **state)
{
    (void)state;
    recording_t r;
    two_layers(&r);
    recording_stream_t s;
    mt_diag_t d = {{0}};
    assert_int_equal(recording_merge(&r, UINT32_MAX, &s, &d), 0);
    /* L2's first finger (700..800) finds slot 0 held by L1: the lowest free
     * is 1, for its whole life; its second finger (1000) gets slot 0 back. */
    assert_int_equal(s.remapped, 1);
    assert_int_equal(s.dropped, 0);
    for (size_t i = 0; i < s.count; i++) {
        if (s.cmds[i].kind == REPLAY_WAIT || s.cmds[i].kind == REPLAY_UI)
            continue;
        uint32_t want = s.layer[i] == 1 && s.cmds[i].time_ms <= 800 ? 1u : 0u;
        assert_int_equal(s.cmds[i].slot, want);
    }
    /* The merged stream is a valid replay script. */
    char *text;
    size_t len;
    assert_int_equal(replay_format(s.cmds, s.count, NULL, &text, &len, &d), 0);
    free(text);
    recording_stream_free(&s);
    recording_free(&r);

    /* More fingers at once than slots: the extra finger is left out. */
    recording_init(&r);
    for (uint32_t k = 0; k < 2; k++) {
        recording_layer_t l;
        recording_layer_init(&l, 500);
        for (uint32_t f = 0; f < (k ? 1u : (uint32_t)INPUT_MAX_SLOTS); f++)
            add(&l, 600, REPLAY_DOWN, f, 0.5f, 0.5f);
        add(&l, 700, REPLAY_MOVE, 0, 0.6f, 0.5f);
        assert_int_equal(recording_layer_close(&l, 800, &d), 0);
        assert_int_equal(recording_add_layer(&r, &l, &d), 0);
    }
    assert_int_equal(recording_merge(&r, UINT32_MAX, &s, &d), 0);
    assert_int_equal(s.dropped, 1);
    assert_int_equal(replay_format(s.cmds, s.count, NULL, &text, &len, &d), 0);
    free(text);
    /* The newest layer's finger came first (same time): an old one is left out. */
    uint32_t downs = 0;
    for (size_t i = 0; i < s.count; i++)
        downs += s.cmds[i].kind == REPLAY_DOWN;
    assert_int_equal(downs, INPUT_MAX_SLOTS);
    assert_int_equal(s.cmds[2].kind, REPLAY_DOWN);
    assert_int_equal(s.layer[2], 1);
    assert_int_equal(s.cmds[2].slot, 0);
    recording_stream_free(&s);
    recording_free(&r);
}

static void test_recording_layer_remove(void **state)
{
    (void)state;
    recording_t r;
    two_layers(&r);
    mt_diag_t d = {{0}};
    assert_true(recording_end_ms(&r) == 1100.0);
    assert_int_equal(recording_remove_layer(&r, 2, &d), MT_ERR_RANGE);
    assert_non_null(strstr(d.msg, "no layer 3"));
    /* Removing the newest layer gives back the first one's stream exactly. */
    recording_stream_t before, after;
    assert_int_equal(recording_merge(&r, 1u << 0, &before, &d), 0);
    assert_int_equal(recording_remove_layer(&r, 1, &d), 0);
    assert_int_equal(r.layer_count, 1);
    assert_true(recording_end_ms(&r) == 950.0);
    assert_int_equal(recording_merge(&r, UINT32_MAX, &after, &d), 0);
    assert_int_equal(before.count, after.count);
    assert_memory_equal(before.cmds, after.cmds, sizeof *before.cmds * before.count);
    recording_stream_free(&before);
    recording_stream_free(&after);
    /* Removing the oldest moves the newer ones down. */
    recording_free(&r);
    two_layers(&r);
    double l2_end = r.layers[1].end_ms;
    assert_int_equal(recording_remove_layer(&r, 0, &d), 0);
    assert_int_equal(r.layer_count, 1);
    assert_true(r.layers[0].end_ms == l2_end);
    assert_int_equal(r.layers[0].cmds[0].kind, REPLAY_DOWN);
    assert_true(r.layers[0].cmds[0].x == 0.3f);
    assert_null(r.layers[1].cmds);
    assert_int_equal(recording_remove_layer(&r, 0, &d), 0);
    assert_int_equal(r.layer_count, 0);
    assert_true(recording_end_ms(&r) == RECORDING_LEAD_MS);
    recording_free(&r);
}

static void test_recording_layer_rules_and_close(void **state)
{
    (void)state;
    recording_layer_t l;
    mt_diag_t d = {{0}};
    recording_layer_init(&l, 500);
    replay_cmd_t c = {.time_ms = 600, .kind = REPLAY_MOVE, .slot = 3, .x = 0.5f, .y = 0.5f};
    assert_int_equal(recording_layer_append(&l, &c, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "slot 3"));
    c.kind = REPLAY_DOWN;
    assert_int_equal(recording_layer_append(&l, &c, &d), 0);
    assert_int_equal(recording_layer_append(&l, &c, &d), MT_ERR_INVALID); /* down twice */
    c.time_ms = 550;
    c.kind = REPLAY_MOVE;
    assert_int_equal(recording_layer_append(&l, &c, &d), MT_ERR_INVALID); /* backwards */
    c.time_ms = 650;
    c.kind = REPLAY_CAPTURE;
    assert_int_equal(recording_layer_append(&l, &c, &d), MT_ERR_INVALID); /* not a layer kind */
    c.kind = REPLAY_DOWN;
    c.slot = INPUT_MAX_SLOTS;
    assert_int_equal(recording_layer_append(&l, &c, &d), MT_ERR_INVALID);
    /* Closing lifts the finger still down, at the end time. */
    assert_int_equal(recording_layer_close(&l, 700, &d), 0);
    assert_int_equal(l.count, 2);
    assert_int_equal(l.cmds[1].kind, REPLAY_UP);
    assert_int_equal(l.cmds[1].slot, 3);
    assert_true(l.cmds[1].time_ms == 700);
    assert_true(l.end_ms == 700 && l.start_ms == 500);
    assert_int_equal(l.down_mask, 0);
    recording_layer_free(&l);
    recording_layer_free(&l);
    recording_layer_free(NULL);
}

static void assert_same_recording(const recording_t *a, const recording_t *b)
{
    assert_int_equal(a->preamble_count, b->preamble_count);
    for (uint32_t i = 0; i < a->preamble_count; i++) {
        assert_int_equal(a->preamble[i].kind, b->preamble[i].kind);
        assert_int_equal(a->preamble[i].width, b->preamble[i].width);
        assert_ptr_equal(a->preamble[i].name, b->preamble[i].name);
        assert_int_equal(a->preamble[i].value_kind, b->preamble[i].value_kind);
    }
    assert_int_equal(a->layer_count, b->layer_count);
    for (uint32_t k = 0; k < a->layer_count; k++) {
        const recording_layer_t *la = &a->layers[k], *lb = &b->layers[k];
        assert_true(la->start_ms == lb->start_ms);
        assert_true(la->end_ms == lb->end_ms);
        assert_int_equal(la->count, lb->count);
        for (size_t i = 0; i < la->count; i++) {
            const replay_cmd_t *x = &la->cmds[i], *y = &lb->cmds[i];
            /* Bit-exact times and positions (the writer's shortest round-trip digits). */
            assert_memory_equal(&x->time_ms, &y->time_ms, sizeof x->time_ms);
            assert_int_equal(x->kind, y->kind);
            assert_memory_equal(&x->x, &y->x, sizeof x->x);
            assert_memory_equal(&x->y, &y->y, sizeof x->y);
            assert_ptr_equal(x->name, y->name);
            assert_int_equal(x->value_kind, y->value_kind);
            assert_true(x->value == y->value);
        }
    }
}

static void test_recording_text_round_trip(void **state)
{
    (void)state;
    recording_t r, back;
    two_layers(&r);
    /* Awkward values: a float with 9 digits, a long double time. */
    r.layers[0].cmds[1].x = 0.123456791f;
    r.layers[0].cmds[1].time_ms = 700.0000000000001;
    char *text;
    size_t len;
    mt_diag_t d = {{0}};
    assert_int_equal(recording_format(&r, &text, &len, &d), 0);
    assert_int_equal(strlen(text), len);
    assert_non_null(strstr(text, "morphtable-replay 1\n# morphtable recording: 2 layers, 0.60 s."));
    assert_non_null(strstr(text, "\n0 size 640 400\n0 ui animation on\n500 wait  # start\n500 wait  # L2\n"));
    assert_non_null(strstr(text, "# L1\n"));
    /* It is an ordinary replay script. */
    replay_script_t sc;
    assert_int_equal(replay_parse(text, len, &sc, &d), 0);
    replay_script_free(&sc);
    assert_int_equal(recording_parse(text, len, &back, &d), 0);
    /* The merge remapped L2's first finger to slot 1: that is what the file
     * holds, and what comes back. */
    r.layers[1].cmds[0].slot = r.layers[1].cmds[1].slot = 1;
    assert_same_recording(&r, &back);
    /* Writing what was read gives the same text. */
    char *again;
    size_t len2;
    assert_int_equal(recording_format(&back, &again, &len2, &d), 0);
    assert_int_equal(len, len2);
    assert_memory_equal(text, again, len);
    free(again);
    /* Through a file (atomic writer) too. */
    char path[4200];
    snprintf(path, sizeof path, "%s/rec.replay", mt_test_tmpdir());
    recording_free(&back);
    assert_int_equal(recording_write(path, &r, &d), 0);
    assert_int_equal(recording_read(path, &back, &d), 0);
    assert_same_recording(&r, &back);
    recording_free(&back);
    free(text);
    recording_free(&r);
}

static void test_recording_plain_script_is_one_layer(void **state)
{
    (void)state;
    const char *src = "morphtable-replay 1\n0 size 800 600\n0 ui animation on\n100 down 0 0.5 0.5\n"
                      "200 move 0 0.6 0.5\n250 capture x.png\n300 up 0\n300 ui pin on\n400 wait\n";
    recording_t r;
    mt_diag_t d = {{0}};
    assert_int_equal(recording_parse(src, strlen(src), &r, &d), 0);
    assert_int_equal(r.preamble_count, 2);
    assert_int_equal(r.layer_count, 1);
    assert_int_equal(r.layers[0].count, 4);
    assert_true(r.layers[0].start_ms == 100 && r.layers[0].end_ms == 300);
    char *text;
    size_t len;
    assert_int_equal(recording_format(&r, &text, &len, &d), 0);
    assert_non_null(strstr(text, "100 wait  # start\n100 wait  # L1\n100 down 0 0.5 0.5  # L1\n"));
    free(text);
    recording_free(&r);
}

static int parse_err(const char *src, mt_diag_t *d)
{
    recording_t r;
    memset(d, 0, sizeof *d);
    int err = recording_parse(src, strlen(src), &r, d);
    assert_int_equal(r.layer_count, 0); /* freed on failure */
    recording_free(&r);
    return err;
}

static void test_recording_bad_files_name_the_line(void **state)
{
    (void)state;
    mt_diag_t d;
    /* Truncated mid-line: the parser's own message, with the line. */
    assert_int_equal(parse_err("morphtable-replay 1\n0 ui reset\n500 wait # start\n516 down 0 0.5", &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "line 4:"));
    assert_non_null(strstr(d.msg, "'down' takes 3 arguments"));
    assert_int_equal(parse_err("", &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "line 1: expected 'morphtable-replay 1'"));
    assert_int_equal(parse_err("morphtable-replay 1\n0 ui reset\n500 wait # start\n600 up 0 # L1\n", &d),
                     MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "line 4: up on slot 0, which was never pressed"));
    /* A touch before the start line. */
    assert_int_equal(parse_err("morphtable-replay 1\n0 down 0 0.5 0.5\n0 up 0\n500 wait # start\n", &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "line 2: a touch before the '# start' line (4)"));
    /* A layer lifting a finger another layer pressed: valid as a script, not as layers. */
    assert_int_equal(parse_err("morphtable-replay 1\n500 wait # start\n600 down 0 0.5 0.5 # L1\n700 up 0 # L2\n", &d),
                     MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "line 4: layer 2:"));
    assert_non_null(strstr(d.msg, "slot 0"));
    /* A layer line before the start. */
    assert_int_equal(parse_err("morphtable-replay 1\n0 ui pin on # L1\n500 wait # start\n", &d), MT_ERR_FORMAT);
    assert_non_null(strstr(d.msg, "line 2:"));
    /* Too many layers. */
    char big[4096] = "morphtable-replay 1\n500 wait # start\n";
    for (int i = 1; i <= (int)RECORDING_MAX_LAYERS + 1; i++) {
        char line[64];
        snprintf(line, sizeof line, "%d ui pin on # L%d\n", 500 + i, i);
        strcat(big, line);
    }
    assert_int_equal(parse_err(big, &d), MT_ERR_LIMIT);
    assert_non_null(strstr(d.msg, "line 19: more than 16 layers"));
    /* A missing file names the path. */
    recording_t r;
    assert_int_equal(recording_read("/nonexistent/x.replay", &r, &d), MT_ERR_NOENT);
    assert_non_null(strstr(d.msg, "/nonexistent/x.replay"));
}

static void test_recording_layer_numbers_are_compacted(void **state)
{
    (void)state;
    const char *src = "morphtable-replay 1\n0 ui reset\n500 wait # start\n500 wait # L3\n600 down 2 0.5 0.5 # L3\n"
                      "600 ui pin on # L7\n700 up 2 # L3\n800 wait # L3\n900 wait # L7\n";
    recording_t r;
    mt_diag_t d = {{0}};
    assert_int_equal(recording_parse(src, strlen(src), &r, &d), 0);
    assert_int_equal(r.layer_count, 2);
    assert_int_equal(r.layers[0].count, 2);
    assert_true(r.layers[0].start_ms == 500 && r.layers[0].end_ms == 800);
    assert_int_equal(r.layers[1].count, 1);
    assert_true(r.layers[1].start_ms == 600 && r.layers[1].end_ms == 900);
    recording_free(&r);
}

/* Every prefix of a recording, and byte mutations of it, either read or fail
 * with a message naming a line; nothing crashes (run under ASan in CI). */
static void test_recording_truncations_and_mutations(void **state)
{
    (void)state;
    recording_t r;
    two_layers(&r);
    char *text;
    size_t len;
    mt_diag_t d = {{0}};
    assert_int_equal(recording_format(&r, &text, &len, &d), 0);
    recording_free(&r);
    for (size_t n = 0; n <= len; n++) {
        recording_t back;
        memset(&d, 0, sizeof d);
        int err = recording_parse(text, n, &back, &d);
        if (err)
            assert_non_null(strstr(d.msg, "line "));
        recording_free(&back);
    }
    uint32_t seed = 12345;
    char *buf = malloc(len);
    static const char pool[] = " \t\n#L0123456789.-eupdownmovewaitui";
    for (int iter = 0; iter < 3000; iter++) {
        memcpy(buf, text, len);
        for (int k = 0; k < 3; k++) {
            seed = seed * 1664525u + 1013904223u;
            size_t at = (seed >> 8) % len;
            seed = seed * 1664525u + 1013904223u;
            buf[at] = pool[(seed >> 8) % (sizeof pool - 1)];
        }
        recording_t back;
        memset(&d, 0, sizeof d);
        int err = recording_parse(buf, len, &back, &d);
        if (err) {
            assert_non_null(strstr(d.msg, "line "));
        } else {
            /* What was read can be written again. */
            char *again;
            size_t n2;
            assert_int_equal(recording_format(&back, &again, &n2, &d), 0);
            free(again);
        }
        recording_free(&back);
    }
    free(buf);
    free(text);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recording_merge_orders_by_time_newest_layer_first),
        cmocka_unit_test(test_recording_merge_remaps_colliding_slots),
        cmocka_unit_test(test_recording_layer_remove),
        cmocka_unit_test(test_recording_layer_rules_and_close),
        cmocka_unit_test(test_recording_text_round_trip),
        cmocka_unit_test(test_recording_plain_script_is_one_layer),
        cmocka_unit_test(test_recording_bad_files_name_the_line),
        cmocka_unit_test(test_recording_layer_numbers_are_compacted),
        cmocka_unit_test(test_recording_truncations_and_mutations),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
