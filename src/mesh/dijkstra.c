/* Bounded multi-source Dijkstra over a CSR graph with a lazy-deletion 4-ary heap (see dijkstra.h for why this heap). */
#include "mesh/dijkstra.h"

#include "core/error.h"
#include "core/sort.h"

#include <stdlib.h>
#include <string.h>

/* ---- the heap ------------------------------------------------------------ */

/* By distance only. Breaking ties by id in the heap made the geodesic sums
 * ~40% slower (instruction counts under callgrind on hand_lowres.obj, every
 * source): each of the three comparisons per level grows from one to five
 * instructions. Only a search cut at max_settled needs ties ordered, and
 * only at the cut, so search() sorts that last group instead. */
static inline bool entry_less(dijkstra_entry_t a, dijkstra_entry_t b)
{
    return a.key < b.key;
}

/* The queue as the search holds it: in locals, so that the stores into
 * dist[] (the project builds with -fno-strict-aliasing) do not force the
 * heap's pointer and count back to memory on every relaxation. */
typedef struct heap {
    dijkstra_entry_t *h;
    size_t count, cap;
} heap_t;

static int heap_grow(heap_t *q, size_t need)
{
    size_t cap = q->cap ? q->cap : 256;
    while (cap < need)
        cap *= 2;
    dijkstra_entry_t *h = realloc(q->h, sizeof *h * cap);
    if (!h)
        return MT_ERR_NOMEM;
    q->h = h;
    q->cap = cap;
    return 0;
}

static inline int heap_push(heap_t *q, double key, uint32_t id)
{
    if (q->count == q->cap && heap_grow(q, q->count + 1))
        return MT_ERR_NOMEM;
    dijkstra_entry_t *h = q->h, e = {key, id};
    size_t i = q->count++;
    while (i > 0) {
        size_t p = (i - 1) / 4;
        if (!entry_less(e, h[p]))
            break;
        h[i] = h[p];
        i = p;
    }
    h[i] = e;
    return 0;
}

/* Floyd's pop: the hole left by the root walks down to a leaf along the
 * smallest children (3 comparisons per level, none against the moved
 * entry), then the last entry sifts up from there -- it usually belongs
 * near the bottom, so this beats the textbook sift-down. */
static inline __attribute__((always_inline)) dijkstra_entry_t heap_pop(heap_t *q)
{
    dijkstra_entry_t *h = q->h, top = h[0];
    size_t m = --q->count;
    if (m == 0)
        return top;
    dijkstra_entry_t last = h[m];
    size_t i = 0, c = 1;
    while (c + 3 < m) {
        size_t a = c + entry_less(h[c + 1], h[c]);
        size_t b = c + 2 + entry_less(h[c + 3], h[c + 2]);
        c = entry_less(h[b], h[a]) ? b : a;
        h[i] = h[c];
        i = c;
        c = 4 * i + 1;
    }
    if (c < m) {
        size_t best = c;
        for (size_t k = c + 1; k < m; k++)
            if (entry_less(h[k], h[best]))
                best = k;
        h[i] = h[best];
        i = best;
    }
    while (i > 0) {
        size_t p = (i - 1) / 4;
        if (!entry_less(last, h[p]))
            break;
        h[i] = h[p];
        i = p;
    }
    h[i] = last;
    return top;
}

/* ---- workspace ------------------------------------------------------------ */

int dijkstra_reserve(dijkstra_t *ws, uint32_t vertices, size_t heap_entries)
{
    if (!ws)
        return MT_ERR_INVALID;
    if (vertices > ws->capacity) {
        double *dist = realloc(ws->dist, sizeof *dist * vertices);
        if (!dist)
            return MT_ERR_NOMEM;
        ws->dist = dist;
        uint32_t *settled = realloc(ws->settled, sizeof *settled * vertices);
        if (!settled)
            return MT_ERR_NOMEM; /* dist is larger, which is harmless */
        ws->settled = settled;
        for (uint32_t v = ws->capacity; v < vertices; v++)
            dist[v] = INFINITY;
        ws->capacity = vertices;
    }
    if (heap_entries > ws->heap_cap) {
        heap_t q = {ws->heap, 0, ws->heap_cap};
        int err = heap_grow(&q, heap_entries);
        ws->heap = q.h;
        ws->heap_cap = q.cap;
        return err;
    }
    return 0;
}

void dijkstra_free(dijkstra_t *ws)
{
    if (!ws)
        return;
    free(ws->dist);
    free(ws->settled);
    free(ws->heap);
    memset(ws, 0, sizeof *ws);
}

static void clear(dijkstra_t *ws)
{
    for (uint32_t i = 0; i < ws->settled_count; i++)
        ws->dist[ws->settled[i]] = INFINITY;
    ws->settled_count = 0;
}

/* ---- the search ------------------------------------------------------------ */

/* A search cut at max_settled: the vertices tied with the last one (same
 * distance) that are still queued are settled too, then that tie group --
 * the tail of the settled list -- is sorted by id and cut back to
 * max_settled, so the k nearest keep the lower ids (dijkstra.h). Returns
 * the settled count. */
static uint32_t cut_ties(dijkstra_t *ws, heap_t *q, uint32_t count)
{
    double *dist = ws->dist, d = dist[ws->settled[count - 1]];
    uint32_t *settled = ws->settled, max = count;
    while (q->count && q->h[0].key == d) {
        dijkstra_entry_t e = heap_pop(q);
        if (e.key == dist[e.id] && count < ws->capacity)
            settled[count++] = e.id; /* live (a stale entry's key is above dist) */
    }
    if (count == max)
        return count;
    uint32_t first = max - 1;
    while (first > 0 && dist[settled[first - 1]] == d)
        first--;
    qsort(settled + first, count - first, sizeof *settled, sort_cmp_u32);
    for (uint32_t i = max; i < count; i++)
        dist[settled[i]] = INFINITY;
    return max;
}

/* The kernel, inlined into one copy per kind of length and of bounds, so
 * that the hot loop of the geodesic sums (precomputed lengths, no bounds)
 * carries no position lookups and no bound tests. The sources are queued
 * in `q`. */
static inline __attribute__((always_inline)) int search(dijkstra_t *ws, heap_t *q,
                                                        const dijkstra_graph_t *g,
                                                        const dijkstra_bounds_t *b, bool have_len,
                                                        bool bounded)
{
    const uint32_t *offset = g->offset, *adj = g->adj, *rep = g->rep;
    const double *len = g->len, *below = b->below, radius = b->radius;
    const float *pos = g->positions;
    double *dist = ws->dist;
    uint32_t *settled = ws->settled, count = 0, max_settled = b->max_settled;
    int err = 0;
    while (q->count) {
        dijkstra_entry_t e = heap_pop(q);
        if (e.key > dist[e.id])
            continue; /* stale: the vertex was reached again, closer */
        settled[count++] = e.id;
        if (bounded && count == max_settled) {
            count = cut_ties(ws, q, count);
            break;
        }
        const float *pu = have_len ? NULL : pos + 3 * (size_t)(rep ? rep[e.id] : e.id);
        for (uint32_t a = offset[e.id]; a < offset[e.id + 1]; a++) {
            uint32_t v = adj[a];
            double l = have_len ? len[a]
                                : dijkstra_length(pu, pos + 3 * (size_t)(rep ? rep[v] : v));
            double nd = e.key + l;
            if (!(nd < dist[v]))
                continue; /* also skips NaN lengths */
            if (bounded && (nd > radius || (below && !(nd < below[v]))))
                continue;
            dist[v] = nd;
            if ((err = heap_push(q, nd, v))) {
                dist[v] = INFINITY; /* in no list: the clean-up below would miss it */
                break;
            }
        }
        if (err)
            break;
    }
    ws->settled_count = count;
    return err;
}

int dijkstra_run(dijkstra_t *ws, const dijkstra_graph_t *g, const uint32_t *sources,
                 uint32_t source_count, const dijkstra_bounds_t *bounds)
{
    if (!ws)
        return MT_ERR_INVALID;
    clear(ws);
    if (!g || (g->n && (!g->offset || !g->adj || (!g->len && !g->positions))) ||
        (source_count && !sources))
        return MT_ERR_INVALID;
    dijkstra_bounds_t b = bounds ? *bounds : DIJKSTRA_UNBOUNDED;
    if (!(b.radius >= 0.0))
        return MT_ERR_INVALID;
    int err = dijkstra_reserve(ws, g->n, (size_t)source_count + 1);
    if (err)
        return err;
    heap_t q = {ws->heap, 0, ws->heap_cap};
    for (uint32_t i = 0; i < source_count && !err; i++) {
        uint32_t s = sources[i];
        if (s >= g->n) {
            err = MT_ERR_RANGE;
        } else if (ws->dist[s] != 0.0 && (!b.below || 0.0 < b.below[s])) {
            ws->dist[s] = 0.0;
            if ((err = heap_push(&q, 0.0, s)))
                ws->dist[s] = INFINITY;
        }
    }
    bool bounded = b.radius < INFINITY || b.max_settled || b.below;
    if (!err && g->len)
        err = bounded ? search(ws, &q, g, &b, true, true) : search(ws, &q, g, &b, true, false);
    else if (!err)
        err = bounded ? search(ws, &q, g, &b, false, true) : search(ws, &q, g, &b, false, false);
    /* What is still queued was reached but not settled (the search stopped
     * at max_settled, or failed). A settled vertex's live entry was popped
     * and its other entries are larger (pushes strictly improve), so an
     * entry whose key equals its vertex's distance is an unsettled vertex's. */
    for (size_t k = 0; k < q.count; k++)
        if (q.h[k].key == ws->dist[q.h[k].id])
            ws->dist[q.h[k].id] = INFINITY;
    ws->heap = q.h;
    ws->heap_cap = q.cap;
    if (err)
        clear(ws);
    return err;
}

bool dijkstra_covers_components(const dijkstra_t *ws, const dijkstra_graph_t *g)
{
    /* dist is finite exactly at the settled vertices. */
    for (uint32_t i = 0; i < ws->settled_count; i++) {
        uint32_t u = ws->settled[i];
        for (uint32_t a = g->offset[u]; a < g->offset[u + 1]; a++)
            if (ws->dist[g->adj[a]] == INFINITY)
                return false;
    }
    return true;
}
