/* Partition cache files: little-endian binary layout, FNV-1a checksums, atomic writes. */
#include "mesh/partition_cache.h"

#include "core/atomic_file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/*
 * Layout (all little-endian uint32 unless noted):
 *   "MTPC" | format version | method | algorithm version | key (u64) | welded_count
 *   then per result (k = 5..9, then auto with k = 0):
 *     k | node_count | part_count | adjacency_count | rule_merges[3]
 *     part_of_vertex[welded_count] | adjacency[2*adjacency_count]
 *     part_curvature[part_count] (f64) | part_area[part_count] (f64)
 *   edit count, then per edit: kind | k | count | v[count]
 *   checksum (u64): FNV-1a of every byte before it.
 * Format 1 (the thesis method only, no auto, no edits) is stale: recomputed.
 * The host is assumed little-endian (x86-64, arm64); a big-endian host would
 * see a bad checksum and recompute, never misread.
 */
#define CACHE_MAGIC "MTPC"
#define CACHE_FORMAT 2u

static uint64_t fnv1a(uint64_t h, const void *data, size_t len)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < len; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

#define FNV_OFFSET 0xcbf29ce484222325ull

uint64_t partition_cache_key(const mesh_t *m, uint32_t method, uint32_t version, uint64_t params)
{
    uint32_t head[5] = {m->vertex_count, m->face_count, CACHE_FORMAT, method, version};
    uint64_t h = fnv1a(FNV_OFFSET, head, sizeof head);
    h = fnv1a(h, &params, sizeof params);
    h = fnv1a(h, m->positions, sizeof(float) * 3 * (size_t)m->vertex_count);
    return fnv1a(h, m->faces, sizeof(uint32_t) * 3 * (size_t)m->face_count);
}

int partition_cache_path(char *buf, size_t len, const char *dir, uint64_t key)
{
    char base[4096];
    const char *xdg = getenv("XDG_CACHE_HOME"), *home = getenv("HOME");
    int n;
    if (dir)
        n = snprintf(base, sizeof base, "%s", dir);
    else if (xdg && xdg[0] == '/')
        n = snprintf(base, sizeof base, "%s/morphtable", xdg);
    else if (home && home[0] == '/')
        n = snprintf(base, sizeof base, "%s/.cache/morphtable", home);
    else
        return MT_ERR_NOENT;
    if (n < 0 || (size_t)n >= sizeof base)
        return MT_ERR_RANGE;
    n = snprintf(buf, len, "%s/partition-%016llx.bin", base, (unsigned long long)key);
    return n < 0 || (size_t)n >= len ? MT_ERR_RANGE : 0;
}

/* A bounded reader over the file's bytes. */
typedef struct reader {
    const unsigned char *p;
    size_t len, pos;
    bool bad;
} reader_t;

static void take(reader_t *r, void *dst, size_t n)
{
    if (r->bad || n > r->len - r->pos) {
        r->bad = true;
        memset(dst, 0, n);
        return;
    }
    memcpy(dst, r->p + r->pos, n);
    r->pos += n;
}

static uint32_t take_u32(reader_t *r)
{
    uint32_t v;
    take(r, &v, sizeof v);
    return v;
}

static void results_free(partition_result_t out[PARTITION_CACHE_RESULTS])
{
    for (int i = 0; i < PARTITION_CACHE_RESULTS; i++)
        partition_result_free(&out[i]);
}

/* The k stored in slot i: 5..9, then auto. */
static uint32_t slot_k(int i) { return i < PARTITION_K_COUNT ? (uint32_t)(PARTITION_K_MIN + i) : PARTITION_K_AUTO; }

static int parse(reader_t *r, uint64_t key, uint32_t method, uint32_t version, uint32_t welded_count,
                 partition_result_t out[PARTITION_CACHE_RESULTS], partition_edits_t *edits, mt_diag_t *d)
{
    char magic[4];
    take(r, magic, 4);
    if (r->bad || memcmp(magic, CACHE_MAGIC, 4) != 0)
        return mt_diag_set(d, MT_ERR_FORMAT, "not a morphtable partition cache (bad magic)");
    uint32_t format = take_u32(r);
    if (!r->bad && format != CACHE_FORMAT)
        return mt_diag_set(d, MT_ERR_STALE, "written by format %u, this is %u", format, CACHE_FORMAT);
    uint32_t file_method = take_u32(r), algo = take_u32(r);
    uint64_t file_key;
    take(r, &file_key, sizeof file_key);
    uint32_t n = take_u32(r);
    if (r->bad)
        return mt_diag_set(d, MT_ERR_FORMAT, "truncated header");
    if (file_method != method || algo != version)
        return mt_diag_set(d, MT_ERR_STALE, "written by method %u / algorithm %u, this is %u / %u", file_method,
                           algo, method, version);
    if (file_key != key || n != welded_count)
        return mt_diag_set(d, MT_ERR_STALE, "belongs to another mesh");

    for (int i = 0; i < PARTITION_CACHE_RESULTS; i++) {
        partition_result_t *res = &out[i];
        res->k = take_u32(r);
        res->node_count = take_u32(r);
        res->part_count = take_u32(r);
        res->adjacency_count = take_u32(r);
        for (int j = 0; j < 3; j++)
            res->rule_merges[j] = take_u32(r);
        res->vertex_count = n;
        if (r->bad)
            return mt_diag_set(d, MT_ERR_FORMAT, "truncated in the header of k=%u", slot_k(i));
        /* The salient method's parts may outnumber its patches after edits,
         * so only the vertex count bounds the node count. */
        if (res->k != slot_k(i) || res->part_count > n || res->node_count > n)
            return mt_diag_set(d, MT_ERR_FORMAT, "inconsistent counts for k=%u", slot_k(i));
        /* The remaining bytes bound every array before it is allocated. */
        size_t need = sizeof(uint32_t) * ((size_t)n + 2 * (size_t)res->adjacency_count) +
                      sizeof(double) * 2 * (size_t)res->part_count;
        if (res->adjacency_count > (uint32_t)MESH_MAX_FACES || need > r->len - r->pos)
            return mt_diag_set(d, MT_ERR_FORMAT, "truncated in the data of k=%u", res->k);
        res->part_of_vertex = malloc(sizeof(uint32_t) * (n ? n : 1));
        res->adjacency = malloc(sizeof(uint32_t) * 2 * (res->adjacency_count ? res->adjacency_count : 1));
        res->part_curvature = malloc(sizeof(double) * (res->part_count ? res->part_count : 1));
        res->part_area = malloc(sizeof(double) * (res->part_count ? res->part_count : 1));
        if (!res->part_of_vertex || !res->adjacency || !res->part_curvature || !res->part_area)
            return mt_diag_set(d, MT_ERR_NOMEM, "out of memory reading k=%u", res->k);
        take(r, res->part_of_vertex, sizeof(uint32_t) * n);
        take(r, res->adjacency, sizeof(uint32_t) * 2 * res->adjacency_count);
        take(r, res->part_curvature, sizeof(double) * res->part_count);
        take(r, res->part_area, sizeof(double) * res->part_count);
        for (uint32_t v = 0; v < n; v++)
            if (res->part_of_vertex[v] >= res->part_count && res->part_of_vertex[v] != MESH_NONE)
                return mt_diag_set(d, MT_ERR_FORMAT, "k=%u: vertex %u has part %u of %u", res->k, v,
                                   res->part_of_vertex[v], res->part_count);
        for (uint32_t a = 0; a < res->adjacency_count; a++) {
            uint32_t x = res->adjacency[2 * a], y = res->adjacency[2 * a + 1];
            if (x >= y || y >= res->part_count)
                return mt_diag_set(d, MT_ERR_FORMAT, "k=%u: bad adjacency pair %u", res->k, a);
        }
    }
    uint32_t ne = take_u32(r);
    if (r->bad || ne > PARTITION_EDIT_MAX_EDITS)
        return mt_diag_set(d, MT_ERR_FORMAT, "bad edit count");
    for (uint32_t i = 0; i < ne; i++) {
        partition_edit_t e = {0};
        e.kind = take_u32(r);
        e.k = take_u32(r);
        e.count = take_u32(r);
        if (r->bad || e.count > PARTITION_EDIT_MAX_STROKE)
            return mt_diag_set(d, MT_ERR_FORMAT, "edit %u: truncated or too long", i);
        for (uint32_t j = 0; j < e.count; j++)
            e.v[j] = take_u32(r);
        mt_diag_t ed = {{0}};
        if (r->bad)
            return mt_diag_set(d, MT_ERR_FORMAT, "edit %u: truncated", i);
        if (partition_edit_validate(&e, n, &ed))
            return mt_diag_set(d, MT_ERR_FORMAT, "edit %u: %s", i, ed.msg);
        if (edits && partition_edits_push(edits, &e))
            return mt_diag_set(d, MT_ERR_NOMEM, "out of memory reading edit %u", i);
    }
    size_t body = r->pos;
    uint64_t sum;
    take(r, &sum, sizeof sum);
    if (r->bad || r->pos != r->len)
        return mt_diag_set(d, MT_ERR_FORMAT, "bad length");
    if (fnv1a(FNV_OFFSET, r->p, body) != sum)
        return mt_diag_set(d, MT_ERR_FORMAT, "checksum mismatch");
    return 0;
}

int partition_cache_load(const char *path, uint64_t key, uint32_t method, uint32_t version, uint32_t welded_count,
                         partition_result_t out[PARTITION_CACHE_RESULTS], partition_edits_t *edits, mt_diag_t *d)
{
    memset(out, 0, sizeof(partition_result_t) * PARTITION_CACHE_RESULTS);
    if (edits)
        memset(edits, 0, sizeof *edits);
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0)
        return mt_diag_set(d, errno == ENOENT ? MT_ERR_NOENT : MT_ERR_IO, "%s: %s", path, strerror(errno));
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || st.st_size > (off_t)1 << 31) {
        close(fd);
        return mt_diag_set(d, MT_ERR_FORMAT, "%s: not a regular cache file", path);
    }
    size_t len = (size_t)st.st_size;
    unsigned char *buf = malloc(len ? len : 1);
    if (!buf) {
        close(fd);
        return mt_diag_set(d, MT_ERR_NOMEM, "%s: out of memory", path);
    }
    size_t got = 0;
    while (got < len) {
        ssize_t k = read(fd, buf + got, len - got);
        if (k <= 0) {
            if (k < 0 && errno == EINTR)
                continue;
            break;
        }
        got += (size_t)k;
    }
    close(fd);
    reader_t r = {buf, got, 0, false};
    int err = got == len ? parse(&r, key, method, version, welded_count, out, edits, d)
                         : mt_diag_set(d, MT_ERR_IO, "short read");
    free(buf);
    if (err) {
        results_free(out);
        partition_edits_free(edits);
        mt_diag_prefix(d, path);
    }
    return err;
}

/* Writer that keeps the running checksum. */
typedef struct writer {
    FILE *f;
    uint64_t sum;
    bool bad;
} writer_t;

static void put(writer_t *w, const void *p, size_t n)
{
    if (n == 0 || w->bad)
        return;
    w->sum = fnv1a(w->sum, p, n);
    if (fwrite(p, 1, n, w->f) != n)
        w->bad = true;
}

static void put_u32(writer_t *w, uint32_t v) { put(w, &v, sizeof v); }

int partition_cache_save(const char *path, uint64_t key, uint32_t method, uint32_t version, uint32_t welded_count,
                         const partition_result_t r[PARTITION_CACHE_RESULTS], const partition_edits_t *edits,
                         mt_diag_t *d)
{
    if (mt_make_parent_dirs(path, 0700, d))
        return MT_ERR_IO;
    atomic_file_t af;
    int err = atomic_file_open(&af, path, d);
    if (err)
        return err;
    writer_t w = {af.f, FNV_OFFSET, false};
    put(&w, CACHE_MAGIC, 4);
    put_u32(&w, CACHE_FORMAT);
    put_u32(&w, method);
    put_u32(&w, version);
    put(&w, &key, sizeof key);
    put_u32(&w, welded_count);
    for (int i = 0; i < PARTITION_CACHE_RESULTS; i++) {
        const partition_result_t *res = &r[i];
        put_u32(&w, res->k);
        put_u32(&w, res->node_count);
        put_u32(&w, res->part_count);
        put_u32(&w, res->adjacency_count);
        for (int j = 0; j < 3; j++)
            put_u32(&w, res->rule_merges[j]);
        put(&w, res->part_of_vertex, sizeof(uint32_t) * welded_count);
        put(&w, res->adjacency, sizeof(uint32_t) * 2 * res->adjacency_count);
        put(&w, res->part_curvature, sizeof(double) * res->part_count);
        put(&w, res->part_area, sizeof(double) * res->part_count);
    }
    uint32_t ne = edits ? edits->count : 0;
    put_u32(&w, ne);
    for (uint32_t i = 0; i < ne; i++) {
        const partition_edit_t *e = &edits->e[i];
        put_u32(&w, e->kind);
        put_u32(&w, e->k);
        put_u32(&w, e->count);
        put(&w, e->v, sizeof(uint32_t) * e->count);
    }
    uint64_t sum = w.sum;
    put(&w, &sum, sizeof sum);
    if (w.bad) {
        atomic_file_abort(&af);
        return mt_diag_set(d, MT_ERR_IO, "%s: cannot write the cache", path);
    }
    return atomic_file_commit(&af, d);
}
