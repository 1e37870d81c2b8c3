/* Shared cmocka test helpers: paths into ../shared, temp dirs, skipping when data is absent. */
#ifndef MT_TESTS_HELPERS_H
#define MT_TESTS_HELPERS_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

/* Tests run with the project root as working directory (tests/meson.build),
 * so shared data is at "../shared/...". Returns true when `rel` (a path under
 * ../shared) exists; otherwise prints a clear message. Use through
 * MT_REQUIRE_SHARED, which skips the current test. */
int mt_test_have_shared(const char *rel);
#define MT_REQUIRE_SHARED(rel)                                                                  \
    do {                                                                                       \
        if (!mt_test_have_shared(rel)) {                                                       \
            skip();                                                                            \
        }                                                                                      \
    } while (0)

/* "../shared/" + rel in a static buffer (not thread-safe; tests are single-threaded). */
const char *mt_test_shared(const char *rel);

/* Creates a fresh temporary directory for the test (mkdtemp under $TMPDIR or /tmp)
 * and returns its path (static buffer). */
const char *mt_test_tmpdir(void);

/* Fixture folders for the file-system tests: a fresh folder under /tmp with
 * a short name (a UNIX socket path holds at most 107 bytes), "dir/name" in one
 * of four rotating static buffers, a text file written whole (the test fails
 * on error), a bound UNIX socket at `path` (the stand-in for a device node: no
 * mknod needed; returns its fd), and rm -rf (0 on success). */
const char *mt_test_short_tmpdir(void);
const char *mt_test_join(const char *dir, const char *name);
void mt_test_write_text(const char *path, const char *text);
int mt_test_bind_socket(const char *path);
int mt_test_remove_tree(const char *dir);

/* Reads a whole file; returns malloc'd bytes (NUL-terminated) and sets *len; NULL on failure. */
char *mt_test_read_file(const char *path, size_t *len);

/* `morphtable ARGS` (MORPHTABLE_BIN) run through the shell in a fresh temp
 * dir (its working folder), stdout and stderr captured into out.txt and
 * err.txt there and read back. status: the exit status, -1 for a signal. */
typedef struct mt_test_run {
    int status;
    char *out, *err;
    size_t out_len, err_len;
    char dir[4096];
    int keep_dir; /* mt_test_run_in: the caller's folder */
} mt_test_run_t;

/* Where scripts/install-test-tools.sh puts the optional tools (the glTF
 * validator): $MORPHTABLE_TEST_TOOLS, else $XDG_CACHE_HOME/morphtable-test-tools,
 * else ~/.cache/morphtable-test-tools (static buffer). */
const char *mt_test_tools_dir(void);

const char *mt_test_bin(void);
mt_test_run_t mt_test_run(const char *args);
/* The same in an existing folder `dir` (fixtures already there; it is not
 * removed by mt_test_run_free), killed after `timeout_s` seconds (status 124:
 * a hang is a failure, not a stuck test run). */
mt_test_run_t mt_test_run_in(const char *dir, unsigned timeout_s, const char *args);
/* Frees the captures and removes the dir (mt_test_run only). */
void mt_test_run_free(mt_test_run_t *r);
int mt_test_count_lines(const char *s);

/* (nx+1)×(ny+1) grid on z = 0 with spacing (sx, sy), shifted by ox along x,
 * every quad split by its (i,j)-(i+1,j+1) diagonal. Vertex (i,j) is written
 * at pos[3 * (j*(nx+1) + i)] and named base + j*(nx+1) + i in the faces
 * (pos and faces point at where this grid starts). Returns the face count,
 * 2·nx·ny. */
uint32_t mt_test_grid(uint32_t nx, uint32_t ny, float sx, float sy, float ox, float *pos,
                      uint32_t *faces, uint32_t base);

/* A report's JSON (`--report`, app_options_t.report_path), read by searching:
 * the text just after `"key":` (fails the test when the key is missing), and
 * n numbers of the array that starts at p. */
const char *mt_test_json_key(const char *json, const char *key);
void mt_test_json_floats(const char *p, float *out, int n);

/* FNV-1a of `n` bytes, continuing from `h` (start with MT_TEST_HASH_SEED):
 * a frame's positions and matrix compared bit for bit across runs. */
#define MT_TEST_HASH_SEED 1469598103934665603ull
uint64_t mt_test_hash(const void *p, size_t n, uint64_t h);


/* A dumbbell: the surface of revolution about y of two unit spheres centred at
 * y = ±1.3, joined by a neck of radius 0.3 that meets each sphere in a
 * concave crease at |y| = MT_TEST_DUMBBELL_Y0 = 1.3 − sqrt(1 − 0.3²); rings ×
 * segments vertices between the poles plus the two poles, outward faces (flip:
 * inward), moved by dx along x, appended to *m (which may be empty). */
#define MT_TEST_DUMBBELL_Y0 (1.3 - 0.953939201416946)
struct mesh;
void mt_test_dumbbell(uint32_t rings, uint32_t segments, double dx, int flip, struct mesh *m);

#endif
