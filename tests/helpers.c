/* Shared cmocka test helpers. */
#include "helpers.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

const char *mt_test_shared(const char *rel)
{
    static char buf[4096];
    snprintf(buf, sizeof buf, "../shared/%s", rel);
    return buf;
}

int mt_test_have_shared(const char *rel)
{
    struct stat st;
    if (stat(mt_test_shared(rel), &st) == 0)
        return 1;
    fprintf(stderr, "SKIP: ../shared/%s is absent (tests that need ../shared are skipped)\n", rel);
    return 0;
}

const char *mt_test_tmpdir(void)
{
    static char buf[4096];
    const char *t = getenv("TMPDIR");
    snprintf(buf, sizeof buf, "%s/morphtable-test-XXXXXX", t && *t ? t : "/tmp");
    if (!mkdtemp(buf))
        fail_msg("mkdtemp failed for %s", buf);
    return buf;
}

const char *mt_test_short_tmpdir(void)
{
    static char buf[64];
    snprintf(buf, sizeof buf, "/tmp/mt-XXXXXX");
    if (!mkdtemp(buf))
        fail_msg("mkdtemp failed for %s", buf);
    return buf;
}

const char *mt_test_join(const char *dir, const char *name)
{
    static char buf[4][4200];
    static int k;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/%s", dir, name);
    return buf[k];
}

void mt_test_write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    if (!f)
        fail_msg("cannot create %s", path);
    fputs(text, f);
    if (fclose(f) != 0)
        fail_msg("cannot write %s", path);
}

int mt_test_bind_socket(const char *path)
{
    int s = socket(AF_UNIX, SOCK_STREAM, 0);
    struct sockaddr_un a = {.sun_family = AF_UNIX};
    if (s < 0 || strlen(path) >= sizeof a.sun_path)
        fail_msg("cannot make a socket at %s", path);
    memcpy(a.sun_path, path, strlen(path) + 1);
    if (bind(s, (struct sockaddr *)&a, sizeof a) != 0)
        fail_msg("cannot bind a socket at %s", path);
    return s;
}

int mt_test_remove_tree(const char *dir)
{
    char cmd[4200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

char *mt_test_read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    if (fseek(f, 0, SEEK_END) != 0) {
        fclose(f);
        return NULL;
    }
    long n = ftell(f);
    rewind(f);
    if (n < 0) {
        fclose(f);
        return NULL;
    }
    char *buf = malloc((size_t)n + 1);
    if (!buf || fread(buf, 1, (size_t)n, f) != (size_t)n) {
        free(buf);
        fclose(f);
        return NULL;
    }
    buf[n] = 0;
    fclose(f);
    *len = (size_t)n;
    return buf;
}

const char *mt_test_bin(void)
{
    const char *b = getenv("MORPHTABLE_BIN");
    assert_non_null(b);
    return b;
}

static mt_test_run_t run_in(const char *dir, unsigned timeout_s, const char *args)
{
    mt_test_run_t r = {0};
    snprintf(r.dir, sizeof r.dir, "%s", dir);
    char cmd[16384], limit[64] = "";
    if (timeout_s)
        snprintf(limit, sizeof limit, "timeout -k 5 %u ", timeout_s);
    snprintf(cmd, sizeof cmd, "cd '%s' && %s'%s' %s >out.txt 2>err.txt", r.dir, limit, mt_test_bin(), args);
    int s = system(cmd);
    r.status = WIFEXITED(s) ? WEXITSTATUS(s) : -1;
    char p[4200];
    snprintf(p, sizeof p, "%s/out.txt", r.dir);
    r.out = mt_test_read_file(p, &r.out_len);
    snprintf(p, sizeof p, "%s/err.txt", r.dir);
    r.err = mt_test_read_file(p, &r.err_len);
    assert_non_null(r.out);
    assert_non_null(r.err);
    return r;
}

mt_test_run_t mt_test_run(const char *args)
{
    return run_in(mt_test_tmpdir(), 0, args);
}

mt_test_run_t mt_test_run_in(const char *dir, unsigned timeout_s, const char *args)
{
    mt_test_run_t r = run_in(dir, timeout_s, args);
    r.keep_dir = 1;
    return r;
}

void mt_test_run_free(mt_test_run_t *r)
{
    free(r->out);
    free(r->err);
    if (r->keep_dir)
        return;
    char cmd[4200];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", r->dir);
    if (system(cmd) != 0)
        fprintf(stderr, "could not remove %s\n", r->dir);
}

int mt_test_count_lines(const char *s)
{
    int n = 0;
    for (; *s; s++)
        n += *s == '\n';
    return n;
}

uint32_t mt_test_grid(uint32_t nx, uint32_t ny, float sx, float sy, float ox, float *pos,
                      uint32_t *faces, uint32_t base)
{
    for (uint32_t j = 0; j <= ny; j++)
        for (uint32_t i = 0; i <= nx; i++) {
            float *p = pos + 3 * (j * (nx + 1) + i);
            p[0] = ox + sx * (float)i;
            p[1] = sy * (float)j;
            p[2] = 0.0f;
        }
    uint32_t f = 0;
    for (uint32_t j = 0; j < ny; j++)
        for (uint32_t i = 0; i < nx; i++) {
            uint32_t a = base + j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
            uint32_t *q = faces + 6 * f++;
            q[0] = a, q[1] = b, q[2] = d;
            q[3] = a, q[4] = d, q[5] = c;
        }
    return 2 * f;
}

uint64_t mt_test_hash(const void *p, size_t n, uint64_t h)
{
    const uint8_t *b = p;
    for (size_t i = 0; i < n; i++)
        h = (h ^ b[i]) * 1099511628211ull;
    return h;
}

const char *mt_test_tools_dir(void)
{
    static char buf[4096];
    const char *t = getenv("MORPHTABLE_TEST_TOOLS"), *x = getenv("XDG_CACHE_HOME"), *h = getenv("HOME");
    if (t && *t)
        snprintf(buf, sizeof buf, "%s", t);
    else if (x && *x)
        snprintf(buf, sizeof buf, "%s/morphtable-test-tools", x);
    else
        snprintf(buf, sizeof buf, "%s/.cache/morphtable-test-tools", h ? h : "");
    return buf;
}

const char *mt_test_json_key(const char *json, const char *key)
{
    char k[128];
    snprintf(k, sizeof k, "\"%s\":", key);
    const char *p = strstr(json, k);
    if (!p)
        fail_msg("no key '%s' in the report", key);
    return p + strlen(k);
}

void mt_test_json_floats(const char *p, float *out, int n)
{
    assert_int_equal(*p, '[');
    p++;
    for (int i = 0; i < n; i++) {
        char *end;
        out[i] = strtof(p, &end);
        assert_true(end != p);
        p = end + 1;
    }
}
