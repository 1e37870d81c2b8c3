/* The Khronos glTF-Validator test inputs: files whose expected report says the mesh is unusable are
 * refused; none crash. */
#include "helpers.h"

#include "mesh/io.h"
#include "mesh/mesh.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define ROOT "assets/malformed/gltf-validator"

/* One error (severity 0) of a report. */
typedef struct report_error {
    char code[96];
    char pointer[160];
} report_error_t;

/* Copies the JSON string value that starts at the '"' at `s` (escapes kept
 * verbatim; good enough for codes and JSON pointers). */
static const char *copy_string(const char *s, char *out, size_t cap)
{
    size_t n = 0;
    if (*s != '"')
        return s;
    for (s++; *s && *s != '"'; s++) {
        if (*s == '\\' && s[1])
            s++;
        if (n + 1 < cap)
            out[n++] = *s;
    }
    out[n] = 0;
    return *s ? s + 1 : s;
}

static const char *skip_ws_colon(const char *s)
{
    while (*s == ' ' || *s == '\n' || *s == '\r' || *s == '\t' || *s == ':')
        s++;
    return s;
}

/* Minimal scan of a validator report: every object of "messages" is flat
 * ({"code", "message", "severity", "pointer" or "offset"}), so per "code" key
 * look for "severity" and "pointer" before the object's closing brace. */
static int report_errors(const char *json, report_error_t *errs, int cap)
{
    int n = 0;
    const char *msgs = strstr(json, "\"messages\"");
    if (!msgs)
        return 0;
    const char *end = strstr(msgs, "\"truncated\""); /* after the messages array */
    for (const char *p = strstr(msgs, "\"code\""); p && (!end || p < end);
         p = strstr(p + 1, "\"code\"")) {
        report_error_t e;
        memset(&e, 0, sizeof e);
        copy_string(skip_ws_colon(p + 6), e.code, sizeof e.code);
        /* The object ends at the first '}' outside a string ("message"
         * texts may contain braces). */
        const char *close = p;
        for (int in_str = 0; *close && (in_str || *close != '}'); close++) {
            if (in_str && *close == '\\' && close[1])
                close++;
            else if (*close == '"')
                in_str = !in_str;
        }
        if (!*close)
            close = NULL;
        const char *sev = strstr(p, "\"severity\"");
        const char *ptr = strstr(p, "\"pointer\"");
        int severity = -1;
        if (sev && (!close || sev < close))
            severity = atoi(skip_ws_colon(sev + 10));
        if (ptr && (!close || ptr < close))
            copy_string(skip_ws_colon(ptr + 9), e.pointer, sizeof e.pointer);
        if (severity == 0 && n < cap)
            errs[n++] = e;
    }
    return n;
}

static int has_suffix(const char *s, const char *suf)
{
    size_t n = strlen(s), m = strlen(suf);
    return n >= m && strcmp(s + n - m, suf) == 0;
}

/* Errors that leave no usable mesh: broken container or JSON, data that is
 * missing, too short or out of range, indices or positions in a format or
 * place that cannot be read, references to nothing. (Errors about attributes
 * morphtable ignores -- colours, joints, tangents, morph targets, materials,
 * alignment, min/max bounds -- do not make the positions and triangles
 * unusable.) */
static const char *unusable_reason(const report_error_t *e)
{
    static const char *const codes[] = {
        "INVALID_JSON",
        "IO_ERROR",
        "INVALID_URI",
        "BUFFER_BYTE_LENGTH_MISMATCH",
        "BUFFER_MISSING_GLB_DATA",
        "BUFFER_VIEW_TOO_LONG",
        "BUFFER_DATA_URI_MIME_TYPE_INVALID",
        "BUFFER_VIEW_TOO_BIG_BYTE_STRIDE",
        "ACCESSOR_TOO_LONG",
        "ACCESSOR_SMALL_BYTESTRIDE",
        "ACCESSOR_INDEX_OOB",
        "ACCESSOR_INDEX_PRIMITIVE_RESTART",
        "ACCESSOR_INVALID_FLOAT",
        "MESH_PRIMITIVE_INDICES_ACCESSOR_INVALID_FORMAT",
        "MESH_PRIMITIVE_INDICES_ACCESSOR_WITH_BYTESTRIDE",
    };
    for (size_t i = 0; i < sizeof codes / sizeof codes[0]; i++)
        if (strcmp(e->code, codes[i]) == 0)
            return codes[i];
    if (strncmp(e->code, "GLB_", 4) == 0)
        return "GLB container";
    if (strncmp(e->code, "ACCESSOR_SPARSE_", 16) == 0)
        return "sparse accessor";
    if (strcmp(e->code, "MESH_PRIMITIVE_ATTRIBUTES_ACCESSOR_INVALID_FORMAT") == 0 &&
        has_suffix(e->pointer, "/attributes/POSITION"))
        return "POSITION format";
    if (strcmp(e->code, "UNRESOLVED_REFERENCE") == 0 &&
        (has_suffix(e->pointer, "/bufferView") || has_suffix(e->pointer, "/buffer") ||
         has_suffix(e->pointer, "/indices") || has_suffix(e->pointer, "/attributes/POSITION")))
        return "dangling reference";
    if (strcmp(e->code, "VALUE_NOT_IN_RANGE") == 0 && has_suffix(e->pointer, "/byteLength"))
        return "byteLength";
    if (strcmp(e->code, "VALUE_MULTIPLE_OF") == 0 && has_suffix(e->pointer, "/byteStride"))
        return "byteStride";
    if (strcmp(e->code, "TYPE_MISMATCH") == 0 && e->pointer[0] == 0)
        return "root is not an object";
    return NULL;
}

typedef struct tally {
    int files, refused_required, refused_other, loaded;
} tally_t;

static void check_file(const char *path, tally_t *t)
{
    char rpath[1100];
    snprintf(rpath, sizeof rpath, "%s.report.json", path);
    size_t rlen = 0, len = 0;
    char *report = mt_test_read_file(rpath, &rlen);
    if (!report)
        fail_msg("%s: no sibling report %s", path, rpath);
    report_error_t errs[64];
    int nerr = report_errors(report, errs, 64);
    const char *must_refuse = NULL;
    const char *code = NULL;
    for (int i = 0; i < nerr && !must_refuse; i++) {
        must_refuse = unusable_reason(&errs[i]);
        code = errs[i].code;
    }

    char *data = mt_test_read_file(path, &len);
    assert_non_null(data);
    char dir[1024];
    snprintf(dir, sizeof dir, "%s", path);
    *strrchr(dir, '/') = 0;
    mesh_t m;
    mt_diag_t d;
    memset(&d, 0, sizeof d);
    int binary = has_suffix(path, ".glb");
    int err =
        binary ? mesh_read_glb(data, len, dir, &m, &d) : mesh_read_gltf(data, len, dir, &m, &d);
    t->files++;
    if (err == 0) {
        char why[256];
        if (mesh_validate(&m, why, sizeof why) != 0)
            fail_msg("%s: loaded an invalid mesh: %s", path, why);
        if (must_refuse)
            fail_msg("%s: report has %s (%s) but the file loaded (%u vertices, %u triangles)", path,
                     code, must_refuse, m.vertex_count, m.face_count);
        printf("LOADED   %-52s %u vertices, %u triangles (%d report errors)\n", path + 10,
               m.vertex_count, m.face_count, nerr);
        mesh_free(&m);
        t->loaded++;
    } else {
        if (!d.msg[0] || strchr(d.msg, '\n'))
            fail_msg("%s: failed (%s) without a one-line message", path, mt_err_name(err));
        assert_null(m.positions);
        printf("REFUSED  %-52s %s%s%s: %s\n", path + 10, must_refuse ? "[required: " : "",
               must_refuse ? code : "", must_refuse ? "]" : "", d.msg);
        if (must_refuse)
            t->refused_required++;
        else
            t->refused_other++;
    }
    free(data);
    free(report);
}

static void walk(const char *dir, tally_t *t)
{
    struct dirent **names = NULL;
    int n = scandir(dir, &names, NULL, alphasort); /* sorted: stable output */
    assert_true(n >= 0);
    for (int i = 0; i < n; i++) {
        const char *nm = names[i]->d_name;
        if (nm[0] == '.') {
            free(names[i]);
            continue;
        }
        char path[1024];
        snprintf(path, sizeof path, "%s/%s", dir, nm);
        struct stat st;
        if (stat(path, &st) == 0 && S_ISDIR(st.st_mode))
            walk(path, t);
        else if (has_suffix(nm, ".gltf") || has_suffix(nm, ".glb"))
            check_file(path, t);
        free(names[i]);
    }
    free(names);
}

static void test_gltf_malformed_validator_inputs(void **state)
{
    (void)state;
    MT_REQUIRE_SHARED(ROOT);
    tally_t t = {0, 0, 0, 0};
    walk(mt_test_shared(ROOT), &t);
    printf("%d files: %d refused as required by their report, %d refused otherwise, %d loaded\n",
           t.files, t.refused_required, t.refused_other, t.loaded);
    assert_true(t.files >= 100);
}

static void test_gltf_malformed_report_scan(void **state)
{
    (void)state;
    const char *r =
        "{\"issues\":{\"messages\":[{\"code\":\"A\",\"severity\":1,\"pointer\":\"/x\"},"
        "{\"code\":\"ACCESSOR_INDEX_OOB\",\"message\":\"m {x} \\\"q}\",\"severity\":0,"
        "\"pointer\":\"/meshes/0/primitives/0/indices\"},{\"code\":\"B\",\"severity\":0,"
        "\"offset\":4}],\"truncated\":false},\"info\":{\"code\":\"not a message\"}}";
    report_error_t e[4];
    assert_int_equal(report_errors(r, e, 4), 2);
    assert_string_equal(e[0].code, "ACCESSOR_INDEX_OOB");
    assert_string_equal(e[0].pointer, "/meshes/0/primitives/0/indices");
    assert_non_null(unusable_reason(&e[0]));
    assert_string_equal(e[1].code, "B");
    assert_null(unusable_reason(&e[1]));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gltf_malformed_report_scan),
        cmocka_unit_test(test_gltf_malformed_validator_inputs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
