/* Shared cmocka test helpers. */
#include "helpers.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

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
