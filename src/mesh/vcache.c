/* Tipsify triangle reordering for the vertex cache (Sander, Nehab & Barczak 2007). */
#include "mesh/vcache.h"

#include "core/error.h"

#include <stdlib.h>
#include <string.h>

int mesh_vcache_order(const uint32_t *faces, uint32_t nf, uint32_t nv, uint32_t cache_size, uint32_t *order)
{
    if ((nf && (!faces || !order)) || cache_size == 0 || cache_size > INT32_MAX / 4)
        return MT_ERR_INVALID;
    size_t n3 = 3 * (size_t)nf;
    for (size_t i = 0; i < n3; i++)
        if (faces[i] >= nv)
            return MT_ERR_INVALID;
    if (nf == 0)
        return 0;
    uint32_t *off = calloc((size_t)nv + 1, sizeof *off), *adj = malloc(sizeof *adj * n3);
    uint32_t *live = malloc(sizeof *live * (nv ? nv : 1)), *dead = malloc(sizeof *dead * n3);
    int64_t *stamp = calloc(nv ? nv : 1, sizeof *stamp);
    uint8_t *emitted = calloc(nf, 1);
    uint32_t *cand = NULL;
    int err = off && adj && live && dead && stamp && emitted ? 0 : MT_ERR_NOMEM;
    uint32_t max_deg = 0;
    if (!err) {
        /* Vertex -> triangles (A in the paper) and live triangle counts (L). */
        for (size_t i = 0; i < n3; i++)
            off[faces[i] + 1]++;
        for (uint32_t v = 0; v < nv; v++) {
            live[v] = off[v + 1];
            max_deg = live[v] > max_deg ? live[v] : max_deg;
            off[v + 1] += off[v];
        }
        for (size_t i = 0; i < n3; i++)
            adj[off[faces[i]] + --live[faces[i]]] = (uint32_t)(i / 3);
        for (uint32_t v = 0; v < nv; v++)
            live[v] = off[v + 1] - off[v];
        cand = malloc(sizeof *cand * 3 * (size_t)(max_deg ? max_deg : 1));
        err = cand ? 0 : MT_ERR_NOMEM;
    }
    if (err)
        goto out;
    const int64_t k = cache_size;
    int64_t time = k + 1;       /* s: the cache's clock */
    uint32_t emitted_count = 0, dead_top = 0, cursor = 0;
    int64_t fan = faces[0];     /* f: the vertex fanned around */
    while (fan >= 0) {
        uint32_t nc = 0;
        for (uint32_t j = off[fan]; j < off[fan + 1]; j++) {
            uint32_t t = adj[j];
            if (emitted[t])
                continue;
            emitted[t] = 1;
            order[emitted_count++] = t;
            for (int c = 0; c < 3; c++) {
                uint32_t v = faces[3 * (size_t)t + c];
                dead[dead_top++] = v;
                cand[nc++] = v;
                live[v]--;
                if (time - stamp[v] > k) /* not in the cache: it enters now */
                    stamp[v] = time++;
            }
        }
        /* The next fan: the candidate still in the cache after its own
         * triangles would enter (s − C + 2L <= k) that entered earliest;
         * else the most recent dead end; else the next vertex in input
         * order with live triangles. */
        int64_t best = -1, best_p = -1;
        for (uint32_t q = 0; q < nc; q++) {
            uint32_t v = cand[q];
            if (!live[v])
                continue;
            int64_t p = time - stamp[v] + 2 * (int64_t)live[v] <= k ? time - stamp[v] : 0;
            if (p > best_p) {
                best_p = p;
                best = v;
            }
        }
        while (best < 0 && dead_top > 0) {
            uint32_t v = dead[--dead_top];
            if (live[v])
                best = v;
        }
        while (best < 0 && cursor < nv) {
            if (live[cursor])
                best = cursor;
            cursor++;
        }
        fan = best;
    }
    (void)emitted_count; /* == nf: every triangle has a vertex that is fanned while it is live */
out:
    free(off);
    free(adj);
    free(live);
    free(dead);
    free(stamp);
    free(emitted);
    free(cand);
    return err;
}

double mesh_vcache_miss_ratio(const uint32_t *faces, uint32_t nf, uint32_t nv, uint32_t cache_size)
{
    if (!nf || !cache_size)
        return 0.0;
    /* A FIFO of cache_size entries holds the last cache_size vertices that
     * missed: the one that entered as miss e is in it while misses − e <= size. */
    int64_t *entered = malloc(sizeof *entered * (nv ? nv : 1));
    if (!entered)
        return -1.0;
    for (uint32_t v = 0; v < nv; v++)
        entered[v] = INT64_MIN / 2;
    int64_t misses = 0;
    for (size_t i = 0; i < 3 * (size_t)nf; i++) {
        uint32_t v = faces[i];
        if (v >= nv)
            continue;
        if (misses - entered[v] > (int64_t)cache_size) {
            entered[v] = misses;
            misses++;
        }
    }
    free(entered);
    return (double)misses / nf;
}
