/* Partition merge rules 1-3 (Antini et al. 2005, thesis §3.2.2.3, DESIGN §2.5) on node graphs. */
#include "mesh/partition.h"

#include "core/error.h"
#include "core/sort.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

/*
 * How the thesis' rules are read (thesis §3.2.2.3, p. "Merging of Nodes"; DESIGN §2.5
 * wins where they differ):
 *
 * - "Neighbours" are distinct adjacent nodes; deg(i) = their number (the thesis' e_i,
 *   §3.2.2.1). After a merge the union's neighbour set is the union of both sets
 *   minus the pair itself, so a node adjacent to both loses one neighbour.
 * - "The sign of the average mean curvature of both node i and node j are the same":
 *   the sign of each node's own average (Σ aH / Σ a), compared. sign(0) = 0 is a
 *   sign of its own, so an exactly flat node only merges with exactly flat nodes (a
 *   plane's Taubin curvature is exactly 0, and treating 0 as positive would let a
 *   flat node glue convex regions together). Noise around zero is the curvature
 *   module's business, not this one's.
 * - Rule 1 (i has one neighbour j, deg(j) <= 2, same sign): merge. This is what the
 *   thesis' figure 3.6 shows: chain ends merge into the next chain node, the merged
 *   node is again an end, so a same-sign chain collapses until it reaches a junction
 *   (deg >= 3), or into one node when the chain is the whole component. (The figure
 *   shows it in rounds, all ends then all next nodes; visiting a node until it is
 *   stable reaches the same end state.)
 * - Rule 2 (i has two neighbours; "both of the neighbors should be examined", one
 *   with deg <= 2 and the same sign is merged): i merges with the qualifying
 *   neighbour of lowest key, and the merged node is examined again at once (its
 *   degree changed) until it no longer qualifies.
 * - Rule 3 (i has >= 2 neighbours; "each of the neighbors are examined", one with
 *   deg >= 2 and the same sign is merged): i examines its neighbours one by one in
 *   key order, then the neighbours each merge brings in (in key order, after those
 *   already listed), merging every one that passes at the time it is examined, while
 *   i still has >= 2 neighbours. So the part grows breadth-first from its lowest node.
 * - Only equal signs merge and the merged curvature is a convex combination of the
 *   two, so a merge never changes a sign; recomputing it (DESIGN §2.5) matters for
 *   the stored value, not for later rule checks. Degrees are what merges change.
 * - "Applied in order", "as long as there is a node": rule 1 runs until no node
 *   satisfies it, then rule 2, then rule 3. The sequence is not restarted: a node
 *   left with one neighbour by rule 2 or 3 is not revisited by rule 1 (DESIGN §2.5:
 *   "rules in order, each repeated until nothing changes").
 * - Known consequences, kept (they are the rules, not bugs):
 *   . rule 3 merges same-sign nodes of degree >= 2 into one growing part, so a smooth
 *     one-sign mesh becomes one big part plus its limbs (leaves hanging on a
 *     junction), while detailed models with many sign changes stay over-segmented;
 *   . rule 3 can never merge the last two nodes of a component (each then has one
 *     neighbour, rule 3 wants two), so a one-sign component whose node graph is not
 *     a path keeps one small remnant part: the last node the growing part reaches
 *     (tests: test_partition_merge_uniform_sign_grid_leaves_one_remnant). A path
 *     (e.g. the bands of g = height on a sphere) collapses into one part by rule 1;
 *   . a same-sign cycle of degree-2 nodes is eaten by rule 2 until the last node has
 *     one neighbour; rule 1 is not rerun, so two parts remain.
 *
 * Determinism. Every node carries a key: the rank of its lowest welded vertex (its
 * id when the graph has no node_of_vertex); a merged node takes the smaller key.
 * Rules 1 and 2 start with every node queued in key order and, after a merge,
 * queue the few nodes whose check may have changed (in key order); rule 3 sweeps
 * the nodes once in key order. Neighbours are taken in key order as well.
 * Which of the two nodes keeps its storage after a merge (the larger neighbour set,
 * ties by key) depends only on degrees and keys too. So the result depends on the
 * graph and its vertices, not on how the caller numbered the nodes or listed edges.
 *
 * Cost. Neighbour sets are open-addressing hash sets kept exact; merging moves the
 * smaller set into the larger and fixes the moved neighbours' sets (O(min degree)
 * per merge). In rules 1 and 2 every node involved has degree <= 2, so a merge and
 * its re-queueing are O(1); rule 3 examines each neighbour once. No step scans a
 * growing part's whole neighbourhood per merge, so there is no O(n^2) case (random
 * g on a 50k-vertex mesh, ~30k nodes: ~30 ms per k for nodes + merge, 2 cores).
 */

#define SLOT_EMPTY UINT32_MAX

/* A set of node ids: linear probing, power-of-two capacity, load <= 1/2. */
typedef struct uset {
    uint32_t *slot;
    uint32_t cap;
    uint32_t size;
} uset_t;

static uint32_t hash32(uint32_t x)
{
    x ^= x >> 16;
    x *= 0x7FEB352Du;
    x ^= x >> 15;
    x *= 0x846CA68Bu;
    x ^= x >> 16;
    return x;
}

static int uset_init(uset_t *s, uint32_t expect)
{
    uint32_t cap = 4;
    if (expect > (1u << 29)) /* keeps 2 * expect + 2 and cap inside uint32 */
        return MT_ERR_NOMEM;
    while (cap < 2u * expect + 2u)
        cap <<= 1;
    s->slot = malloc(sizeof(uint32_t) * cap);
    if (!s->slot)
        return MT_ERR_NOMEM;
    memset(s->slot, 0xFF, sizeof(uint32_t) * cap);
    s->cap = cap;
    s->size = 0;
    return 0;
}

static void uset_free(uset_t *s)
{
    free(s->slot);
    s->slot = NULL;
    s->cap = s->size = 0;
}

/* Slot holding x, or the empty slot where it would go. */
static uint32_t uset_probe(const uset_t *s, uint32_t x)
{
    uint32_t mask = s->cap - 1, i = hash32(x) & mask;
    while (s->slot[i] != SLOT_EMPTY && s->slot[i] != x)
        i = (i + 1) & mask;
    return i;
}

static bool uset_has(const uset_t *s, uint32_t x)
{
    return s->slot[uset_probe(s, x)] == x;
}

static int uset_insert(uset_t *s, uint32_t x)
{
    if (2u * (s->size + 1u) > s->cap) {
        uset_t big;
        if (uset_init(&big, s->size + 1u))
            return MT_ERR_NOMEM;
        for (uint32_t c = 0; c < s->cap; c++)
            if (s->slot[c] != SLOT_EMPTY)
                big.slot[uset_probe(&big, s->slot[c])] = s->slot[c];
        big.size = s->size;
        free(s->slot);
        *s = big;
    }
    uint32_t i = uset_probe(s, x);
    if (s->slot[i] != x) {
        s->slot[i] = x;
        s->size++;
    }
    return 0;
}

/* Removal with backward shift, so no tombstones accumulate. */
static void uset_remove(uset_t *s, uint32_t x)
{
    uint32_t mask = s->cap - 1, i = uset_probe(s, x);
    if (s->slot[i] != x)
        return;
    for (uint32_t j = (i + 1) & mask; s->slot[j] != SLOT_EMPTY; j = (j + 1) & mask) {
        uint32_t h = hash32(s->slot[j]) & mask;
        /* slot j may move to the hole i unless its home h lies cyclically in (i, j]. */
        bool stays = i <= j ? (i < h && h <= j) : (i < h || h <= j);
        if (!stays) {
            s->slot[i] = s->slot[j];
            i = j;
        }
    }
    s->slot[i] = SLOT_EMPTY;
    s->size--;
}

typedef struct merger {
    uint32_t n;
    uset_t *nb;      /* exact neighbour sets of live nodes */
    uint32_t *key;   /* smallest rank of the members */
    uint32_t *parent;/* union-find: absorbed node -> node that absorbed it */
    double *sum_ah, *sum_a, *sum_c, *curv;
    uint32_t *count; /* original nodes inside */
    bool *alive, *queued;
    uint32_t *queue; /* ring of n: every node is in it at most once */
    uint32_t head, len;
    uint64_t *scratch; /* (key << 32 | id) for sorting by key */
    uint32_t *by_key;  /* key -> live node holding it */
} merger_t;

static int sgn(double c)
{
    return (c > 0.0) - (c < 0.0);
}

static void push(merger_t *m, uint32_t i)
{
    if (m->queued[i] || !m->alive[i])
        return;
    m->queued[i] = true;
    m->queue[(m->head + m->len) % m->n] = i;
    m->len++;
}

static uint32_t pop(merger_t *m)
{
    uint32_t i = m->queue[m->head];
    m->head = (m->head + 1) % m->n;
    m->len--;
    m->queued[i] = false;
    return i;
}

/* After a rule 1 or 2 merge into s, queues (in key order) the nodes whose check may
 * have changed: s's neighbours (their neighbour s has a new degree; some lost a
 * neighbour) and, for those left with degree <= 2, their neighbours (whose partner
 * may now pass "deg <= 2"). In rules 1 and 2 deg(s) <= deg(i) + deg(j) - 2 <= 2, so
 * this touches at most six nodes. */
static void push_around(merger_t *m, uint32_t s)
{
    uint32_t cnt = 0;
    const uset_t *ss = &m->nb[s];
    for (uint32_t c = 0; c < ss->cap; c++) {
        uint32_t y = ss->slot[c];
        if (y == SLOT_EMPTY)
            continue;
        m->scratch[cnt++] = (uint64_t)m->key[y] << 32 | y;
        const uset_t *sy = &m->nb[y];
        if (sy->size > 2)
            continue;
        for (uint32_t d = 0; d < sy->cap; d++)
            if (sy->slot[d] != SLOT_EMPTY && sy->slot[d] != s)
                m->scratch[cnt++] = (uint64_t)m->key[sy->slot[d]] << 32 | sy->slot[d];
    }
    qsort(m->scratch, cnt, sizeof *m->scratch, sort_cmp_u64);
    for (uint32_t q = 0; q < cnt; q++)
        push(m, (uint32_t)m->scratch[q]);
}

/* The neighbour of i that rule 1 or 2 merges i with, or MESH_NONE: the lowest key
 * among the qualifying ones. deg(i) <= 2 here, so the scan is short. */
static uint32_t pick12(const merger_t *m, int rule, uint32_t i)
{
    uint32_t deg = m->nb[i].size;
    if (deg != (uint32_t)rule)
        return MESH_NONE;
    int si = sgn(m->curv[i]);
    uint32_t best = MESH_NONE;
    const uset_t *s = &m->nb[i];
    for (uint32_t c = 0; c < s->cap; c++) {
        uint32_t j = s->slot[c];
        if (j == SLOT_EMPTY)
            continue;
        if (m->nb[j].size <= 2 && sgn(m->curv[j]) == si &&
            (best == MESH_NONE || m->key[j] < m->key[best]))
            best = j;
    }
    return best;
}

/* Merges adjacent live nodes i and j; returns the node that holds the union. */
static int merge_pair(merger_t *m, uint32_t i, uint32_t j, uint32_t *survivor)
{
    /* Keep the larger set (ties: the smaller key) so only the smaller one moves. */
    uint32_t a = i, b = j;
    if (m->nb[b].size > m->nb[a].size ||
        (m->nb[b].size == m->nb[a].size && m->key[b] < m->key[a]))
        a = j, b = i;
    uset_t *sb = &m->nb[b];
    for (uint32_t c = 0; c < sb->cap; c++) {
        uint32_t x = sb->slot[c];
        if (x == SLOT_EMPTY || x == a)
            continue;
        uset_remove(&m->nb[x], b);
        if (!uset_has(&m->nb[a], x)) {
            /* Both sets gain at most one entry; a failure leaves the graph
             * inconsistent, but the caller then discards everything. */
            if (uset_insert(&m->nb[x], a) || uset_insert(&m->nb[a], x))
                return MT_ERR_NOMEM;
        }
    }
    uset_remove(&m->nb[a], b);
    uset_free(sb);

    m->sum_ah[a] += m->sum_ah[b];
    m->sum_a[a] += m->sum_a[b];
    m->sum_c[a] += m->sum_c[b];
    m->count[a] += m->count[b];
    /* DESIGN §2.5: the merged curvature is recomputed from the totals, Σ aH / Σ a;
     * without any area, the plain mean of the original nodes' curvatures. */
    m->curv[a] = m->sum_a[a] > 0.0 ? m->sum_ah[a] / m->sum_a[a] : m->sum_c[a] / m->count[a];
    if (m->key[b] < m->key[a])
        m->key[a] = m->key[b];
    m->by_key[m->key[a]] = a;
    m->parent[b] = a;
    m->alive[b] = false;
    *survivor = a;
    return 0;
}

/* Rules 1 and 2: a FIFO work list, first filled with every live node in key order;
 * a popped node merges as long as it qualifies, then the nodes around the merge are
 * queued again (push_around). */
static int run_rule12(merger_t *m, int rule, uint32_t *merges)
{
    /* by_key is dense over the original ranks; a live node sits at its own key. */
    for (uint32_t r = 0; r < m->n; r++) {
        uint32_t i = m->by_key[r];
        if (m->alive[i] && m->key[i] == r)
            push(m, i);
    }
    while (m->len) {
        uint32_t i = pop(m);
        if (!m->alive[i])
            continue;
        for (;;) {
            uint32_t j = pick12(m, rule, i), s;
            if (j == MESH_NONE)
                break;
            int err = merge_pair(m, i, j, &s);
            if (err)
                return err;
            (*merges)++;
            push_around(m, s);
            i = s;
        }
    }
    return 0;
}

/* Rule 3: live nodes are swept once in key order; a node i with deg >= 2 examines
 * its neighbours in key order, then the neighbours each merge brings in (in key
 * order, after the ones already listed), merging every one that has deg >= 2 and
 * i's sign, while deg(i) >= 2. Each neighbour is examined once: a rejected one can
 * never pass later (signs are fixed and an unmerged node's degree only drops), and
 * the test is symmetric, so a finished part never becomes mergeable again and
 * nothing needs to be queued twice. Cost: O(e log e) over the whole rule. */
static int run_rule3(merger_t *m, uint32_t *merges)
{
    uint32_t *list = m->queue; /* the FIFO is idle during rule 3 */
    for (uint32_t r = 0; r < m->n; r++) {
        uint32_t i = m->by_key[r];
        if (!m->alive[i] || m->key[i] != r || m->nb[i].size < 2)
            continue;
        int si = sgn(m->curv[i]);
        uint32_t cnt = 0, head = 0;
        const uset_t *si_set = &m->nb[i];
        for (uint32_t c = 0; c < si_set->cap; c++)
            if (si_set->slot[c] != SLOT_EMPTY)
                m->scratch[cnt++] = (uint64_t)m->key[si_set->slot[c]] << 32 | si_set->slot[c];
        qsort(m->scratch, cnt, sizeof *m->scratch, sort_cmp_u64);
        for (uint32_t q = 0; q < cnt; q++)
            list[q] = (uint32_t)m->scratch[q];

        while (head < cnt && m->nb[i].size >= 2) {
            uint32_t x = list[head++], s;
            if (!m->alive[x] || !uset_has(&m->nb[i], x))
                continue;
            if (m->nb[x].size < 2 || sgn(m->curv[x]) != si)
                continue;
            /* Neighbours that x brings in, to be examined after the listed ones.
             * Each node enters the list at most once per sweep step (once a
             * neighbour of the growing part, it stays one until merged). */
            uint32_t fresh = 0;
            const uset_t *sx = &m->nb[x];
            for (uint32_t c = 0; c < sx->cap; c++) {
                uint32_t y = sx->slot[c];
                if (y != SLOT_EMPTY && y != i && !uset_has(&m->nb[i], y))
                    m->scratch[fresh++] = (uint64_t)m->key[y] << 32 | y;
            }
            qsort(m->scratch, fresh, sizeof *m->scratch, sort_cmp_u64);
            int err = merge_pair(m, i, x, &s);
            if (err)
                return err;
            (*merges)++;
            for (uint32_t q = 0; q < fresh; q++)
                list[cnt++] = (uint32_t)m->scratch[q];
            i = s;
        }
    }
    return 0;
}

static uint32_t find(uint32_t *parent, uint32_t x)
{
    uint32_t r = x;
    while (parent[r] != r)
        r = parent[r];
    while (parent[x] != r) {
        uint32_t nx = parent[x];
        parent[x] = r;
        x = nx;
    }
    return r;
}

static void merger_free(merger_t *m)
{
    if (m->nb)
        for (uint32_t i = 0; i < m->n; i++)
            uset_free(&m->nb[i]);
    free(m->nb);
    free(m->key);
    free(m->parent);
    free(m->sum_ah);
    free(m->sum_a);
    free(m->sum_c);
    free(m->curv);
    free(m->count);
    free(m->alive);
    free(m->queued);
    free(m->queue);
    free(m->scratch);
    free(m->by_key);
}

static int validate(const partition_graph_t *g)
{
    uint32_t n = g->node_count;
    if (n == 0)
        return 0;
    if (n == UINT32_MAX || !g->adj_offset || !g->curvature)
        return MT_ERR_INVALID;
    if (g->adj_offset[0] != 0)
        return MT_ERR_INVALID;
    for (uint32_t i = 0; i < n; i++)
        if (g->adj_offset[i + 1] < g->adj_offset[i])
            return MT_ERR_INVALID;
    if (g->adj_offset[n] && !g->adj)
        return MT_ERR_INVALID;
    for (uint32_t e = 0; e < g->adj_offset[n]; e++)
        if (g->adj[e] >= n)
            return MT_ERR_INVALID;
    for (uint32_t i = 0; i < n; i++) {
        if (!isfinite(g->curvature[i]))
            return MT_ERR_INVALID;
        if (g->area && (!isfinite(g->area[i]) || g->area[i] < 0.0))
            return MT_ERR_INVALID;
    }
    if (g->node_of_vertex)
        for (uint32_t v = 0; v < g->vertex_count; v++)
            if (g->node_of_vertex[v] != MESH_NONE && g->node_of_vertex[v] >= n)
                return MT_ERR_INVALID;
    return 0;
}

/* Ranks nodes by lowest vertex (nodes without a vertex after all others, by id);
 * order[r] = node of rank r. */
static int rank_nodes(const partition_graph_t *g, uint32_t *order)
{
    uint32_t n = g->node_count;
    uint64_t *k = malloc(sizeof(uint64_t) * (n ? n : 1));
    if (!k)
        return MT_ERR_NOMEM;
    for (uint32_t i = 0; i < n; i++)
        k[i] = (uint64_t)UINT32_MAX << 32 | i;
    if (g->node_of_vertex)
        for (uint32_t v = g->vertex_count; v-- > 0;) {
            uint32_t i = g->node_of_vertex[v];
            if (i != MESH_NONE)
                k[i] = (uint64_t)v << 32 | i;
        }
    qsort(k, n, sizeof *k, sort_cmp_u64);
    for (uint32_t r = 0; r < n; r++)
        order[r] = (uint32_t)k[r];
    free(k);
    return 0;
}

int partition_merge(const partition_graph_t *nodes, partition_graph_t *parts,
                    uint32_t *part_of_node, uint32_t rule_merges[3])
{
    if (parts)
        memset(parts, 0, sizeof *parts);
    if (rule_merges)
        rule_merges[0] = rule_merges[1] = rule_merges[2] = 0;
    if (!nodes || !parts)
        return MT_ERR_INVALID;
    int err = validate(nodes);
    if (err)
        return err;

    uint32_t n = nodes->node_count;
    merger_t m;
    memset(&m, 0, sizeof m);
    m.n = n;
    uint32_t *order = malloc(sizeof(uint32_t) * (n ? n : 1));
    uint32_t *part_of = malloc(sizeof(uint32_t) * (n ? n : 1)); /* internal node -> part */
    uint32_t *rank = malloc(sizeof(uint32_t) * (n ? n : 1));    /* external -> internal */
    uint32_t merges[3] = {0, 0, 0};
    uint32_t *deg, np, total;
    uint32_t *p_nov = NULL, *p_off = NULL, *p_adj = NULL;
    double *p_curv = NULL, *p_area = NULL;
    size_t nz = n ? n : 1;
    m.nb = calloc(nz, sizeof *m.nb);
    m.key = malloc(nz * sizeof *m.key);
    m.parent = malloc(nz * sizeof *m.parent);
    m.sum_ah = malloc(nz * sizeof *m.sum_ah);
    m.sum_a = malloc(nz * sizeof *m.sum_a);
    m.sum_c = malloc(nz * sizeof *m.sum_c);
    m.curv = malloc(nz * sizeof *m.curv);
    m.count = malloc(nz * sizeof *m.count);
    m.alive = malloc(nz * sizeof *m.alive);
    m.queued = calloc(nz, sizeof *m.queued);
    m.queue = malloc(nz * sizeof *m.queue);
    m.scratch = malloc((nz + 8) * sizeof *m.scratch); /* push_around lists up to 4 */
    m.by_key = malloc(nz * sizeof *m.by_key);
    err = MT_ERR_NOMEM;
    if (!order || !part_of || !rank || !m.nb || !m.key || !m.parent || !m.sum_ah || !m.sum_a ||
        !m.sum_c || !m.curv || !m.count || !m.alive || !m.queued || !m.queue || !m.scratch ||
        !m.by_key)
        goto done;
    if ((err = rank_nodes(nodes, order)))
        goto done;

    /* Internal node r is external node order[r], so internal ids are keys. */
    for (uint32_t r = 0; r < n; r++)
        rank[order[r]] = r;
    deg = m.queue; /* scratch: degree upper bounds */
    memset(deg, 0, sizeof(uint32_t) * n);
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t e = nodes->adj_offset[i]; e < nodes->adj_offset[i + 1]; e++) {
            uint32_t a = rank[i], b = rank[nodes->adj[e]];
            if (a == b)
                continue;
            /* Capped at n: a set never holds more than n - 1 ids, however many
             * duplicate edges the caller lists. */
            deg[a] += deg[a] < n;
            deg[b] += deg[b] < n;
        }
    for (uint32_t r = 0; r < n; r++) {
        if ((err = uset_init(&m.nb[r], deg[r])))
            goto done;
    }
    err = MT_ERR_NOMEM;
    /* Undirected: each listed edge joins both ends; duplicates fold in the sets. */
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t e = nodes->adj_offset[i]; e < nodes->adj_offset[i + 1]; e++) {
            uint32_t j = nodes->adj[e];
            if (j == i)
                continue;
            if (uset_insert(&m.nb[rank[i]], rank[j]) || uset_insert(&m.nb[rank[j]], rank[i]))
                goto done;
        }
    for (uint32_t r = 0; r < n; r++) {
        uint32_t x = order[r];
        double a = nodes->area ? nodes->area[x] : 1.0, c = nodes->curvature[x];
        m.key[r] = r;
        m.by_key[r] = r;
        m.parent[r] = r;
        m.curv[r] = c; /* kept as given until a merge, so its sign is exactly the input's */
        m.sum_a[r] = a;
        m.sum_ah[r] = a * c;
        m.sum_c[r] = c;
        m.count[r] = 1;
        m.alive[r] = true;
    }
    m.head = m.len = 0;

    if ((err = run_rule12(&m, 1, &merges[0])) || (err = run_rule12(&m, 2, &merges[1])) ||
        (err = run_rule3(&m, &merges[2])))
        goto done;

    /* Parts numbered by key, i.e. by lowest vertex (or node id). */
    np = 0;
    for (uint32_t r = 0; r < n; r++) {
        uint32_t i = m.by_key[r];
        if (m.alive[i] && m.key[i] == r)
            m.queue[i] = np++; /* live node -> part id */
    }
    for (uint32_t r = 0; r < n; r++)
        part_of[r] = m.queue[find(m.parent, r)];

    err = MT_ERR_NOMEM;
    p_off = calloc((size_t)np + 1, sizeof *p_off);
    p_curv = malloc(sizeof(double) * (np ? np : 1));
    p_area = malloc(sizeof(double) * (np ? np : 1));
    if (!p_off || !p_curv || !p_area)
        goto done;
    total = 0;
    for (uint32_t r = 0; r < n; r++)
        if (m.alive[r]) {
            uint32_t p = m.queue[r];
            p_off[p + 1] = m.nb[r].size;
            total += m.nb[r].size;
            p_curv[p] = m.curv[r];
            p_area[p] = m.sum_a[r];
        }
    for (uint32_t p = 0; p < np; p++)
        p_off[p + 1] += p_off[p];
    p_adj = malloc(sizeof(uint32_t) * (total ? total : 1));
    if (!p_adj)
        goto done;
    for (uint32_t r = 0; r < n; r++)
        if (m.alive[r]) {
            uint32_t p = m.queue[r], q = p_off[p];
            const uset_t *s = &m.nb[r];
            for (uint32_t c = 0; c < s->cap; c++)
                if (s->slot[c] != SLOT_EMPTY)
                    p_adj[q++] = m.queue[s->slot[c]];
            qsort(p_adj + p_off[p], q - p_off[p], sizeof *p_adj, sort_cmp_u32);
        }
    if (nodes->node_of_vertex) {
        p_nov = malloc(sizeof(uint32_t) * (nodes->vertex_count ? nodes->vertex_count : 1));
        if (!p_nov)
            goto done;
        for (uint32_t v = 0; v < nodes->vertex_count; v++) {
            uint32_t x = nodes->node_of_vertex[v];
            p_nov[v] = x == MESH_NONE ? MESH_NONE : part_of[rank[x]];
        }
    }
    if (part_of_node)
        for (uint32_t x = 0; x < n; x++)
            part_of_node[x] = part_of[rank[x]];
    err = 0;
    parts->node_count = np;
    parts->vertex_count = nodes->node_of_vertex ? nodes->vertex_count : 0;
    parts->node_of_vertex = p_nov;
    parts->adj_offset = p_off;
    parts->adj = p_adj;
    parts->curvature = p_curv;
    parts->area = p_area;
    if (rule_merges)
        memcpy(rule_merges, merges, sizeof merges);
    p_nov = p_off = p_adj = NULL;
    p_curv = p_area = NULL;

done:
    merger_free(&m);
    free(order);
    free(part_of);
    free(rank);
    free(p_nov);
    free(p_off);
    free(p_adj);
    free(p_curv);
    free(p_area);
    return err;
}
