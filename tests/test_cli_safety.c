/* The command line against hostile input (issue 16): outputs that are not regular files, FIFOs where files are read, control bytes in names and values, escaping captures, recording rules, and the kiosk's check-then-start pairing. Each case goes through the built binary, so it can be run against an older build (MORPHTABLE_BIN). */
#include "helpers.h"

#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Generous for lavapipe on a busy machine; a hang shows as status 124. */
#define LIMIT_S 120

static char dir[1024];

static const char *at(const char *name) { return mt_test_join(dir, name); }

static void put(const char *name, const char *text) { mt_test_write_text(at(name), text); }

static bool exists(const char *name)
{
    struct stat st;
    return lstat(at(name), &st) == 0;
}

static unsigned kind(const char *name)
{
    struct stat st;
    assert_int_equal(lstat(at(name), &st), 0);
    return st.st_mode & S_IFMT;
}

/* No byte a terminal acts on: ESC, BEL, other C0 controls but '\n', DEL, C1 as UTF-8 or raw, invalid UTF-8 lead bytes. */
static void assert_terminal_safe(const char *s, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        unsigned char c = (unsigned char)s[i];
        if ((c < 0x20 && c != '\n') || c == 0x7f || c == 0xff || c == 0xfe)
            fail_msg("byte 0x%02x at %zu in: %.*s", c, i, (int)n, s);
        if (c == 0xc2 && i + 1 < n && (unsigned char)s[i + 1] < 0xa0)
            fail_msg("a C1 control at %zu", i);
    }
}

static mt_test_run_t run(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static mt_test_run_t run(const char *fmt, ...)
{
    char args[8192];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(args, sizeof args, fmt, ap);
    va_end(ap);
    return mt_test_run_in(dir, LIMIT_S, args);
}

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "%s", mt_test_short_tmpdir());
    char cmd[4400];
    snprintf(cmd, sizeof cmd, "cp '%s/assets/spot.obj' '%s/spot.obj'", getenv("MORPHTABLE_SOURCE_ROOT"), dir);
    assert_int_equal(system(cmd), 0);
    put("s.replay", "morphtable-replay 1\n0 size 160 100\n50 wait\n");
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return mt_test_remove_tree(dir);
}

/* Item 1: outputs that are not regular files are refused and left as they were; links are followed. */
static void test_cli_safety_outputs_never_replace_special_files(void **state)
{
    (void)state;
    assert_int_equal(mkfifo(at("pipe.json"), 0600), 0);
    int s = mt_test_bind_socket(at("sock.json")); /* the stand-in for a device node */
    put("real.json", "old");
    assert_int_equal(symlink("real.json", at("link.json")), 0);
    assert_int_equal(symlink("pipe.json", at("to-pipe.json")), 0);

    mt_test_run_t r = run("partition spot.obj --k 7 --json pipe.json");
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "pipe.json"));
    assert_int_equal(kind("pipe.json"), S_IFIFO);
    mt_test_run_free(&r);

    r = run("partition spot.obj --k 7 --json sock.json");
    assert_int_equal(r.status, 1);
    assert_int_equal(kind("sock.json"), S_IFSOCK);
    mt_test_run_free(&r);
    close(s);

    r = run("partition spot.obj --k 7 --json to-pipe.json");
    assert_int_equal(r.status, 1);
    assert_int_equal(kind("to-pipe.json"), S_IFLNK);
    assert_int_equal(kind("pipe.json"), S_IFIFO);
    mt_test_run_free(&r);

    /* A link: followed, its target replaced, the link kept. */
    r = run("partition spot.obj --k 7 --json link.json");
    assert_int_equal(r.status, 0);
    assert_int_equal(kind("link.json"), S_IFLNK);
    size_t len;
    char *j = mt_test_read_file(at("real.json"), &len);
    assert_non_null(j);
    assert_non_null(strstr(j, "\"results\""));
    free(j);
    mt_test_run_free(&r);

    /* All outputs of one command are checked before the first is written. */
    r = run("deform spot.obj --handle 10:0,0.05,0 --out ok.obj --json missing/x.json");
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, "missing/x.json"));
    assert_false(exists("ok.obj"));
    mt_test_run_free(&r);

    /* The report of a replay, before the replay runs. */
    r = run("--headless --replay s.replay --report pipe.json");
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, "pipe.json"));
    assert_int_equal(kind("pipe.json"), S_IFIFO);
    mt_test_run_free(&r);
}

/* Item 9 (part): `export --out DIR` and `--out ""` fail before the export runs:
 * the recording's capture line is never reached. */
static void test_cli_safety_export_checks_its_output_first(void **state)
{
    (void)state;
    assert_int_equal(mkdir(at("folder.glb"), 0755), 0);
    put("rec.replay", "morphtable-replay 1\n0 size 160 100\n500 wait  # start\n520 capture shot.png\n600 wait\n");
    mt_test_run_t r = run("export rec.replay --model spot.obj --out folder.glb");
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "folder.glb"));
    assert_false(exists("shot.png"));
    assert_false(exists("folder.glb/shot.png"));
    mt_test_run_free(&r);
    r = run("export rec.replay --model spot.obj --out ''");
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, "empty output path"));
    assert_false(exists("shot.png"));
    mt_test_run_free(&r);
}

/* Item 2: --kiosk --check (the service's ExecStartPre) never hangs on a FIFO. */
static void test_cli_safety_kiosk_check_never_hangs_on_a_fifo(void **state)
{
    (void)state;
    assert_int_equal(mkfifo(at("pipe.ini"), 0600), 0);
    assert_int_equal(mkfifo(at("pipe.obj"), 0600), 0);
    assert_int_equal(mkfifo(at("pipe.replay"), 0600), 0);
    put("playlist.ini", "[kiosk]\nplaylist = spot.obj, pipe.obj\n");
    put("attract.ini", "[kiosk]\nattract = pipe.replay\n");
    const char *configs[] = {"pipe.ini", "playlist.ini", "attract.ini"};
    for (int i = 0; i < 3; i++) {
        char args[256];
        snprintf(args, sizeof args, "--kiosk --config %s --check", configs[i]);
        mt_test_run_t r = mt_test_run_in(dir, 20, args);
        if (r.status != 1)
            fail_msg("%s: status %d (124: it hung), stderr: %s", configs[i], r.status, r.err);
        assert_int_equal(mt_test_count_lines(r.err), 1);
        assert_non_null(strstr(r.err, "FIFO"));
        mt_test_run_free(&r);
    }
}

/* Item 3: a config that --check passes is one the kiosk starts with, and one it fails is one the kiosk would not
 * start with (a playlist of /dev/zero or of a broken model is refused by the check, not by a restart loop). */
static void test_cli_safety_kiosk_check_passes_only_what_starts(void **state)
{
    (void)state;
    put("garbage.obj", "this is not a mesh\n");
    put("good.ini", "[kiosk]\nplaylist = spot.obj\n");
    put("zero.ini", "[kiosk]\nplaylist = /dev/zero\n");
    put("broken.ini", "[kiosk]\nplaylist = garbage.obj\n");
    struct {
        const char *config;
        bool passes;
    } cases[] = {{"good.ini", true}, {"zero.ini", false}, {"broken.ini", false}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char args[256];
        snprintf(args, sizeof args, "--kiosk --config %s --check", cases[i].config);
        mt_test_run_t check = run("%s", args);
        snprintf(args, sizeof args, "--kiosk --config %s --headless --replay s.replay", cases[i].config);
        mt_test_run_t start = run("%s", args);
        if ((check.status == 0) != cases[i].passes)
            fail_msg("%s: --check status %d: %s", cases[i].config, check.status, check.err);
        if ((check.status == 0) != (start.status == 0))
            fail_msg("%s: --check says %d, the kiosk starts with %d: %s", cases[i].config, check.status,
                     start.status, start.err);
        if (!cases[i].passes)
            assert_int_equal(mt_test_count_lines(check.err), 1);
        mt_test_run_free(&check);
        mt_test_run_free(&start);
    }
}

/* Item 4: names and values with ESC, BEL and invalid UTF-8 reach stderr and stdout escaped. */
static void test_cli_safety_messages_never_carry_control_bytes(void **state)
{
    (void)state;
    /* A missing file whose name retitles the terminal. */
    mt_test_run_t r = run("info \"$(printf 'a\\033]0;pwned\\007.obj')\"");
    assert_int_equal(r.status, 1);
    assert_terminal_safe(r.err, r.err_len);
    assert_non_null(strstr(r.err, "a\\x1B]0;pwned\\x07.obj"));
    mt_test_run_free(&r);
    /* An existing one: `info` prints its name. */
    size_t len;
    char *spot = mt_test_read_file(at("spot.obj"), &len);
    assert_non_null(spot);
    put("b\x1b[2J\xff.obj", spot);
    free(spot);
    r = run("info b*.obj");
    assert_int_equal(r.status, 0);
    assert_terminal_safe(r.out, r.out_len);
    assert_non_null(strstr(r.out, "b\\x1B[2J\\xFF.obj"));
    mt_test_run_free(&r);
    /* A bad replay time with invalid UTF-8 and ESC. */
    put("bad.replay", "morphtable-replay 1\n\xff\xfe\xc3 wait\n");
    r = run("--headless --replay bad.replay");
    assert_int_equal(r.status, 1);
    assert_terminal_safe(r.err, r.err_len);
    assert_non_null(strstr(r.err, "\\xFF\\xFE\\xC3"));
    mt_test_run_free(&r);
    /* A kiosk solver value. */
    put("solver.ini", "[kiosk]\nsolver = ar\xff\xc2\x9b" "31map\n");
    r = run("--kiosk --config solver.ini --check");
    assert_int_equal(r.status, 1);
    assert_terminal_safe(r.err, r.err_len);
    assert_non_null(strstr(r.err, "ar\\xFF\\xC2\\x9B31map"));
    mt_test_run_free(&r);
    /* glTF: a URI with %1B and %07, a data: URI with raw ESC, tinygltf's own parse error quoting the bytes. */
    const char *tail = "\",\"byteLength\":36}],\"bufferViews\":[{\"buffer\":0,\"byteLength\":36}],\"accessors\":[{"
                       "\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\",\"min\":[0,0,0],"
                       "\"max\":[1,1,0]}],\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0}}]}]}";
    char text[2048];
    snprintf(text, sizeof text, "{\"asset\":{\"version\":\"2.0\"},\"buffers\":[{\"uri\":\"%%1B]0;pwned%%07.bin%s",
             tail);
    put("uri.gltf", text);
    snprintf(text, sizeof text, "{\"asset\":{\"version\":\"2.0\"},\"buffers\":[{\"uri\":\"data:\\u001b[2J%s", tail);
    put("data.gltf", text);
    put("json.gltf", "{\"asset\":{\"version\":\"2.0\xff\xfe\"}}");
    const char *files[][2] = {{"uri.gltf", "\\x1B]0;pwned\\x07"}, {"data.gltf", "\\x1B[2J"}, {"json.gltf", "2.0\\xFF"}};
    for (int i = 0; i < 3; i++) {
        r = run("info %s", files[i][0]);
        assert_int_equal(r.status, 1);
        assert_int_equal(mt_test_count_lines(r.err), 1);
        assert_terminal_safe(r.err, r.err_len);
        if (!strstr(r.err, files[i][1]))
            fail_msg("%s: %s", files[i][0], r.err);
        mt_test_run_free(&r);
    }
}

/* Item 5: a capture cannot leave the capture folder through a symlinked subfolder, and creates no folder. */
static void test_cli_safety_captures_stay_in_their_folder(void **state)
{
    (void)state;
    assert_int_equal(mkdir(at("shots"), 0755), 0);
    assert_int_equal(mkdir(at("shots/sub"), 0755), 0);
    assert_int_equal(mkdir(at("outside"), 0755), 0);
    assert_int_equal(symlink("../outside", at("shots/link")), 0);
    put("out.replay", "morphtable-replay 1\n0 size 160 100\n20 capture link/x.png\n40 wait\n");
    mt_test_run_t r = run("--headless --replay out.replay --capture shots");
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    assert_non_null(strstr(r.err, "out.replay: line 3"));
    assert_false(exists("outside/x.png"));
    mt_test_run_free(&r);
    put("new.replay", "morphtable-replay 1\n0 size 160 100\n20 capture nosuch/x.png\n40 wait\n");
    r = run("--headless --replay new.replay --capture shots");
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, "does not exist"));
    assert_false(exists("shots/nosuch"));
    mt_test_run_free(&r);
    /* A folder that is there: written. */
    put("ok.replay", "morphtable-replay 1\n0 size 160 100\n20 capture sub/x.png\n40 wait\n");
    r = run("--headless --replay ok.replay --capture shots");
    assert_int_equal(r.status, 0);
    assert_int_equal(kind("shots/sub/x.png"), S_IFREG);
    mt_test_run_free(&r);
}

/* Item 6: a thousand moves in one frame and then the up: the finger is lifted
 * (it used to stay down: the up was dropped with the moves past 256). */
static void test_cli_safety_lifted_finger_is_released_after_a_burst(void **state)
{
    (void)state;
    /* At 320x240 Spot is framed above the bar, around (0.52, 0.27). */
    static char text[65536];
    size_t k = (size_t)snprintf(text, sizeof text,
                                "morphtable-replay 1\n0 size 320 240\n0 ui animation on\n500 down 0 0.52 0.27\n");
    char held[sizeof text];
    memcpy(held, text, k + 1);
    for (int i = 0; i < 1000; i++)
        k += (size_t)snprintf(text + k, sizeof text - k, "600 move 0 %.4f 0.25\n", 0.52 + 0.00002 * i);
    snprintf(text + k, sizeof text - k, "600 up 0\n650 wait\n");
    put("burst.replay", text);
    /* The same finger without the burst: it does grab the model (so the test sees a handle go). */
    snprintf(held + strlen(held), sizeof held - strlen(held), "650 wait\n");
    put("held.replay", held);
    mt_test_run_t r = run("--headless --replay held.replay --report held.json");
    assert_int_equal(r.status, 0);
    size_t len;
    char *j = mt_test_read_file(at("held.json"), &len);
    assert_non_null(j);
    assert_non_null(strstr(j, "\"handles\":[{\"slot\":0,"));
    free(j);
    mt_test_run_free(&r);
    r = run("--headless --replay burst.replay --report burst.json");
    assert_int_equal(r.status, 0);
    assert_null(strstr(r.err, "dropped"));
    j = mt_test_read_file(at("burst.json"), &len);
    assert_non_null(j);
    assert_non_null(strstr(j, "\"handles\":[]"));          /* no finger stays down */
    assert_non_null(strstr(j, "\"easing_handles\":1"));     /* the released handle eases back */
    free(j);
    mt_test_run_free(&r);
}

/* Item 7: a displacement too large for the volume computation gets a message,
 * not an empty line (the thesis' solver: its hard constraint puts the handle
 * at 1e30, whose volume overflows; at 1e20 a handle disc of one face still
 * gives a finite, if absurd, volume). The default's force-limited pull keeps the shape finite instead:
 * the part leans towards the finger and the volume is kept. */
static void test_cli_safety_huge_displacement_says_why(void **state)
{
    (void)state;
    mt_test_run_t d = run("deform spot.obj --handle 10:1e20,0,0 --volume --out huge.obj");
    assert_int_equal(d.status, 0);
    assert_non_null(strstr(d.out, "corrected"));
    size_t len = 0;
    char *obj = mt_test_read_file(at("huge.obj"), &len);
    assert_non_null(obj);
    assert_null(strstr(obj, "nan"));
    assert_null(strstr(obj, "inf"));
    free(obj);
    mt_test_run_free(&d);
    mt_test_run_t r = run("deform spot.obj --handle 10:1e30,0,0 --volume --solver laplacian");
    assert_int_equal(r.status, 1);
    assert_int_equal(mt_test_count_lines(r.err), 1);
    const char *after = strstr(r.err, "spot.obj: ");
    assert_non_null(after);
    assert_true(strlen(after + 10) > 20); /* a sentence, not "" */
    assert_non_null(strstr(r.err, "not finite"));
    mt_test_run_free(&r);
}

/* Item 8: export and --kiosk --check read recordings by the recording rules. */
static void test_cli_safety_recording_rules_for_export_and_attract(void **state)
{
    (void)state;
    static const struct {
        const char *body, *says;
    } bad[] = {
        {"0 down 0 0.5 0.5\n500 wait  # start\n600 up 0\n", "a touch before the '# start' line"},
        {"0 ui animation on  # L1\n500 wait  # start\n", "a layer line (# L1) before"},
        {"500 wait  # start\n600 down 0 0.5 0.5  # L0\n700 up 0  # L0\n", "bad layer tag '# L0'"},
        {"500 wait  # start\n600 down 0 0.5 0.5  # L4294967297\n700 up 0  # L4294967297\n", "bad layer tag"},
        {"500 wait  # start\n600 down 0 0.5 0.5  # Lx\n700 up 0  # Lx\n", "bad layer tag '# Lx'"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char text[512];
        snprintf(text, sizeof text, "morphtable-replay 1\n%s", bad[i].body);
        put("rec.replay", text);
        mt_test_run_t r = run("export rec.replay --model spot.obj --out rec.glb");
        if (r.status != 1 || !strstr(r.err, bad[i].says))
            fail_msg("case %zu: status %d, stderr: %s", i, r.status, r.err);
        assert_non_null(strstr(r.err, "rec.replay: line "));
        assert_false(exists("rec.glb"));
        mt_test_run_free(&r);
        put("k.ini", "[kiosk]\nattract = rec.replay\n");
        r = run("--kiosk --config k.ini --check");
        if (r.status != 1 || !strstr(r.err, bad[i].says))
            fail_msg("attract case %zu: status %d, stderr: %s", i, r.status, r.err);
        mt_test_run_free(&r);
    }
}

/* Item 9: the smaller ones. */
static void test_cli_safety_numbers_names_and_sections(void **state)
{
    (void)state;
    put("hex.replay", "morphtable-replay 1\n0x10 wait\n");
    mt_test_run_t r = run("--headless --replay hex.replay");
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, "hex.replay: line 2: bad time '0x10'"));
    mt_test_run_free(&r);
    put("far.replay", "morphtable-replay 1\n1000000001 wait\n");
    r = run("--headless --replay far.replay");
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, "time 1000000001 ms out of range (0 to 1000000000 ms)"));
    mt_test_run_free(&r);
    const char *tolerances[] = {"--tolerance -1", "--tolerance=-1", "--tolerance 0x10"};
    for (int i = 0; i < 3; i++) {
        r = run("export s.replay --model spot.obj --out t.glb %s", tolerances[i]);
        assert_int_equal(r.status, 2);
        assert_non_null(strstr(r.err, "expected a finite number >= 0"));
        mt_test_run_free(&r);
    }
    put("parts.replay", "morphtable-replay 1\n0 size 160 100\n0 ui parts -5\n20 wait\n");
    r = run("--headless --replay parts.replay");
    assert_non_null(strstr(r.err, "parts.replay: line 3: ui parts"));
    mt_test_run_free(&r);
    put("two.ini", "[kiosk]\nidle_timeout = 60\n[kiosk]\nrotation = 90\n");
    r = run("--kiosk --config two.ini --check");
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, "two.ini:3: a second [kiosk] section (the first is on line 1)"));
    mt_test_run_free(&r);
}

/* Item 9 (last): a script that runs for a day says so at once (killed here after a few seconds). */
static void test_cli_safety_long_replay_says_how_long(void **state)
{
    (void)state;
    put("day.replay", "morphtable-replay 1\n0 size 64 64\n1000000000 wait\n");
    mt_test_run_t r = mt_test_run_in(dir, 10, "--headless --replay day.replay");
    assert_int_equal(r.status, 124); /* still running: killed by the limit */
    assert_non_null(strstr(r.err, "day.replay: the script runs to 1000000 s"));
    assert_non_null(strstr(r.err, "replay: frame 1 of"));
    mt_test_run_free(&r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_cli_safety_outputs_never_replace_special_files, setup, teardown),
        cmocka_unit_test_setup_teardown(test_cli_safety_export_checks_its_output_first, setup, teardown),
        cmocka_unit_test_setup_teardown(test_cli_safety_kiosk_check_never_hangs_on_a_fifo, setup, teardown),
        cmocka_unit_test_setup_teardown(test_cli_safety_kiosk_check_passes_only_what_starts, setup, teardown),
        cmocka_unit_test_setup_teardown(test_cli_safety_messages_never_carry_control_bytes, setup, teardown),
        cmocka_unit_test_setup_teardown(test_cli_safety_captures_stay_in_their_folder, setup, teardown),
        cmocka_unit_test_setup_teardown(test_cli_safety_lifted_finger_is_released_after_a_burst, setup, teardown),
        cmocka_unit_test_setup_teardown(test_cli_safety_huge_displacement_says_why, setup, teardown),
        cmocka_unit_test_setup_teardown(test_cli_safety_recording_rules_for_export_and_attract, setup, teardown),
        cmocka_unit_test_setup_teardown(test_cli_safety_numbers_names_and_sections, setup, teardown),
        cmocka_unit_test_setup_teardown(test_cli_safety_long_replay_says_how_long, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
