/* Graph geodesics along mesh edges: Dijkstra kernels, exact and sampled geodesic sums, threads. */
#include "mesh/geodesic.h"

#include "core/clock.h"
#include "core/error.h"
#include "mesh/dijkstra.h"

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/*
 * The geodesic sum g(v) = Σ_u d(v,u) of Antini et al. 2005 (thesis §3.2.2.1,
 * eq. 3.1) drives the partition. The thesis runs an O(n²) Dijkstra per vertex,
 * O(n³) in all (890 s at 1,890 vertices, table 4.1); here:
 *
 * 1. The welded edge graph is relabelled once per call so that every component
 *    is a contiguous id range, in breadth-first order from its lowest welded
 *    vertex. Adjacency is stored as component-local ids and edge lengths are
 *    precomputed in double per CSR entry, so a Dijkstra works on arrays of the
 *    component's size and neighbours are close in memory.
 *
 * 2. EXACT runs one Dijkstra per vertex, O(n² log n). The thread that runs
 *    source s also writes g(s) = Σ_v d(s,v), summed in settle order, which is
 *    fixed by the graph alone: every g entry is written by one thread in one
 *    order, so the result does not depend on the thread count (d is symmetric,
 *    so this is eq. 3.1). The Dijkstra is mesh/dijkstra.h's (its lazy-deletion
 *    4-ary heap was chosen on exactly this workload); the settled distances
 *    come out sorted whatever the queue does with ties, so the sums are
 *    bit-identical to those of any other correct Dijkstra.
 *
 * 3. APPROX picks m sources per component by farthest-point sampling (FPS:
 *    first the component's lowest welded vertex, then repeatedly the vertex
 *    farthest from all chosen ones, ties to the first in BFS order), each step
 *    a Dijkstra pruned to the vertices it brings closer. The sampling keeps,
 *    per vertex, its nearest source, so each source s gets the size w_s of its
 *    graph-Voronoi cell, and g(v) ≈ Σ_s w_s d(s,v): each u in the sum is
 *    replaced by its nearest source. FPS is not uniform sampling -- it
 *    over-samples thin tips and sparse regions -- so the plain (n/m) Σ_s d(s,v)
 *    is biased; at m = 128 its normalised error was 2.2% mean on feline.off and
 *    14% on camel.off against 0.08% and 0.07% with the cell weights. (Moving
 *    each source to its cell centroid changed little, so it is not done.) The
 *    m full distance fields are computed in parallel batches and added into g
 *    in source order by the calling thread, again independent of thread count.
 *
 * Threads: a call starts its workers, the caller works too and is the only one
 * that reports progress; items (sources) are taken from an atomic counter.
 */

#define GEODESIC_MAX_THREADS 256u

/* Cost of one pruned farthest-point step relative to one full Dijkstra of the
 * same component, for progress only (measured: sampling is ~5% of APPROX). */
#define FPS_STEP_COST 0.05

/* ---- graph ------------------------------------------------------------- */

typedef struct graph {
    uint32_t n;          /* graph vertices: the referenced welded vertices */
    uint32_t *offset;    /* n + 1, CSR over graph ids */
    uint32_t *adj;       /* component-local neighbour ids */
    double *len;         /* edge length per CSR entry */
    uint32_t *to_welded; /* graph id -> welded id */
    uint32_t *comp_of;   /* graph id -> component */
    uint32_t comp_count;
    uint32_t *comp_start; /* comp_count + 1: component c is [comp_start[c], comp_start[c+1]) */
    uint32_t max_size;    /* vertices of the largest component */
    uint32_t max_arcs;    /* CSR entries of the largest (by entries) component */
} graph_t;

static void graph_free(graph_t *g)
{
    free(g->offset);
    free(g->adj);
    free(g->len);
    free(g->to_welded);
    free(g->comp_of);
    free(g->comp_start);
    memset(g, 0, sizeof *g);
}

static void *xmalloc(size_t count, size_t size)
{
    return malloc(count ? count * size : 1);
}

/* Relabels the referenced welded vertices component by component, each in BFS
 * order from its lowest welded id, and fills the CSR with lengths. */
static int graph_build(const mesh_topology_t *t, const float *positions, graph_t *g)
{
    memset(g, 0, sizeof *g);
    uint32_t w = t->welded_count;
    uint32_t *new_id = xmalloc(w, sizeof *new_id);
    g->to_welded = xmalloc(w, sizeof *g->to_welded);
    g->comp_of = xmalloc(w, sizeof *g->comp_of);
    g->comp_start = xmalloc((size_t)w + 1, sizeof *g->comp_start);
    g->offset = xmalloc((size_t)w + 1, sizeof *g->offset);
    size_t arcs = t->vv_offset[w];
    g->adj = xmalloc(arcs, sizeof *g->adj);
    g->len = xmalloc(arcs, sizeof *g->len);
    if (!new_id || !g->to_welded || !g->comp_of || !g->comp_start || !g->offset || !g->adj ||
        !g->len) {
        free(new_id);
        graph_free(g);
        return MT_ERR_NOMEM;
    }
    for (uint32_t v = 0; v < w; v++)
        new_id[v] = MESH_NONE;

    /* BFS: the queue is to_welded itself. */
    uint32_t n = 0;
    for (uint32_t root = 0; root < w; root++) {
        if (new_id[root] != MESH_NONE || t->component[root] == MESH_NONE)
            continue;
        uint32_t start = n, c = g->comp_count++;
        g->comp_start[c] = start;
        new_id[root] = n;
        g->to_welded[n++] = root;
        for (uint32_t q = start; q < n; q++) {
            uint32_t u = g->to_welded[q];
            g->comp_of[q] = c;
            for (uint32_t a = t->vv_offset[u]; a < t->vv_offset[u + 1]; a++) {
                uint32_t v = t->vv[a];
                if (new_id[v] == MESH_NONE) {
                    new_id[v] = n;
                    g->to_welded[n++] = v;
                }
            }
        }
        if (n - start > g->max_size)
            g->max_size = n - start;
    }
    g->n = n;
    g->comp_start[g->comp_count] = n;

    int err = 0;
    uint32_t k = 0;
    for (uint32_t c = 0; c < g->comp_count; c++) {
        uint32_t start = g->comp_start[c], first_arc = k;
        for (uint32_t i = start; i < g->comp_start[c + 1]; i++) {
            uint32_t u = g->to_welded[i];
            const float *pu = positions + 3 * (size_t)t->welded_rep[u];
            g->offset[i] = k;
            for (uint32_t a = t->vv_offset[u]; a < t->vv_offset[u + 1]; a++, k++) {
                uint32_t v = t->vv[a];
                double l = dijkstra_length(positions + 3 * (size_t)t->welded_rep[v], pu);
                if (!isfinite(l))
                    err = MT_ERR_INVALID;
                g->adj[k] = new_id[v] - start;
                g->len[k] = l;
            }
        }
        if (k - first_arc > g->max_arcs)
            g->max_arcs = k - first_arc;
    }
    g->offset[n] = k;
    free(new_id);
    if (err)
        graph_free(g);
    return err;
}

/* ---- Dijkstra ---------------------------------------------------------- */

/* A component as a Dijkstra graph: its CSR rows in local ids. */
static dijkstra_graph_t comp_graph(const graph_t *g, uint32_t c)
{
    uint32_t start = g->comp_start[c];
    dijkstra_graph_t cg = {.n = g->comp_start[c + 1] - start,
                           .offset = g->offset + start,
                           .adj = g->adj,
                           .len = g->len};
    return cg;
}

/* Full Dijkstra from local `src`: ws->dist[0..n) gets every distance;
 * returns their sum, added in settle order. */
static double dijkstra_sum(dijkstra_t *ws, const dijkstra_graph_t *cg, uint32_t src)
{
    /* The workspace holds the component (reserved), so this cannot fail. */
    (void)dijkstra_run(ws, cg, &src, 1, NULL);
    double sum = 0.0;
    for (uint32_t i = 0; i < ws->settled_count; i++)
        sum += ws->dist[ws->settled[i]];
    return sum;
}

/* Farthest-point step: Dijkstra from `src` pruned to the vertices it brings
 * closer than every earlier source (strictly, so ties keep the older
 * source). Updates mindist/label. */
static void dijkstra_fps(dijkstra_t *ws, const dijkstra_graph_t *cg, uint32_t src,
                         uint32_t src_index, double *mindist, uint32_t *label)
{
    dijkstra_bounds_t b = {.radius = INFINITY, .below = mindist};
    (void)dijkstra_run(ws, cg, &src, 1, &b);
    for (uint32_t i = 0; i < ws->settled_count; i++) {
        uint32_t v = ws->settled[i];
        mindist[v] = ws->dist[v];
        label[v] = src_index;
    }
}

/* ---- parallel for ------------------------------------------------------ */

/* One per thread, reserved for the largest component (max_size vertices,
 * max_arcs + 1 entries), so no search allocates. */
typedef dijkstra_t workspace_t;

typedef struct pfor pfor_t;
typedef void (*pfor_fn)(pfor_t *p, workspace_t *ws, uint32_t item);

struct pfor {
    pfor_fn fn;
    void *ctx;
    uint32_t count;
    atomic_uint next;
    atomic_int stop;
    atomic_ullong done_units; /* progress units finished in this loop */
    const volatile int *cancel;
    /* Progress, touched by the calling thread only. */
    void (*progress)(void *user, double fraction);
    void *user;
    double units_before, units_total, *last_reported;
};

static void report(void (*progress)(void *, double), void *user, double *last, double fraction)
{
    if (!progress)
        return;
    if (fraction > 1.0)
        fraction = 1.0;
    if (fraction >= *last + 0.01 || (fraction == 1.0 && *last < 1.0)) {
        *last = fraction;
        progress(user, fraction);
    }
}

static void pfor_run_items(pfor_t *p, workspace_t *ws, bool caller)
{
    for (;;) {
        if (atomic_load_explicit(&p->stop, memory_order_relaxed))
            return;
        if (p->cancel && *p->cancel) {
            atomic_store(&p->stop, 1);
            return;
        }
        uint32_t i = atomic_fetch_add_explicit(&p->next, 1, memory_order_relaxed);
        if (i >= p->count)
            return;
        p->fn(p, ws, i);
        if (caller && p->progress)
            report(p->progress, p->user, p->last_reported,
                   (p->units_before +
                    (double)atomic_load_explicit(&p->done_units, memory_order_relaxed)) /
                       p->units_total);
    }
}

typedef struct worker_arg {
    pfor_t *p;
    workspace_t *ws;
} worker_arg_t;

static void *pfor_worker(void *arg)
{
    worker_arg_t *wa = arg;
    pfor_run_items(wa->p, wa->ws, false);
    return NULL;
}

/* Runs p->fn over [0, count) on up to `threads` threads (workspace i for thread
 * i, the caller is thread 0). A failed pthread_create just means fewer helpers.
 * Returns MT_ERR_CANCELED when cancelled. */
static int pfor_run(pfor_t *p, workspace_t *ws, uint32_t threads)
{
    atomic_store(&p->next, 0);
    atomic_store(&p->stop, 0);
    atomic_store(&p->done_units, 0);
    if (threads > p->count)
        threads = p->count ? p->count : 1;
    pthread_t tid[GEODESIC_MAX_THREADS];
    worker_arg_t args[GEODESIC_MAX_THREADS];
    uint32_t started = 0;
    for (uint32_t i = 1; i < threads; i++) {
        args[started] = (worker_arg_t){p, ws + i};
        if (pthread_create(&tid[started], NULL, pfor_worker, &args[started]) != 0)
            break;
        started++;
    }
    pfor_run_items(p, ws, true);
    for (uint32_t i = 0; i < started; i++)
        pthread_join(tid[i], NULL);
    return atomic_load(&p->stop) ? MT_ERR_CANCELED : 0;
}

/* ---- geodesic sums ----------------------------------------------------- */

typedef struct job {
    const graph_t *g;
    bool *exact_comp; /* per component: summed exactly */
    double *gsum;     /* per graph id */
    /* APPROX batch */
    const uint32_t *src; /* graph ids of this batch's sources */
    double *fields;      /* batch × max_size */
} job_t;

static void exact_item(pfor_t *p, workspace_t *ws, uint32_t i)
{
    job_t *j = p->ctx;
    const graph_t *g = j->g;
    uint32_t c = g->comp_of[i];
    dijkstra_graph_t cg = comp_graph(g, c);
    if (!j->exact_comp[c] || cg.n < 2)
        return;
    j->gsum[i] = dijkstra_sum(ws, &cg, i - g->comp_start[c]);
    atomic_fetch_add_explicit(&p->done_units, cg.n, memory_order_relaxed);
}

static void field_item(pfor_t *p, workspace_t *ws, uint32_t k)
{
    job_t *j = p->ctx;
    const graph_t *g = j->g;
    uint32_t s = j->src[k], c = g->comp_of[s];
    dijkstra_graph_t cg = comp_graph(g, c);
    dijkstra_sum(ws, &cg, s - g->comp_start[c]);
    /* The component is connected, so every distance is finite. */
    memcpy(j->fields + (size_t)k * g->max_size, ws->dist, sizeof(double) * cg.n);
    atomic_fetch_add_explicit(&p->done_units, cg.n, memory_order_relaxed);
}

/* Farthest-point sampling of up to m sources in component c (graph ids into
 * src, cell sizes into weight). Returns the number chosen (fewer than m only
 * when every vertex is already a source) or MT_ERR_CANCELED. */
static int fps_component(const graph_t *g, uint32_t c, uint32_t m, uint32_t *src, double *weight,
                         double *mindist, uint32_t *label, dijkstra_t *ws, pfor_t *p)
{
    dijkstra_graph_t cg = comp_graph(g, c);
    uint32_t start = g->comp_start[c];
    for (uint32_t i = 0; i < cg.n; i++)
        mindist[i] = INFINITY;
    /* Local 0 is the component's lowest welded vertex (the BFS root). */
    uint32_t next = 0, k = 0;
    for (; k < m; k++) {
        if (p->cancel && *p->cancel)
            return MT_ERR_CANCELED;
        src[k] = start + next;
        dijkstra_fps(ws, &cg, next, k, mindist, label);
        double far = 0.0;
        for (uint32_t i = 0; i < cg.n; i++)
            if (mindist[i] > far) {
                far = mindist[i];
                next = i;
            }
        report(p->progress, p->user, p->last_reported,
               (p->units_before + FPS_STEP_COST * (double)cg.n * (k + 1)) / p->units_total);
        if (far == 0.0) {
            k++;
            break;
        }
    }
    for (uint32_t s = 0; s < k; s++)
        weight[s] = 0.0;
    for (uint32_t i = 0; i < cg.n; i++)
        weight[label[i]] += 1.0;
    return (int)k;
}

/* Number of full distance fields computed per batch: enough to keep every
 * thread busy, bounded so the batch buffer stays near 32 MiB. */
static uint32_t batch_size(uint32_t threads, uint32_t max_size)
{
    uint32_t b = 8 * threads;
    size_t cap = ((size_t)32 << 20) / (sizeof(double) * (max_size ? max_size : 1));
    if (b > cap)
        b = (uint32_t)cap;
    return b ? b : 1;
}

static int approx_sums(const graph_t *g, job_t *j, workspace_t *ws, uint32_t threads, uint32_t m,
                       pfor_t *p, uint32_t *sources_used)
{
    size_t n = g->max_size;
    uint32_t batch = batch_size(threads, g->max_size);
    double *mindist = xmalloc(n, sizeof *mindist);
    uint32_t *label = xmalloc(n, sizeof *label);
    uint32_t *src = xmalloc(m, sizeof *src);
    double *weight = xmalloc(m, sizeof *weight);
    double *fields = xmalloc((size_t)batch * n, sizeof *fields);
    int err = 0;
    if (!mindist || !label || !src || !weight || !fields) {
        err = MT_ERR_NOMEM;
        goto done;
    }
    j->fields = fields;
    for (uint32_t c = 0; c < g->comp_count && !err; c++) {
        if (j->exact_comp[c])
            continue;
        uint32_t size = g->comp_start[c + 1] - g->comp_start[c];
        uint32_t start = g->comp_start[c];
        int got = fps_component(g, c, m, src, weight, mindist, label, &ws[0], p);
        if (got < 0) {
            err = got;
            break;
        }
        p->units_before += FPS_STEP_COST * (double)size * m;
        *sources_used += (uint32_t)got;
        for (uint32_t b0 = 0; b0 < (uint32_t)got && !err; b0 += batch) {
            uint32_t nb = (uint32_t)got - b0 < batch ? (uint32_t)got - b0 : batch;
            j->src = src + b0;
            p->fn = field_item;
            p->count = nb;
            err = pfor_run(p, ws, threads);
            p->units_before += (double)size * nb;
            /* Source order, by this thread: the sum is thread-count independent. */
            for (uint32_t k = 0; k < nb && !err; k++) {
                const double *f = fields + (size_t)k * n;
                double wk = weight[b0 + k];
                for (uint32_t i = 0; i < size; i++)
                    j->gsum[start + i] += wk * f[i];
            }
        }
    }
done:
    free(mindist);
    free(label);
    free(src);
    free(weight);
    free(fields);
    return err;
}

static uint32_t online_cores(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n < 1 ? 1u : (uint32_t)n;
}

int geodesic_sums(const mesh_topology_t *t, const float *positions, const geodesic_desc_t *desc,
                  double *g_out, geodesic_info_t *info)
{
    double t0 = mt_now();
    geodesic_desc_t d = desc ? *desc : (geodesic_desc_t){0};
    if (info)
        *info = (geodesic_info_t){0};
    if (!t || !g_out || (t->welded_count && (!positions || !t->vv_offset || !t->component)))
        return MT_ERR_INVALID;
    uint32_t w = t->welded_count;
    memset(g_out, 0, sizeof *g_out * w);
    if (d.method < GEODESIC_AUTO || d.method > GEODESIC_APPROX)
        return MT_ERR_INVALID;
    if (w == 0) {
        if (info) {
            info->used = d.method == GEODESIC_APPROX ? GEODESIC_APPROX : GEODESIC_EXACT;
            info->seconds = mt_now() - t0;
        }
        return 0;
    }
    /* Resolve every zero default in one place. */
    if (!d.auto_exact_max)
        d.auto_exact_max = GEODESIC_DEFAULT_EXACT_MAX;
    if (!d.sources)
        d.sources = GEODESIC_DEFAULT_SOURCES;
    if (!d.threads)
        d.threads = online_cores();
    if (d.threads > GEODESIC_MAX_THREADS)
        d.threads = GEODESIC_MAX_THREADS;

    graph_t g;
    int err = graph_build(t, positions, &g);
    if (err)
        return err;
    if (d.threads > g.n)
        d.threads = g.n ? g.n : 1; /* no idle workspaces */
    geodesic_method_t used = d.method;
    if (used == GEODESIC_AUTO)
        used = g.max_size <= d.auto_exact_max ? GEODESIC_EXACT : GEODESIC_APPROX;

    job_t j = {.g = &g};
    j.exact_comp = xmalloc(g.comp_count, sizeof *j.exact_comp);
    j.gsum = calloc(g.n ? g.n : 1, sizeof *j.gsum);
    workspace_t *ws = calloc(d.threads, sizeof *ws);
    err = MT_ERR_NOMEM;
    if (!j.exact_comp || !j.gsum || !ws)
        goto done;
    for (uint32_t i = 0; i < d.threads; i++)
        if (dijkstra_reserve(&ws[i], g.max_size, (size_t)g.max_arcs + 1))
            goto done;

    /* Progress units ≈ relaxation work: the component size per exact source,
     * per sampled field, and FPS_STEP_COST of it per pruned sampling step. */
    double last = -1.0, total = 0.0;
    uint32_t sources_used = 0;
    bool any_approx = false;
    for (uint32_t c = 0; c < g.comp_count; c++) {
        double size = g.comp_start[c + 1] - g.comp_start[c];
        j.exact_comp[c] = used == GEODESIC_EXACT || size <= d.sources;
        if (j.exact_comp[c]) {
            total += size > 1 ? size * size : 0.0;
            sources_used += size > 1 ? (uint32_t)size : 0;
        } else {
            total += (1.0 + FPS_STEP_COST) * size * d.sources;
            any_approx = true;
        }
    }
    pfor_t p = {.ctx = &j,
                .cancel = d.cancel,
                .progress = d.progress,
                .user = d.user,
                .units_total = total > 0.0 ? total : 1.0,
                .last_reported = &last};
    report(p.progress, p.user, &last, 0.0);
    p.fn = exact_item;
    p.count = g.n;
    err = pfor_run(&p, ws, d.threads);
    if (!err) {
        for (uint32_t c = 0; c < g.comp_count; c++) {
            double size = g.comp_start[c + 1] - g.comp_start[c];
            if (j.exact_comp[c] && size > 1)
                p.units_before += size * size;
        }
        /* Only components larger than d.sources get here, so m < max_size. */
        if (any_approx)
            err = approx_sums(&g, &j, ws, d.threads, d.sources, &p, &sources_used);
    }
    if (!err) {
        for (uint32_t i = 0; i < g.n; i++)
            g_out[g.to_welded[i]] = j.gsum[i];
        report(p.progress, p.user, &last, 1.0);
        if (info) {
            info->used = used;
            info->sources_used = sources_used;
        }
    }
done:
    if (ws)
        for (uint32_t i = 0; i < d.threads; i++)
            dijkstra_free(&ws[i]);
    free(ws);
    free(j.exact_comp);
    free(j.gsum);
    graph_free(&g);
    if (info)
        info->seconds = mt_now() - t0;
    return err;
}

int geodesic_dijkstra(const mesh_topology_t *t, const float *positions, uint32_t source,
                      double *dist_out)
{
    if (!t || !positions || !dist_out)
        return MT_ERR_INVALID;
    if (source >= t->welded_count)
        return MT_ERR_RANGE;
    if (!t->vv_offset || !t->component)
        return MT_ERR_INVALID;
    graph_t g;
    int err = graph_build(t, positions, &g);
    if (err)
        return err;
    for (uint32_t v = 0; v < t->welded_count; v++)
        dist_out[v] = INFINITY;
    dist_out[source] = 0.0;
    /* The source's graph id: relabelling is a permutation of the referenced vertices. */
    uint32_t s = MESH_NONE;
    for (uint32_t i = 0; i < g.n; i++)
        if (g.to_welded[i] == source) {
            s = i;
            break;
        }
    if (s != MESH_NONE) {
        uint32_t c = g.comp_of[s], start = g.comp_start[c];
        dijkstra_graph_t cg = comp_graph(&g, c);
        dijkstra_t ws = {0};
        err = dijkstra_reserve(&ws, cg.n, (size_t)g.max_arcs + 1);
        if (!err) {
            dijkstra_sum(&ws, &cg, s - start);
            for (uint32_t i = 0; i < cg.n; i++)
                dist_out[g.to_welded[start + i]] = ws.dist[i];
        }
        dijkstra_free(&ws);
    }
    graph_free(&g);
    return err;
}
