/* The output rule (src/core/atomic_file.h): regular files and new paths replaced atomically, links followed, folders/FIFOs/sockets refused. */
#include "helpers.h"

#include "core/atomic_file.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static char dir[1024];

static const char *at(const char *name) { return mt_test_join(dir, name); }

static void put(const char *path, const char *text) { mt_test_write_text(path, text); }

static char *get(const char *path)
{
    size_t len;
    return mt_test_read_file(path, &len);
}

/* Writes `text` through the atomic file; returns its status. */
static int write_atomic(const char *path, const char *text, mt_diag_t *d)
{
    atomic_file_t af;
    int err = atomic_file_open(&af, path, d);
    if (err)
        return err;
    fputs(text, af.f);
    return atomic_file_commit(&af, d);
}

/* Entries in `dir` other than . and .. (no stray temporary file may stay). */
static int entries(void)
{
    DIR *dp = opendir(dir);
    assert_non_null(dp);
    int n = 0;
    for (struct dirent *e; (e = readdir(dp));)
        n += strcmp(e->d_name, ".") && strcmp(e->d_name, "..");
    closedir(dp);
    return n;
}

static int mode_of(const char *path)
{
    struct stat st;
    assert_int_equal(lstat(path, &st), 0);
    return (int)(st.st_mode & S_IFMT);
}

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "%s", mt_test_short_tmpdir());
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    return mt_test_remove_tree(dir);
}

static void test_atomic_file_replaces_regular_file_keeping_its_mode(void **state)
{
    (void)state;
    mt_diag_t d = {{0}};
    put(at("a.json"), "old");
    assert_int_equal(chmod(at("a.json"), 0640), 0);
    assert_int_equal(mt_output_check(at("a.json"), &d), 0);
    assert_int_equal(write_atomic(at("a.json"), "new", &d), 0);
    char *t = get(at("a.json"));
    assert_string_equal(t, "new");
    free(t);
    struct stat st;
    assert_int_equal(stat(at("a.json"), &st), 0);
    assert_int_equal(st.st_mode & 0777, 0640);
    /* A new path in an existing folder. */
    assert_int_equal(write_atomic(at("b.json"), "b", &d), 0);
    assert_int_equal(entries(), 2);
}

static void test_atomic_file_follows_a_link_and_keeps_it(void **state)
{
    (void)state;
    mt_diag_t d = {{0}};
    put(at("target.json"), "old");
    assert_int_equal(symlink("target.json", at("link.json")), 0);
    char resolved[4096];
    assert_int_equal(mt_output_resolve(at("link.json"), resolved, sizeof resolved, &d), 0);
    assert_non_null(strstr(resolved, "/target.json"));
    assert_int_equal(write_atomic(at("link.json"), "new", &d), 0);
    /* The link is still a link, and its target holds the new text. */
    assert_int_equal(mode_of(at("link.json")), S_IFLNK);
    char *t = get(at("target.json"));
    assert_string_equal(t, "new");
    free(t);
    /* A chain of two links. */
    assert_int_equal(symlink("link.json", at("link2.json")), 0);
    assert_int_equal(write_atomic(at("link2.json"), "newer", &d), 0);
    assert_int_equal(mode_of(at("link2.json")), S_IFLNK);
    t = get(at("target.json"));
    assert_string_equal(t, "newer");
    free(t);
    assert_int_equal(entries(), 3);
}

static void test_atomic_file_follows_a_link_to_a_new_file(void **state)
{
    (void)state;
    mt_diag_t d = {{0}};
    assert_int_equal(mkdir(at("sub"), 0755), 0);
    assert_int_equal(symlink("sub/later.json", at("dangling.json")), 0);
    assert_int_equal(write_atomic(at("dangling.json"), "made", &d), 0);
    assert_int_equal(mode_of(at("dangling.json")), S_IFLNK);
    char *t = get(at("sub/later.json"));
    assert_non_null(t);
    assert_string_equal(t, "made");
    free(t);
    /* A link into a folder that does not exist is refused up front. */
    assert_int_equal(symlink("nowhere/x.json", at("bad.json")), 0);
    assert_int_equal(mt_output_check(at("bad.json"), &d), MT_ERR_NOENT);
    assert_non_null(strstr(d.msg, "does not exist"));
}

static void test_atomic_file_refuses_a_fifo_and_leaves_it(void **state)
{
    (void)state;
    mt_diag_t d = {{0}};
    assert_int_equal(mkfifo(at("pipe"), 0600), 0);
    assert_int_equal(mt_output_check(at("pipe"), &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "FIFO"));
    assert_non_null(strstr(d.msg, at("pipe")));
    atomic_file_t af;
    assert_int_equal(atomic_file_open(&af, at("pipe"), &d), MT_ERR_INVALID);
    assert_int_equal(mode_of(at("pipe")), S_IFIFO);
    assert_int_equal(entries(), 1); /* no temporary file */
    /* Through a link: the message names where the link leads. */
    assert_int_equal(symlink("pipe", at("to-pipe")), 0);
    assert_int_equal(mt_output_check(at("to-pipe"), &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "symbolic link leads to"));
    assert_non_null(strstr(d.msg, "FIFO"));
    assert_int_equal(mode_of(at("to-pipe")), S_IFLNK);
}

static void test_atomic_file_refuses_a_socket_and_a_folder(void **state)
{
    (void)state;
    mt_diag_t d = {{0}};
    int s = mt_test_bind_socket(at("sock")); /* the stand-in for a device node */
    assert_int_equal(write_atomic(at("sock"), "x", &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "socket"));
    assert_int_equal(mode_of(at("sock")), S_IFSOCK);
    close(s);
    assert_int_equal(mkdir(at("folder"), 0755), 0);
    assert_int_equal(write_atomic(at("folder"), "x", &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "folder"));
    assert_int_equal(mode_of(at("folder")), S_IFDIR);
    /* The empty path and a missing folder. */
    assert_int_equal(mt_output_check("", &d), MT_ERR_INVALID);
    assert_string_equal(d.msg, "empty output path");
    assert_int_equal(mt_output_check(at("no/such/x.json"), &d), MT_ERR_NOENT);
    assert_int_equal(entries(), 2);
}

static void test_atomic_file_refuses_what_took_the_name_meanwhile(void **state)
{
    (void)state;
    mt_diag_t d = {{0}};
    atomic_file_t af;
    assert_int_equal(atomic_file_open(&af, at("late"), &d), 0);
    fputs("x", af.f);
    /* A FIFO appears under the final name while the file is written. */
    assert_int_equal(mkfifo(at("late"), 0600), 0);
    assert_int_equal(atomic_file_commit(&af, &d), MT_ERR_INVALID);
    assert_int_equal(mode_of(at("late")), S_IFIFO);
    assert_int_equal(entries(), 1);
}

static void test_atomic_file_outputs_of_one_command(void **state)
{
    (void)state;
    mt_diag_t d = {{0}};
    put(at("a.json"), "a");
    assert_int_equal(symlink("a.json", at("also-a.json")), 0);
    /* NULL entries are options not given. */
    assert_int_equal(mt_outputs_check((const char *[]){at("a.json"), NULL, at("b.obj")}, 3, &d), 0);
    /* The second output is checked before anything is written. */
    assert_int_equal(mt_outputs_check((const char *[]){at("ok.obj"), at("missing/x.json")}, 2, &d), MT_ERR_NOENT);
    assert_non_null(strstr(d.msg, "missing/x.json"));
    /* Two names of one file (through a link, and a new file named twice). */
    assert_int_equal(mt_outputs_check((const char *[]){at("a.json"), at("also-a.json")}, 2, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "name the same file"));
    assert_int_equal(mt_outputs_check((const char *[]){at("n.json"), at("./n.json")}, 2, &d), MT_ERR_INVALID);
    assert_int_equal(entries(), 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_atomic_file_replaces_regular_file_keeping_its_mode, setup, teardown),
        cmocka_unit_test_setup_teardown(test_atomic_file_follows_a_link_and_keeps_it, setup, teardown),
        cmocka_unit_test_setup_teardown(test_atomic_file_follows_a_link_to_a_new_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_atomic_file_refuses_a_fifo_and_leaves_it, setup, teardown),
        cmocka_unit_test_setup_teardown(test_atomic_file_refuses_a_socket_and_a_folder, setup, teardown),
        cmocka_unit_test_setup_teardown(test_atomic_file_refuses_what_took_the_name_meanwhile, setup, teardown),
        cmocka_unit_test_setup_teardown(test_atomic_file_outputs_of_one_command, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
