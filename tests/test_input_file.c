/* The input rules (src/core/input_file.h): regular files only, a size cap, no hanging on a FIFO, containment by realpath. */
#include "helpers.h"

#include "core/input_file.h"

#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static char dir[1024];

static const char *at(const char *name) { return mt_test_join(dir, name); }

static void put(const char *path, const char *text) { mt_test_write_text(path, text); }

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

static void test_input_file_reads_a_regular_file(void **state)
{
    (void)state;
    mt_diag_t d = {{0}};
    put(at("a.txt"), "hello");
    char *data;
    size_t len;
    assert_int_equal(mt_input_read(at("a.txt"), 100, &data, &len, &d), 0);
    assert_int_equal(len, 5);
    assert_string_equal(data, "hello"); /* NUL-terminated */
    free(data);
    /* Through a link too; an empty file is not an error here. */
    assert_int_equal(symlink("a.txt", at("link.txt")), 0);
    assert_int_equal(mt_input_read(at("link.txt"), 100, &data, &len, &d), 0);
    free(data);
    put(at("empty"), "");
    assert_int_equal(mt_input_read(at("empty"), 100, &data, &len, &d), 0);
    assert_int_equal(len, 0);
    free(data);
}

/* A FIFO without a writer must be refused at once: a blocking open would hang
 * here (and the test would time out). */
static void test_input_file_refuses_a_fifo_without_waiting(void **state)
{
    (void)state;
    mt_diag_t d = {{0}};
    assert_int_equal(mkfifo(at("pipe"), 0600), 0);
    int fd;
    uint64_t size;
    assert_int_equal(mt_input_open(at("pipe"), 100, &fd, &size, &d), MT_ERR_INVALID);
    assert_string_equal(d.msg, "is a FIFO (named pipe), not a regular file");
    assert_int_equal(fd, -1);
}

static void test_input_file_refuses_sockets_folders_devices_and_big_files(void **state)
{
    (void)state;
    mt_diag_t d = {{0}};
    int fd;
    uint64_t size;
    /* A bound socket cannot be opened at all: refused, not hung. */
    int s = mt_test_bind_socket(at("sock"));
    assert_int_not_equal(mt_input_open(at("sock"), 100, &fd, &size, &d), 0);
    close(s);
    assert_int_equal(mt_input_open(dir, 100, &fd, &size, &d), MT_ERR_INVALID);
    assert_string_equal(d.msg, "is a folder, not a regular file");
    /* /dev/zero: endless bytes, refused before any is read. */
    assert_int_equal(mt_input_open("/dev/zero", 100, &fd, &size, &d), MT_ERR_INVALID);
    assert_string_equal(d.msg, "is a character device, not a regular file");
    put(at("big"), "0123456789");
    assert_int_equal(mt_input_open(at("big"), 9, &fd, &size, &d), MT_ERR_LIMIT);
    assert_string_equal(d.msg, "file is 10 bytes, more than the 9 byte limit");
    assert_int_equal(mt_input_open(at("missing"), 9, &fd, &size, &d), MT_ERR_NOENT);
    assert_string_equal(d.msg, "cannot open: No such file or directory");
    assert_int_equal(mt_input_open(at("big"), 10, &fd, &size, &d), 0);
    assert_int_equal(size, 10);
    /* Blocking again: it is a regular file. */
    assert_int_equal(fcntl(fd, F_GETFL) & O_NONBLOCK, 0);
    close(fd);
}

static void test_input_file_containment_by_realpath(void **state)
{
    (void)state;
    mt_diag_t d = {{0}};
    char outside[1024];
    snprintf(outside, sizeof outside, "%s", mt_test_short_tmpdir());
    assert_int_equal(mkdir(at("base"), 0755), 0);
    assert_int_equal(mkdir(at("base/sub"), 0755), 0);
    put(at("base/sub/a.bin"), "a");
    assert_int_equal(symlink(outside, at("base/link")), 0);      /* a subfolder leading out */
    assert_int_equal(symlink("sub", at("base/inner")), 0);       /* one staying in */
    assert_int_equal(mt_path_within(at("base"), at("base/sub/a.bin"), false, &d), 0);
    assert_int_equal(mt_path_within(at("base"), at("base/inner/a.bin"), false, &d), 0);
    assert_int_equal(mt_path_within(at("base"), at("base/sub/../sub/a.bin"), false, &d), 0);
    /* A new file: its folder must exist and lie inside. */
    assert_int_equal(mt_path_within(at("base"), at("base/sub/new.png"), true, &d), 0);
    assert_int_equal(mt_path_within(at("base"), at("base/link/x.png"), true, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "outside the folder"));
    assert_int_equal(mt_path_within(at("base"), at("base/sub/../../x.png"), true, &d), MT_ERR_INVALID);
    assert_int_equal(mt_path_within(at("base"), at("base/nosuch/x.png"), true, &d), MT_ERR_NOENT);
    assert_non_null(strstr(d.msg, "does not exist"));
    /* A file that is itself a link leading out. */
    char target[1100];
    snprintf(target, sizeof target, "%s/t.png", outside);
    assert_int_equal(symlink(target, at("base/sub/out.png")), 0);
    assert_int_equal(mt_path_within(at("base"), at("base/sub/out.png"), true, &d), MT_ERR_INVALID);
    /* A sibling whose name starts with the folder's is not inside it. */
    assert_int_equal(mkdir(at("base2"), 0755), 0);
    assert_int_equal(mt_path_within(at("base"), at("base2/x.png"), true, &d), MT_ERR_INVALID);
    assert_int_equal(mt_test_remove_tree(outside), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_input_file_reads_a_regular_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_input_file_refuses_a_fifo_without_waiting, setup, teardown),
        cmocka_unit_test_setup_teardown(test_input_file_refuses_sockets_folders_devices_and_big_files, setup, teardown),
        cmocka_unit_test_setup_teardown(test_input_file_containment_by_realpath, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
