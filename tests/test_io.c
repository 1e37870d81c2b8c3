/* Unit tests for src/mesh/io*.c: OBJ/OFF/PLY/STL readers, format guess, load and save. */
#include "helpers.h"

#include "core/error.h"
#include "mesh/io.h"
#include "mesh/mesh.h"

#include <dirent.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

typedef int (*reader_fn)(const char *data, size_t len, mesh_t *out, mt_diag_t *d);

/* ---- helpers ------------------------------------------------------------- */

/* Runs `rd` on an exact-size heap copy of the bytes (no NUL after them), so
 * that AddressSanitizer flags any read past `len`. */
static int read_exact(reader_fn rd, const void *bytes, size_t len, mesh_t *m, mt_diag_t *d)
{
    char *copy = malloc(len ? len : 1);
    assert_non_null(copy);
    if (len)
        memcpy(copy, bytes, len);
    memset(d, 0, sizeof *d);
    int r = rd(copy, len, m, d);
    free(copy);
    return r;
}

/* Asserts that `s` parses into exactly these positions and triangles. */
static void expect_mesh(reader_fn rd, const void *bytes, size_t len, const float *pos, uint32_t nv,
                        const uint32_t *tri, uint32_t nt)
{
    mesh_t m;
    mt_diag_t d;
    int r = read_exact(rd, bytes, len, &m, &d);
    if (r != 0)
        fail_msg("unexpected failure %s: %s", mt_err_name(r), d.msg);
    assert_int_equal(m.vertex_count, nv);
    assert_int_equal(m.face_count, nt);
    assert_memory_equal(m.positions, pos, sizeof(float) * 3 * nv);
    assert_memory_equal(m.faces, tri, sizeof(uint32_t) * 3 * nt);
    assert_int_equal(mesh_validate(&m, NULL, 0), 0);
    mesh_free(&m);
}

static void expect_str(reader_fn rd, const char *s, const float *pos, uint32_t nv,
                       const uint32_t *tri, uint32_t nt)
{
    expect_mesh(rd, s, strlen(s), pos, nv, tri, nt);
}

/* Asserts failure with code `err` and a one-line message containing `part`;
 * *out must be left empty. */
static void expect_fail_bytes(reader_fn rd, const void *bytes, size_t len, int err,
                              const char *part)
{
    mesh_t m;
    mt_diag_t d;
    memset(&m, 0x5a, sizeof m);
    int r = read_exact(rd, bytes, len, &m, &d);
    if (r == 0)
        fail_msg("expected failure containing \"%s\", got a mesh of %u vertices", part,
                 m.vertex_count);
    if (strstr(d.msg, part) == NULL)
        fail_msg("message \"%s\" lacks \"%s\"", d.msg, part);
    if (err)
        assert_int_equal(r, err);
    assert_null(strchr(d.msg, '\n'));
    assert_int_equal(m.vertex_count, 0);
    assert_int_equal(m.face_count, 0);
    assert_null(m.positions);
    assert_null(m.faces);
}

static void expect_fail(reader_fn rd, const char *s, int err, const char *part)
{
    expect_fail_bytes(rd, s, strlen(s), err, part);
}

/* Growable byte buffer for building binary files in the tests. */
typedef struct bytes {
    unsigned char *p;
    size_t n, cap;
} bytes_t;

static void put(bytes_t *b, const void *src, size_t n)
{
    if (b->n + n > b->cap) {
        b->cap = (b->n + n) * 2 + 64;
        b->p = realloc(b->p, b->cap);
        assert_non_null(b->p);
    }
    memcpy(b->p + b->n, src, n);
    b->n += n;
}

static void put_str(bytes_t *b, const char *s)
{
    put(b, s, strlen(s));
}

/* Appends `n` bytes of `v` in little (be=false) or big endian order. */
static void put_uint(bytes_t *b, uint64_t v, int n, bool be)
{
    unsigned char tmp[8];
    for (int i = 0; i < n; i++)
        tmp[be ? n - 1 - i : i] = (unsigned char)(v >> (8 * i));
    put(b, tmp, (size_t)n);
}

static void put_f32(bytes_t *b, float f, bool be)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    put_uint(b, u, 4, be);
}

static void put_f64(bytes_t *b, double x, bool be)
{
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    put_uint(b, u, 8, be);
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---- OBJ ----------------------------------------------------------------- */

static const float tri_pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
static const uint32_t tri_face[] = {0, 1, 2};

static void test_io_obj_triangle(void **state)
{
    (void)state;
    expect_str(mesh_read_obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", tri_pos, 3, tri_face, 1);
    /* No final line break, tabs, extra blanks. */
    expect_str(mesh_read_obj, "v\t0 0 0\n  v 1   0 0\nv 0 1 0\n\tf 1 2 3", tri_pos, 3, tri_face, 1);
}

static void test_io_obj_negative_indices(void **state)
{
    (void)state;
    static const float pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
    static const uint32_t tri[] = {0, 1, 2, 1, 3, 2};
    expect_str(mesh_read_obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 1 1 0\nf -3 -1 -2\n", pos,
               4, tri, 2);
    /* Relative indices count from the vertices defined so far, not the file total. */
    expect_fail(mesh_read_obj, "v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n", MT_ERR_RANGE,
                "line 3: face refers to vertex -3 (relative) but only 2 are defined");
}

static void test_io_obj_polygon_fan(void **state)
{
    (void)state;
    static const float pos[] = {0, 0, 0, 1, 0, 0, 2, 1, 0, 1, 2, 0, 0, 1, 0};
    static const uint32_t tri[] = {0, 1, 2, 0, 2, 3, 0, 3, 4};
    expect_str(mesh_read_obj, "v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nf 1 2 3 4 5\n", pos, 5,
               tri, 3);
}

static void test_io_obj_corner_forms(void **state)
{
    (void)state;
    static const uint32_t tri[] = {0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2};
    expect_str(mesh_read_obj,
               "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n"
               "f 1/1 2/2 3/3\nf 1//1 2//1 3//1\nf 1/1/1 2/2/1 3/3/1\nf 1/1/ 2/2/ 3/3/\nf 1 2 3\n",
               tri_pos, 3, tri, 5);
    expect_fail(mesh_read_obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n", MT_ERR_FORMAT,
                "line 4: bad face corner '1/1/1/1'");
    expect_fail(mesh_read_obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/x 2 3\n", MT_ERR_FORMAT,
                "bad face corner '1/x'");
}

static void test_io_obj_w_and_colours_ignored(void **state)
{
    (void)state;
    expect_str(mesh_read_obj, "v 0 0 0 1.0\nv 1 0 0 0.5\nv 0 1 0 nan nan nan\nf 1 2 3\n", tri_pos,
               3, tri_face, 1);
}

static void test_io_obj_comments_and_ignored_statements(void **state)
{
    (void)state;
    expect_str(mesh_read_obj,
               "# header\n\nmtllib a.mtl\no thing\ng group\ns 1\nusemtl red\n"
               "v 0 0 0 # trailing comment\n#v 9 9 9\nv 1 0 0\nvp 0.5\nv 0 1 0\n"
               "l 1 2\np 1\nf 1 2 3 # done\n   # indented comment\n",
               tri_pos, 3, tri_face, 1);
}

static void test_io_obj_crlf(void **state)
{
    (void)state;
    expect_str(mesh_read_obj, "v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n\r\n", tri_pos, 3,
               tri_face, 1);
}

static void test_io_obj_line_continuation(void **state)
{
    (void)state;
    static const float pos[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    static const uint32_t tri[] = {0, 1, 2, 0, 2, 3};
    expect_str(mesh_read_obj, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 \\\n3 4\n", pos, 4, tri,
               2);
    expect_str(mesh_read_obj, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2\\\r\n 3 4\r\n", pos, 4,
               tri, 2);
}

static void test_io_obj_exact_floats(void **state)
{
    (void)state;
    /* strtof semantics: correctly rounded, subnormals kept, leading dots, exponents. */
    static const float pos[] = {0.1f,
                                -0.0f,
                                1e-45f,
                                .8e-1f,
                                -.7e+2f,
                                3.4028234e38f,
                                1.17549435e-38f,
                                16777217.0f,
                                0.3333333333333333f};
    static const uint32_t tri[] = {0, 1, 2};
    expect_str(mesh_read_obj,
               "v 0.1 -0 1e-45\nv .8e-001 -.7e+02 3.4028234e38\nv 1.17549435e-38 16777217 "
               "0.3333333333333333\nf 1 2 3\n",
               pos, 3, tri, 1);
}

static void test_io_obj_errors(void **state)
{
    (void)state;
    const char *eight = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 1\nv 1 0 1\n";
    char buf[256];
    snprintf(buf, sizeof buf, "%sv 0 1 1\nv 1 1 1\nf 1 2 12\n", eight);
    expect_fail(mesh_read_obj, buf, MT_ERR_RANGE,
                "line 9: face refers to vertex 12 but only 8 are defined");
    expect_fail(mesh_read_obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", MT_ERR_FORMAT,
                "line 4: vertex index 0 is invalid");
    expect_fail(mesh_read_obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", MT_ERR_FORMAT,
                "line 4: face has 2 vertices, needs at least 3");
    expect_fail(mesh_read_obj, "v 0 0 0\nv 1 nan 0\n", MT_ERR_FORMAT,
                "line 2: vertex coordinate 'nan' is not a finite float");
    expect_fail(mesh_read_obj, "v inf 0 0\n", MT_ERR_FORMAT, "'inf' is not a finite float");
    expect_fail(mesh_read_obj, "v 1e39 0 0\n", MT_ERR_FORMAT, "'1e39' is not a finite float");
    expect_fail(mesh_read_obj, "v 1.#IND 0 0\n", MT_ERR_FORMAT, "line 1: bad number '1.#IND'");
    expect_fail(mesh_read_obj, "v 1 2\n", MT_ERR_FORMAT, "line 1: vertex has 2 coordinates");
    expect_fail(mesh_read_obj, "v 1,5 2 3\n", MT_ERR_FORMAT, "bad number '1,5'");
    expect_fail(mesh_read_obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999999\n",
                MT_ERR_FORMAT, "bad face corner");
    /* 2^64 + 1 must not wrap around to 1. */
    expect_fail(mesh_read_obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 2 3 18446744073709551617\n",
                MT_ERR_FORMAT, "bad face corner '18446744073709551617'");
    /* Garbage bytes in a message are made printable. */
    expect_fail(mesh_read_obj, "v 0 \x01\xff 0\n", MT_ERR_FORMAT, "bad number '\?\?'");
    expect_fail(mesh_read_obj, "# nothing\n", MT_ERR_EMPTY, "no triangles (0 vertices");
    expect_fail(mesh_read_obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\n", MT_ERR_EMPTY,
                "no triangles (3 vertices");
    expect_fail(mesh_read_obj, "", MT_ERR_EMPTY, "no triangles");
}

/* ---- OFF ----------------------------------------------------------------- */

static void test_io_off_basic(void **state)
{
    (void)state;
    expect_str(mesh_read_off, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", tri_pos, 3, tri_face,
               1);
    /* Counts on the keyword line, and glued to it; edge count optional. */
    expect_str(mesh_read_off, "OFF 3 1 3\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", tri_pos, 3, tri_face, 1);
    expect_str(mesh_read_off, "OFF3 1 3\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2", tri_pos, 3, tri_face, 1);
    expect_str(mesh_read_off, "OFF\n3 1\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", tri_pos, 3, tri_face, 1);
    /* Headerless. */
    expect_str(mesh_read_off, "3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n", tri_pos, 3, tri_face, 1);
}

static void test_io_off_comments_and_odd_whitespace(void **state)
{
    (void)state;
    expect_str(mesh_read_off,
               "  \t OFF # keyword\r\n# comment line\r\n\r\n  3\t1   0  # counts\r\n"
               "0 0 0 # first\r\n\r\n\t1 0 0\r\n#\r\n 0   1 0\r\n 3 0 1 2 # face\r\n",
               tri_pos, 3, tri_face, 1);
}

static void test_io_off_colours_and_polygons(void **state)
{
    (void)state;
    static const float pos[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    static const uint32_t quad[] = {0, 1, 2, 0, 2, 3, 0, 1, 3};
    /* COFF: vertex colours; face colours (RGB, RGBA) follow the indices. */
    expect_str(mesh_read_off,
               "COFF\n4 2 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n1 1 0 0 0 255 255\n"
               "0 1 0 1 1 1 1\n4 0 1 2 3 1.0 0.0 0.0 0.75\n3 0 1 3 0.5 0.5 0.5\n",
               pos, 4, quad, 3);
    /* NOFF (normals), STOFF (texture coordinates), CNOFF. */
    expect_str(mesh_read_off, "NOFF\n3 1 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n",
               tri_pos, 3, tri_face, 1);
    expect_str(mesh_read_off, "STOFF\n3 1 0\n0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n", tri_pos,
               3, tri_face, 1);
    expect_str(mesh_read_off,
               "CNOFF\n3 1 0\n0 0 0 0 0 1 1 1 1\n1 0 0 0 0 1 1 1 1\n0 1 0 0 0 1 1 1 1\n3 0 1 2\n",
               tri_pos, 3, tri_face, 1);
}

static void test_io_off_errors(void **state)
{
    (void)state;
    expect_fail(mesh_read_off, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1    \n", MT_ERR_FORMAT,
                "line 6: face 0 has 2 vertices, needs at least 3");
    expect_fail(mesh_read_off, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", MT_ERR_RANGE,
                "line 6: face 0 refers to vertex 3 but only 3 are defined");
    expect_fail(mesh_read_off, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n", MT_ERR_FORMAT,
                "face 0 lists 4 vertices but has only 3 indices");
    expect_fail(mesh_read_off, "OFF\n3 1 0\n0 0 0\n1 0 0\n", MT_ERR_FORMAT,
                "header says 3 vertices and 1 faces but only");
    expect_fail(mesh_read_off, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n\n\n\n\n\n\n\n\n\n", MT_ERR_FORMAT,
                "file ends after 0 of 1 faces");
    expect_fail(mesh_read_off, "OFF\n1000000000 1000000000 0\n0 0 0\n", MT_ERR_LIMIT, "limits");
    expect_fail(mesh_read_off, "OFF\n3000000 1 0\n0 0 0\n", MT_ERR_FORMAT, "only 6 bytes follow");
    expect_fail(mesh_read_off, "OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", MT_ERR_FORMAT,
                "line 4: coordinate 'nan' of vertex 1 is not a finite float");
    expect_fail(mesh_read_off, "OFF\n-3 1 0\n", MT_ERR_FORMAT, "bad vertex count '-3'");
    expect_fail(mesh_read_off, "4OFF\n3 1 0\n", MT_ERR_UNSUPPORTED, "only 3D OFF");
    expect_fail(mesh_read_off, "OFF BINARY\n3 1 0\n", MT_ERR_UNSUPPORTED, "binary OFF");
    expect_fail(mesh_read_off, "PFF\n3 1 0\n", MT_ERR_FORMAT,
                "expected an OFF header, found 'PFF'");
    expect_fail(mesh_read_off, "OFF\n0 0 0\n", MT_ERR_EMPTY, "no triangles");
    expect_fail(mesh_read_off, "   \n# only comments\n", MT_ERR_EMPTY, "no OFF header");
}

/* ---- PLY ----------------------------------------------------------------- */

static const float quad_pos[] = {0, 0, 0, 1.5f, 0, 0, 1.5f, 2.25f, 0.125f, -0.1f, 2.25f, 1e-30f};
static const uint32_t quad_tri[] = {0, 1, 2, 0, 2, 3, 3, 2, 1};

static void test_io_ply_ascii(void **state)
{
    (void)state;
    expect_str(mesh_read_ply,
               "ply\nformat ascii 1.0\ncomment hand written\nobj_info x\n"
               "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
               "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
               "0 0 0\n1.5 0 0\n1.5 2.25 0.125\n-0.1 2.25 1e-30\n4 0 1 2 3\n3 3 2 1\n",
               quad_pos, 4, quad_tri, 3);
    /* Property order, extra properties and elements, vertex_index alias, double, CRLF. */
    expect_str(mesh_read_ply,
               "ply\r\nformat ascii 1.0\r\nelement vertex 4\r\nproperty uchar red\r\n"
               "property double z\r\nproperty float y\r\nproperty list uchar float junk\r\n"
               "property float x\r\nelement face 2\r\nproperty uchar flags\r\n"
               "property list ushort uint vertex_index\r\nproperty float q\r\n"
               "element edge 1\r\nproperty list uchar int pair\r\nend_header\r\n"
               "1 0 0 2 9 9 0\r\n2 0 0 0 1.5\r\n3 0.125 2.25 1 7 1.5\r\n4 1e-30 2.25 0 -0.1\r\n"
               "0 4 0 1 2 3 0.5\r\n0 3 3 2 1 0.5\r\n2 0 1\r\n",
               quad_pos, 4, quad_tri, 3);
}

/* Builds the quad mesh as binary PLY with unusual types and extra data. */
static void build_binary_ply(bytes_t *b, bool be)
{
    put_str(b, "ply\n");
    put_str(b, be ? "format binary_big_endian 1.0\n" : "format binary_little_endian 1.0\n");
    put_str(b, "element vertex 4\nproperty int8 tag\nproperty float x\nproperty float64 y\n"
               "property uint16 w\nproperty float32 z\nproperty list uint8 int16 extra\n"
               "element material 2\nproperty uchar r\nproperty list int uint names\n"
               "element face 2\nproperty list int uint16 vertex_indices\nproperty short f\n"
               "end_header\n");
    for (int i = 0; i < 4; i++) {
        put_uint(b, (uint64_t)i, 1, be);
        put_f32(b, quad_pos[3 * i], be);
        put_f64(b, (double)quad_pos[3 * i + 1], be);
        put_uint(b, 65535, 2, be);
        put_f32(b, quad_pos[3 * i + 2], be);
        put_uint(b, (uint64_t)i, 1, be); /* list of i int16 */
        for (int k = 0; k < i; k++)
            put_uint(b, 0x8001, 2, be);
    }
    for (int i = 0; i < 2; i++) {
        put_uint(b, 7, 1, be);
        put_uint(b, 2, 4, be);
        put_uint(b, 0xdeadbeef, 4, be);
        put_uint(b, 0xdeadbeef, 4, be);
    }
    put_uint(b, 4, 4, be);
    for (int k = 0; k < 4; k++)
        put_uint(b, (uint64_t)k, 2, be);
    put_uint(b, 0xffff, 2, be);
    put_uint(b, 3, 4, be);
    for (int k = 3; k >= 1; k--)
        put_uint(b, (uint64_t)k, 2, be);
    put_uint(b, 0xffff, 2, be);
}

static void test_io_ply_binary_little_endian(void **state)
{
    (void)state;
    bytes_t b = {0};
    build_binary_ply(&b, false);
    expect_mesh(mesh_read_ply, b.p, b.n, quad_pos, 4, quad_tri, 3);
    /* Every truncation fails cleanly with a byte offset. */
    expect_fail_bytes(mesh_read_ply, b.p, b.n - 1, MT_ERR_FORMAT,
                      "file ends inside element 'face' 1");
    free(b.p);
}

static void test_io_ply_binary_big_endian(void **state)
{
    (void)state;
    bytes_t b = {0};
    build_binary_ply(&b, true);
    expect_mesh(mesh_read_ply, b.p, b.n, quad_pos, 4, quad_tri, 3);
    free(b.p);
}

static void test_io_ply_all_scalar_types(void **state)
{
    (void)state;
    /* One property of every type name, x/y/z as integer types. */
    static const char *const types[] = {"char",   "int8",    "uchar",  "uint8",  "short", "int16",
                                        "ushort", "uint16",  "int",    "int32",  "uint",  "uint32",
                                        "float",  "float32", "double", "float64"};
    static const int size[] = {1, 1, 1, 1, 2, 2, 2, 2, 4, 4, 4, 4, 4, 4, 8, 8};
    bytes_t b = {0};
    put_str(&b, "ply\nformat binary_little_endian 1.0\nelement vertex 3\n");
    for (size_t i = 0; i < 16; i++) {
        char line[64];
        snprintf(line, sizeof line, "property %s p%zu\n", types[i], i);
        put_str(&b, line);
    }
    put_str(&b, "property int16 x\nproperty uint8 y\nproperty int32 z\n"
                "element face 1\nproperty list uint32 int8 vertex_indices\nend_header\n");
    for (int v = 0; v < 3; v++) {
        for (size_t i = 0; i < 16; i++)
            put_uint(&b, 0, size[i], false);
        put_uint(&b, (uint64_t)(int64_t)(v == 1 ? -2 : 0), 2, false);
        put_uint(&b, v == 2 ? 255 : 0, 1, false);
        put_uint(&b, (uint64_t)(int64_t)-7, 4, false);
    }
    put_uint(&b, 3, 4, false);
    for (int k = 0; k < 3; k++)
        put_uint(&b, (uint64_t)k, 1, false);
    static const float pos[] = {0, 0, -7, -2, 0, -7, 0, 255, -7};
    expect_mesh(mesh_read_ply, b.p, b.n, pos, 3, tri_face, 1);
    free(b.p);
}

static void test_io_ply_errors(void **state)
{
    (void)state;
    const char *hdr = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                      "property float y\nproperty float z\nelement face 1\n"
                      "property list uchar int vertex_indices\nend_header\n";
    char buf[512];
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", hdr);
    expect_fail(mesh_read_ply, buf, MT_ERR_RANGE,
                "line 13: face 0 refers to vertex 3 but only 3 are defined");
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1 0\n2 0 1     \n", hdr);
    expect_fail(mesh_read_ply, buf, MT_ERR_FORMAT, "face 0 has 2 vertices, needs at least 3");
    snprintf(buf, sizeof buf, "%s0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n", hdr);
    expect_fail(mesh_read_ply, buf, MT_ERR_FORMAT, "line 11: coordinate 'inf' of vertex 1");
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1", hdr);
    expect_fail(mesh_read_ply, buf, MT_ERR_FORMAT, "at least");
    snprintf(buf, sizeof buf, "%s0 0 0\n1 0 0\n0 1 0\n3 0 1      \n", hdr);
    expect_fail(mesh_read_ply, buf, MT_ERR_FORMAT, "file ends inside element 'face' 0 of 1");
    expect_fail(mesh_read_ply, "plx\n", MT_ERR_FORMAT, "not a PLY file");
    expect_fail(mesh_read_ply, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n",
                MT_ERR_FORMAT, "file ends before end_header");
    expect_fail(mesh_read_ply,
                "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                "property float y\nend_header\n0 0\n",
                MT_ERR_FORMAT, "element 'vertex' lacks property z");
    expect_fail(mesh_read_ply, "ply\nformat ascii 2.0\n", MT_ERR_UNSUPPORTED, "PLY version '2.0'");
    expect_fail(mesh_read_ply, "ply\nformat ebcdic 1.0\n", MT_ERR_FORMAT,
                "unknown format 'ebcdic'");
    expect_fail(mesh_read_ply, "ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\n",
                MT_ERR_FORMAT, "header line 4: unknown type 'quad'");
    expect_fail(mesh_read_ply,
                "ply\nformat ascii 1.0\nelement vertex 1\nproperty list float int x\n",
                MT_ERR_FORMAT, "list count type 'float' is not an integer type");
    expect_fail(mesh_read_ply, "ply\nformat ascii 1.0\nbogus\n", MT_ERR_FORMAT,
                "header line 3: unknown keyword 'bogus'");
    expect_fail(mesh_read_ply,
                "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n"
                "property float x\nproperty float y\nproperty float z\nend_header\n\1\2\3",
                MT_ERR_LIMIT, "4000000000 vertices exceed the limit");
    expect_fail(mesh_read_ply,
                "ply\nformat binary_little_endian 1.0\nelement vertex 40000000\n"
                "property float x\nproperty float y\nproperty float z\nend_header\n\1\2\3",
                MT_ERR_FORMAT, "need at least 480000000 bytes but only 3 follow");
    expect_fail(mesh_read_ply,
                "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n",
                MT_ERR_EMPTY, "no triangles (3 vertices");
    expect_fail(mesh_read_ply,
                "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                "property float z\nelement face 1\nproperty list uchar float vertex_indices\n"
                "end_header\n",
                MT_ERR_FORMAT, "face vertex indices must have an integer type");
    /* Binary list length that the remaining bytes cannot hold. */
    bytes_t b = {0};
    put_str(&b, "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                "property float y\nproperty float z\nelement face 1\n"
                "property list uint int vertex_indices\nend_header\n");
    for (int i = 0; i < 9; i++)
        put_f32(&b, tri_pos[i], false);
    put_uint(&b, 0xffffffffu, 4, false);
    for (int k = 0; k < 3; k++)
        put_uint(&b, (uint64_t)k, 4, false);
    expect_fail_bytes(mesh_read_ply, b.p, b.n, MT_ERR_FORMAT, "file ends inside element 'face' 0");
    /* Negative int32 index. */
    b.n -= 4;
    put_uint(&b, 0xffffffffu, 4, false);
    memcpy(b.p + b.n - 16, "\3\0\0\0", 4);
    expect_fail_bytes(mesh_read_ply, b.p, b.n, MT_ERR_RANGE, "face 0 refers to vertex -1");
    free(b.p);
}

/* ---- STL ----------------------------------------------------------------- */

static void build_binary_stl(bytes_t *b, const char *header80, const float *pos, uint32_t ntri)
{
    char hdr[80];
    memset(hdr, ' ', sizeof hdr);
    memcpy(hdr, header80, strlen(header80));
    put(b, hdr, sizeof hdr);
    put_uint(b, ntri, 4, false);
    for (uint32_t t = 0; t < ntri; t++) {
        for (int k = 0; k < 3; k++)
            put_f32(b, 0.0f, false);
        for (int k = 0; k < 9; k++)
            put_f32(b, pos[9 * t + k], false);
        put_uint(b, 0, 2, false);
    }
}

static const float stl_pos[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0.5f, 0, 1, 0.5f, 1, 0, 0.5f};
static const uint32_t stl_tri[] = {0, 1, 2, 3, 4, 5};

static void test_io_stl_ascii(void **state)
{
    (void)state;
    expect_str(
        mesh_read_stl,
        "solid test\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n"
        "   vertex 0 1 0\n  endloop\n endfacet\n"
        " FACET NORMAL nan nan nan\r\n  OUTER LOOP\r\n   VERTEX 0 0 0.5\r\n"
        "   VERTEX 0 1 0.5\r\n   VERTEX 1 0 0.5\r\n  ENDLOOP\r\n ENDFACET\r\nendsolid test\n",
        stl_pos, 6, stl_tri, 2);
    expect_fail(mesh_read_stl,
                "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                "vertex 0 1 0\nvertex 1 1 0\nendloop\nendfacet\nendsolid\n",
                MT_ERR_FORMAT, "line 7: facet 0 has more than 3 vertices");
    expect_fail(mesh_read_stl,
                "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                "vertex 0 1 0\nendloop\nendfacet\n",
                MT_ERR_FORMAT, "file ends before 'endsolid'");
    expect_fail(mesh_read_stl,
                "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 nan 0\n",
                MT_ERR_FORMAT, "line 5: coordinate 'nan' in facet 0 is not a finite float");
    expect_fail(mesh_read_stl, "solid t\nfacet normal 0 0 1\nouter lop\n", MT_ERR_FORMAT,
                "line 3: expected 'loop', found 'lop'");
    expect_fail(mesh_read_stl, "solid empty\nendsolid empty\n", MT_ERR_EMPTY, "no triangles");
}

static void test_io_stl_binary(void **state)
{
    (void)state;
    bytes_t b = {0};
    /* The header starts with "solid": the size rule must still pick binary. */
    build_binary_stl(&b, "solid but binary", stl_pos, 2);
    expect_mesh(mesh_read_stl, b.p, b.n, stl_pos, 6, stl_tri, 2);
    assert_int_equal(mesh_format_guess("x.bin", b.p, b.n), MESH_FORMAT_STL);
    expect_fail_bytes(mesh_read_stl, b.p, b.n - 1, MT_ERR_FORMAT,
                      "binary STL says 2 triangles (184 bytes) but the file has 183 bytes");
    bytes_t c = {0};
    build_binary_stl(&c, "made by a tool", stl_pos, 2);
    expect_fail_bytes(mesh_read_stl, c.p, 50, MT_ERR_FORMAT, "too short for a binary STL");
    free(c.p);
    /* A non-finite coordinate names its byte offset. */
    float bad = INFINITY;
    memcpy(b.p + 84 + 50 + 12 + 4, &bad, 4);
    expect_fail_bytes(mesh_read_stl, b.p, b.n, MT_ERR_FORMAT,
                      "byte 146: triangle 1 has a non-finite coordinate");
    free(b.p);
}

/* ---- format guess, load, save -------------------------------------------- */

static void test_io_format_guess(void **state)
{
    (void)state;
    assert_int_equal(mesh_format_guess("a.obj", "ply\nformat", 10), MESH_FORMAT_PLY);
    assert_int_equal(mesh_format_guess("a.obj", "ply\r\n", 5), MESH_FORMAT_PLY);
    assert_int_equal(mesh_format_guess("a", "glTF\2\0\0\0", 8), MESH_FORMAT_GLB);
    assert_int_equal(mesh_format_guess("a.obj", "OFF\n3 1 0\n", 10), MESH_FORMAT_OFF);
    assert_int_equal(mesh_format_guess(NULL, "COFF\n", 5), MESH_FORMAT_OFF);
    assert_int_equal(mesh_format_guess(NULL, "NOFF 3 1 0", 10), MESH_FORMAT_OFF);
    assert_int_equal(mesh_format_guess(NULL, "STOFF\n", 6), MESH_FORMAT_OFF);
    assert_int_equal(mesh_format_guess(NULL, "  OFF8 6 1", 10), MESH_FORMAT_OFF);
    assert_int_equal(mesh_format_guess(NULL, "OFFICE", 6), MESH_FORMAT_UNKNOWN);
    assert_int_equal(mesh_format_guess(NULL, "solid x\nfacet", 13), MESH_FORMAT_STL);
    assert_int_equal(mesh_format_guess("a.obj", "solid x\n", 8), MESH_FORMAT_STL);
    assert_int_equal(mesh_format_guess("m/a.OBJ", "# x\n", 4), MESH_FORMAT_OBJ);
    assert_int_equal(mesh_format_guess("a.Off", "# x\n", 4), MESH_FORMAT_OFF);
    assert_int_equal(mesh_format_guess("a.ply", "", 0), MESH_FORMAT_PLY);
    assert_int_equal(mesh_format_guess("a.stl", "xx", 2), MESH_FORMAT_STL);
    assert_int_equal(mesh_format_guess("a.gltf", "xx", 2), MESH_FORMAT_GLTF);
    assert_int_equal(mesh_format_guess("a.glb", "xx", 2), MESH_FORMAT_GLB);
    assert_int_equal(mesh_format_guess("dir.obj/file", "# x\nv 1 2 3\n", 12), MESH_FORMAT_OBJ);
    assert_int_equal(mesh_format_guess("noext", " {\"asset\":{}}", 13), MESH_FORMAT_GLTF);
    assert_int_equal(mesh_format_guess("noext", "hello", 5), MESH_FORMAT_UNKNOWN);
    assert_int_equal(mesh_format_guess(NULL, NULL, 0), MESH_FORMAT_UNKNOWN);
    assert_string_equal(mesh_format_name(MESH_FORMAT_OBJ), "OBJ");
    assert_string_equal(mesh_format_name(MESH_FORMAT_GLB), "glb");
    assert_string_equal(mesh_format_name(MESH_FORMAT_UNKNOWN), "unknown");
    assert_string_equal(mesh_format_name((mesh_format_t)99), "unknown");

    mesh_t m;
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_read(MESH_FORMAT_UNKNOWN, "abc", 3, NULL, &m, &d), MT_ERR_UNSUPPORTED);
    assert_non_null(strstr(d.msg, "unknown mesh format"));
    assert_int_equal(
        mesh_read(MESH_FORMAT_OBJ, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", 32, NULL, &m, &d), 0);
    assert_int_equal(m.face_count, 1);
    mesh_free(&m);
}

static void test_io_readers_accept_null_empty(void **state)
{
    (void)state;
    reader_fn readers[] = {mesh_read_obj, mesh_read_off, mesh_read_ply, mesh_read_stl};
    for (size_t i = 0; i < 4; i++) {
        mesh_t m;
        mt_diag_t d = {{0}};
        assert_true(readers[i](NULL, 0, &m, &d) < 0);
        assert_true(d.msg[0] != 0);
        assert_null(m.positions);
    }
}

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static int count_dir_entries(const char *dir)
{
    DIR *dp = opendir(dir);
    assert_non_null(dp);
    int n = 0;
    struct dirent *e;
    while ((e = readdir(dp)))
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, ".."))
            n++;
    closedir(dp);
    return n;
}

static void test_io_load_errors(void **state)
{
    (void)state;
    char dir[1024], path[2048];
    snprintf(dir, sizeof dir, "%s", mt_test_tmpdir());
    mesh_t m;
    mt_diag_t d = {{0}};

    snprintf(path, sizeof path, "%s/missing.obj", dir);
    assert_int_equal(mesh_load(path, &m, &d), MT_ERR_NOENT);
    char want[4096];
    snprintf(want, sizeof want, "%s: cannot open: No such file or directory", path);
    assert_string_equal(d.msg, want);
    assert_null(m.positions);

    assert_int_equal(mesh_load(dir, &m, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "is a folder, not a regular file"));

    snprintf(path, sizeof path, "%s/empty.obj", dir);
    write_file(path, "");
    assert_int_equal(mesh_load(path, &m, &d), MT_ERR_EMPTY);
    snprintf(want, sizeof want, "%s: file is empty", path);
    assert_string_equal(d.msg, want);
    unlink(path);

    snprintf(path, sizeof path, "%s/bad.obj", dir);
    write_file(path, "v 0 0 0\nv x 0 0\n");
    assert_int_equal(mesh_load(path, &m, &d), MT_ERR_FORMAT);
    snprintf(want, sizeof want, "%s: line 2: bad number 'x' in vertex", path);
    assert_string_equal(d.msg, want);
    unlink(path);

    snprintf(path, sizeof path, "%s/notes.txt", dir);
    write_file(path, "hello\n");
    assert_int_equal(mesh_load(path, &m, &d), MT_ERR_UNSUPPORTED);
    assert_non_null(strstr(d.msg, "unknown mesh format"));
    unlink(path);

    /* Content wins over a wrong extension. */
    snprintf(path, sizeof path, "%s/really_off.obj", dir);
    write_file(path, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    assert_int_equal(mesh_load(path, &m, &d), 0);
    assert_int_equal(m.face_count, 1);
    mesh_free(&m);
    unlink(path);

    /* A FIFO is refused at once instead of blocking on open or read. */
    snprintf(path, sizeof path, "%s/pipe.obj", dir);
    assert_int_equal(mkfifo(path, 0600), 0);
    assert_int_equal(mesh_load(path, &m, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "not a regular file"));
    unlink(path);

    assert_int_equal(mesh_load("", &m, &d), MT_ERR_INVALID);
    rmdir(dir);
}

/* Floats that stress text round trips. */
static mesh_t tricky_mesh(void)
{
    static const float p[] = {0.1f,     -0.0f,       1e-45f,    FLT_MAX,     -FLT_MAX, FLT_MIN,
                              1.0f / 3, 16777217.0f, -2.5e-10f, 123456.789f, 1e30f,    -7.0f};
    mesh_t m;
    assert_int_equal(mesh_alloc(&m, 4, 2), 0);
    memcpy(m.positions, p, sizeof p);
    static const uint32_t f[] = {0, 1, 2, 0, 2, 3};
    memcpy(m.faces, f, sizeof f);
    return m;
}

static void round_trip(const mesh_t *m, const char *path)
{
    mt_diag_t d = {{0}};
    int r = mesh_save(path, m, &d);
    if (r)
        fail_msg("save %s: %s", path, d.msg);
    mesh_t back;
    r = mesh_load(path, &back, &d);
    if (r)
        fail_msg("load %s: %s", path, d.msg);
    assert_int_equal(back.vertex_count, m->vertex_count);
    assert_int_equal(back.face_count, m->face_count);
    assert_memory_equal(back.positions, m->positions, sizeof(float) * 3 * m->vertex_count);
    assert_memory_equal(back.faces, m->faces, sizeof(uint32_t) * 3 * m->face_count);
    mesh_free(&back);
}

static void test_io_save_round_trip_bit_exact(void **state)
{
    (void)state;
    char dir[1024], obj[2048], ply[2048];
    snprintf(dir, sizeof dir, "%s", mt_test_tmpdir());
    snprintf(obj, sizeof obj, "%s/m.obj", dir);
    snprintf(ply, sizeof ply, "%s/m.PLY", dir);
    mesh_t m = tricky_mesh();
    round_trip(&m, obj);
    round_trip(&m, ply);
    mesh_free(&m);
    /* Overwriting keeps no temp files around. */
    assert_int_equal(count_dir_entries(dir), 2);
    struct stat st;
    assert_int_equal(stat(obj, &st), 0);
    assert_int_equal(st.st_mode & 0777, 0644);
    unlink(obj);
    unlink(ply);
    rmdir(dir);
}

static void test_io_save_round_trip_real_mesh(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/scale/bunny_hr.obj");
    mesh_t m;
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_load(mt_test_shared("assets/scale/bunny_hr.obj"), &m, &d), 0);
    char dir[1024], path[2048];
    snprintf(dir, sizeof dir, "%s", mt_test_tmpdir());
    snprintf(path, sizeof path, "%s/bunny.obj", dir);
    round_trip(&m, path);
    unlink(path);
    snprintf(path, sizeof path, "%s/bunny.ply", dir);
    round_trip(&m, path);
    unlink(path);
    mesh_free(&m);
    rmdir(dir);
}

static void test_io_save_failures_leave_no_files(void **state)
{
    (void)state;
    char dir[1024], path[2048];
    snprintf(dir, sizeof dir, "%s", mt_test_tmpdir());
    mesh_t m = tricky_mesh();
    mt_diag_t d = {{0}};

    snprintf(path, sizeof path, "%s/no/such/folder/m.obj", dir);
    assert_int_equal(mesh_save(path, &m, &d), MT_ERR_NOENT);
    assert_non_null(strstr(d.msg, path));
    assert_non_null(strstr(d.msg, "does not exist"));
    snprintf(path, sizeof path, "%s/no/m.ply", dir);
    assert_int_equal(mesh_save_ply(path, &m, &d), MT_ERR_NOENT);

    /* Unsupported extension and invalid meshes are refused before touching the disk. */
    snprintf(path, sizeof path, "%s/m.stl", dir);
    assert_int_equal(mesh_save(path, &m, &d), MT_ERR_UNSUPPORTED);
    assert_non_null(strstr(d.msg, "use .obj or .ply"));
    snprintf(path, sizeof path, "%s/m.obj", dir);
    m.faces[4] = 99;
    assert_int_equal(mesh_save(path, &m, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "refusing to save an invalid mesh"));
    m.faces[4] = 2;

    /* Saving onto a directory is refused by the output rule before any temporary file. */
    snprintf(path, sizeof path, "%s/sub.obj", dir);
    assert_int_equal(mkdir(path, 0755), 0);
    assert_int_equal(mesh_save(path, &m, &d), MT_ERR_INVALID);
    assert_non_null(strstr(d.msg, "it is a folder"));
    assert_int_equal(count_dir_entries(dir), 1);
    rmdir(path);

    /* A read-only folder (root ignores permissions, so only check as a user). */
    if (geteuid() != 0) {
        char ro[1536];
        snprintf(ro, sizeof ro, "%s/ro", dir);
        assert_int_equal(mkdir(ro, 0555), 0);
        snprintf(path, sizeof path, "%s/m.obj", ro);
        assert_int_equal(mesh_save(path, &m, &d), MT_ERR_IO);
        assert_non_null(strstr(d.msg, "Permission denied"));
        assert_int_equal(count_dir_entries(ro), 0);
        rmdir(ro);
    }
    assert_int_equal(count_dir_entries(dir), 0);
    mesh_free(&m);
    rmdir(dir);
}

/* ---- shared assets: counts from MANIFEST.md ------------------------------ */

typedef struct expect_counts {
    const char *file;
    uint32_t vertices, triangles;
} expect_counts_t;

static const expect_counts_t manifest[] = {
    {"organic/blub_fish_low_resolution.obj", 945, 1886},
    {"organic/blub_fish_control_mesh.obj", 112, 220}, /* 112 quads */
    {"organic/plane.obj", 8730, 17456},
    {"organic/penguin.obj", 3362, 6720},
    {"organic/spot_low_resolution.obj", 829, 1654},
    {"organic/koala_low_resolution.obj", 3560, 7116},
    {"organic/hand_lowres.obj", 810, 1602},
    {"organic/camel.off", 9770, 19536},
    {"organic/horse.off", 19851, 39698},
    {"organic/pig.off", 1843, 3682},
    {"organic/hornbug.off", 1460, 1884},
    {"organic/octopus.off", 16944, 33872},
    {"organic/elk.off", 5194, 10388},
    {"organic/cow1.off", 2904, 5804},
    {"organic/venus.off", 711, 1418},
    {"organic/mannequin.off", 11703, 23402},
    {"organic/deer_bound.off", 855, 1208},
    {"scale/bunny_3k.obj", 3301, 6598},
    {"scale/armadillo_15k.obj", 14587, 29170},
    {"scale/spot.obj", 11533, 23062},
    {"scale/koala.obj", 49999, 99994},
    {"scale/bunny_hr.obj", 29834, 59664},
    {"scale/penguin_hr.obj", 13442, 26880},
    {"scale/boat.obj", 16210, 32416},
    {"scale/skull.obj", 49999, 100002},
    {"scale/nefertiti-lowres.obj", 35002, 70000},
    {"scale/demosthenes-low-res.obj", 8394, 16719},
    {"scale/hammer.obj", 30082, 60160},
    {"scale/feline.off", 49864, 99732},
    {"scale/DRAGON_F.off", 54296, 108588},
    {"scale/venus-original.off", 50002, 100000},
    {"scale/maneki-neko.off", 62385, 124677},
    {"scale/Hand1.off", 50085, 100170},
    {"scale/monk.off", 29795, 59589},
    {"scale/dilo.off", 27174, 54344},
    {"scale/stanford-bunny.obj", 35947, 69451},
    {"scale/armadillo.obj", 43243, 86482},
    {"scale/draco_bunny.stl", 208353, 69451}, /* soup: 3 vertices per triangle */
};

static void test_io_assets_match_manifest(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/MANIFEST.md");
    for (size_t i = 0; i < sizeof manifest / sizeof manifest[0]; i++) {
        char rel[256];
        snprintf(rel, sizeof rel, "assets/%s", manifest[i].file);
        mesh_t m;
        mt_diag_t d = {{0}};
        double t0 = now_s();
        int r = mesh_load(mt_test_shared(rel), &m, &d);
        double dt = now_s() - t0;
        if (r)
            fail_msg("%s: %s", manifest[i].file, d.msg);
        if (m.vertex_count != manifest[i].vertices || m.face_count != manifest[i].triangles)
            fail_msg("%s: %u vertices / %u triangles, MANIFEST says %u / %u", manifest[i].file,
                     m.vertex_count, m.face_count, manifest[i].vertices, manifest[i].triangles);
        assert_int_equal(mesh_validate(&m, NULL, 0), 0);
        if (strcmp(manifest[i].file, "scale/armadillo.obj") == 0 ||
            strcmp(manifest[i].file, "scale/draco_bunny.stl") == 0)
            printf("# load %s: %.1f ms\n", manifest[i].file, dt * 1e3);
        mesh_free(&m);
    }
}

static void test_io_asset_positions_spot_check(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/organic/pig.off");
    /* First vertex and face as written in the files, parsed by strtof. */
    size_t len;
    char *text = mt_test_read_file(mt_test_shared("assets/organic/pig.off"), &len);
    assert_non_null(text);
    mesh_t m;
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_read_off(text, len, &m, &d), 0);
    /* Find the first vertex line independently: the line after the counts. */
    const char *p = text;
    int lines = 0;
    while (lines < 2 && *p)
        if (*p++ == '\n')
            lines++;
    float x = strtof(p, (char **)&p), y = strtof(p, (char **)&p), z = strtof(p, NULL);
    assert_memory_equal(&m.positions[0], &x, sizeof x);
    assert_memory_equal(&m.positions[1], &y, sizeof y);
    assert_memory_equal(&m.positions[2], &z, sizeof z);
    mesh_free(&m);
    free(text);
}

/* ---- robustness: truncations and byte flips ------------------------------ */

/* Any input must either give a valid mesh or fail with a one-line message and an empty mesh. */
static void check_any(reader_fn rd, const unsigned char *bytes, size_t len, const char *what,
                      size_t where)
{
    mesh_t m;
    mt_diag_t d;
    int r = read_exact(rd, bytes, len, &m, &d);
    if (r == 0) {
        char why[256];
        if (mesh_validate(&m, why, sizeof why) != 0 || m.face_count == 0)
            fail_msg("%s at %zu: loaded an invalid mesh: %s", what, where, why);
        mesh_free(&m);
        return;
    }
    if (r >= 0 || d.msg[0] == 0 || strchr(d.msg, '\n'))
        fail_msg("%s at %zu: failure %d without a proper message", what, where, r);
    if (m.positions || m.faces || m.vertex_count || m.face_count)
        fail_msg("%s at %zu: failed but left a mesh behind", what, where);
}

static uint32_t lcg(uint32_t *s)
{
    *s = *s * 1664525u + 1013904223u;
    return *s >> 8;
}

static void mutate(reader_fn rd, const unsigned char *bytes, size_t len, const char *name, int cuts,
                   int flips)
{
    for (int i = 0; i <= cuts; i++)
        check_any(rd, bytes, (size_t)((double)len * i / cuts), name, (size_t)i);
    unsigned char *copy = malloc(len);
    assert_non_null(copy);
    uint32_t seed = 12345;
    for (int i = 0; i < flips; i++) {
        memcpy(copy, bytes, len);
        size_t pos = lcg(&seed) % len;
        /* Bias towards the header, where flips do the most damage. */
        if (i % 2 == 0 && len > 256)
            pos %= 256;
        unsigned char v = (unsigned char)lcg(&seed);
        copy[pos] = v == bytes[pos] ? (unsigned char)~v : v;
        check_any(rd, copy, len, name, pos);
    }
    free(copy);
}

static const char small_obj[] = "# cube\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\n"
                                "v 1 1 1\nv 0 1 1\nvt 0 0\nvn 0 0 1\nf 1/1/1 4/1/1 3/1/1 2/1/1\n"
                                "f 5//1 6//1 7//1 8//1\nf -8 -7 -3 -4\nf 2 3 7 6\nf 3 4 8 7\n"
                                "f 4 1 5 8 \\\n\n";
static const char small_off[] = "COFF # x\n8 6 0\n0 0 0 1 1 1\n1 0 0 1 1 1\n1 1 0\n0 1 0\n0 0 1\n"
                                "1 0 1\n1 1 1\n0 1 1\n4 0 3 2 1\n4 4 5 6 7 0.5 0.5 0.5\n"
                                "4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";

static void test_io_truncations_and_flips_small(void **state)
{
    (void)state;
    mutate(mesh_read_obj, (const unsigned char *)small_obj, sizeof small_obj - 1, "small.obj",
           (int)sizeof small_obj - 1, 400);
    mutate(mesh_read_off, (const unsigned char *)small_off, sizeof small_off - 1, "small.off",
           (int)sizeof small_off - 1, 400);
    bytes_t b = {0};
    build_binary_ply(&b, false);
    mutate(mesh_read_ply, b.p, b.n, "le.ply", (int)b.n, 400);
    b.n = 0;
    build_binary_ply(&b, true);
    mutate(mesh_read_ply, b.p, b.n, "be.ply", (int)b.n, 400);
    b.n = 0;
    build_binary_stl(&b, "solid x", stl_pos, 2);
    mutate(mesh_read_stl, b.p, b.n, "small.stl", (int)b.n, 400);
    const char *ascii_ply = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
                            "property float y\nproperty float z\nproperty list uchar int n\n"
                            "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
                            "0 0 0 0\n1 0 0 1 5\n1 1 0 0\n0 1 0 2 1 1\n4 0 1 2 3\n3 3 2 1\n";
    mutate(mesh_read_ply, (const unsigned char *)ascii_ply, strlen(ascii_ply), "ascii.ply",
           (int)strlen(ascii_ply), 400);
    const char *ascii_stl = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                            "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
    mutate(mesh_read_stl, (const unsigned char *)ascii_stl, strlen(ascii_stl), "ascii.stl",
           (int)strlen(ascii_stl), 400);
    free(b.p);
}

static void mutate_file(reader_fn rd, const char *rel)
{
    size_t len;
    char *data = mt_test_read_file(mt_test_shared(rel), &len);
    assert_non_null(data);
    mutate(rd, (const unsigned char *)data, len, rel, 50, 200);
    free(data);
}

static void test_io_truncations_and_flips_assets(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED("assets/organic/spot_low_resolution.obj");
    mutate_file(mesh_read_obj, "assets/organic/spot_low_resolution.obj");
    mutate_file(mesh_read_obj, "assets/organic/blub_fish_control_mesh.obj");
    mutate_file(mesh_read_off, "assets/organic/venus.off");
    mutate_file(mesh_read_off, "assets/organic/deer_bound.off");

    /* Binary PLY and STL made from a real mesh. */
    mesh_t m;
    mt_diag_t d = {{0}};
    assert_int_equal(mesh_load(mt_test_shared("assets/organic/venus.off"), &m, &d), 0);
    char dir[1024], path[2048];
    snprintf(dir, sizeof dir, "%s", mt_test_tmpdir());
    snprintf(path, sizeof path, "%s/venus.ply", dir);
    assert_int_equal(mesh_save_ply(path, &m, &d), 0);
    size_t len;
    char *ply = mt_test_read_file(path, &len);
    assert_non_null(ply);
    mutate(mesh_read_ply, (const unsigned char *)ply, len, "venus.ply", 50, 200);
    free(ply);
    unlink(path);
    rmdir(dir);

    bytes_t b = {0};
    float *soup = malloc(sizeof(float) * 9 * m.face_count);
    assert_non_null(soup);
    for (uint32_t t = 0; t < m.face_count; t++)
        for (int c = 0; c < 3; c++)
            memcpy(soup + 9 * t + 3 * c, m.positions + 3 * m.faces[3 * t + c], 3 * sizeof(float));
    build_binary_stl(&b, "venus", soup, m.face_count);
    mutate(mesh_read_stl, b.p, b.n, "venus.stl", 50, 200);
    free(soup);
    free(b.p);
    mesh_free(&m);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_io_obj_triangle),
        cmocka_unit_test(test_io_obj_negative_indices),
        cmocka_unit_test(test_io_obj_polygon_fan),
        cmocka_unit_test(test_io_obj_corner_forms),
        cmocka_unit_test(test_io_obj_w_and_colours_ignored),
        cmocka_unit_test(test_io_obj_comments_and_ignored_statements),
        cmocka_unit_test(test_io_obj_crlf),
        cmocka_unit_test(test_io_obj_line_continuation),
        cmocka_unit_test(test_io_obj_exact_floats),
        cmocka_unit_test(test_io_obj_errors),
        cmocka_unit_test(test_io_off_basic),
        cmocka_unit_test(test_io_off_comments_and_odd_whitespace),
        cmocka_unit_test(test_io_off_colours_and_polygons),
        cmocka_unit_test(test_io_off_errors),
        cmocka_unit_test(test_io_ply_ascii),
        cmocka_unit_test(test_io_ply_binary_little_endian),
        cmocka_unit_test(test_io_ply_binary_big_endian),
        cmocka_unit_test(test_io_ply_all_scalar_types),
        cmocka_unit_test(test_io_ply_errors),
        cmocka_unit_test(test_io_stl_ascii),
        cmocka_unit_test(test_io_stl_binary),
        cmocka_unit_test(test_io_format_guess),
        cmocka_unit_test(test_io_readers_accept_null_empty),
        cmocka_unit_test(test_io_load_errors),
        cmocka_unit_test(test_io_save_round_trip_bit_exact),
        cmocka_unit_test(test_io_save_round_trip_real_mesh),
        cmocka_unit_test(test_io_save_failures_leave_no_files),
        cmocka_unit_test(test_io_assets_match_manifest),
        cmocka_unit_test(test_io_asset_positions_spot_check),
        cmocka_unit_test(test_io_truncations_and_flips_small),
        cmocka_unit_test(test_io_truncations_and_flips_assets),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
