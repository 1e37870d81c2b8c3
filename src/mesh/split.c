/* Split vertices for drawing and export, and the smoothing groups of their normals. */
#include "mesh/split.h"

#include "core/error.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int mesh_split_build(const mesh_t *m, mesh_split_t *out)
{
    memset(out, 0, sizeof *out);
    uint32_t nv = m->vertex_count, nf = m->face_count;
    const uint32_t *fu = m->look.face_uv;
    size_t n3 = 3 * (size_t)nf;
    out->faces = malloc(sizeof(uint32_t) * (n3 ? n3 : 1));
    if (!out->faces)
        return MT_ERR_NOMEM;
    if (!fu || !m->look.uv) {
        out->count = nv;
        out->source = malloc(sizeof(uint32_t) * (nv ? nv : 1));
        if (!out->source) {
            mesh_split_free(out);
            return MT_ERR_NOMEM;
        }
        for (uint32_t i = 0; i < nv; i++)
            out->source[i] = i;
        memcpy(out->faces, m->faces, sizeof(uint32_t) * n3);
        return 0;
    }
    /* The first uv index seen at each vertex keeps the vertex's own number;
     * another one makes a copy. `next` chains a vertex's copies (their
     * number of distinct coordinates is small: seams have two or three). */
    uint32_t cap = nv + 64;
    uint32_t *first_uv = malloc(sizeof(uint32_t) * (nv ? nv : 1));
    uint32_t *copy_uv = malloc(sizeof(uint32_t) * cap), *copy_next = malloc(sizeof(uint32_t) * cap);
    uint32_t *head = malloc(sizeof(uint32_t) * (nv ? nv : 1));
    out->source = malloc(sizeof(uint32_t) * cap);
    int err = first_uv && copy_uv && copy_next && head && out->source ? 0 : MT_ERR_NOMEM;
    for (uint32_t i = 0; !err && i < nv; i++) {
        first_uv[i] = UINT32_MAX;
        head[i] = MESH_NONE;
        out->source[i] = i;
    }
    uint32_t count = nv;
    for (size_t c = 0; !err && c < n3; c++) {
        uint32_t v = m->faces[c], u = fu[c];
        if (first_uv[v] == UINT32_MAX || first_uv[v] == u) {
            first_uv[v] = u;
            out->faces[c] = v;
            continue;
        }
        uint32_t s = head[v];
        while (s != MESH_NONE && copy_uv[s] != u)
            s = copy_next[s];
        if (s == MESH_NONE) {
            if (count == MESH_MAX_VERTICES) {
                err = MT_ERR_LIMIT;
                break;
            }
            if (count == cap) {
                uint32_t nc = cap > MESH_MAX_VERTICES / 2 ? MESH_MAX_VERTICES : 2 * cap;
                void *a = realloc(copy_uv, sizeof(uint32_t) * nc), *b = NULL, *e = NULL;
                if (a)
                    copy_uv = a;
                if (a && (b = realloc(copy_next, sizeof(uint32_t) * nc)) != NULL)
                    copy_next = b;
                if (b && (e = realloc(out->source, sizeof(uint32_t) * nc)) != NULL)
                    out->source = e;
                if (!e) {
                    err = MT_ERR_NOMEM;
                    break;
                }
                cap = nc;
            }
            s = count++;
            copy_uv[s] = u;
            copy_next[s] = head[v];
            head[v] = s;
            out->source[s] = v;
        }
        out->faces[c] = s;
    }
    if (!err) {
        out->count = count;
        out->uv = malloc(sizeof(float) * 2 * (size_t)(count ? count : 1));
        err = out->uv ? 0 : MT_ERR_NOMEM;
    }
    for (uint32_t i = 0; !err && i < count; i++) {
        uint32_t u = i < nv ? first_uv[i] : copy_uv[i];
        out->uv[2 * (size_t)i] = u == UINT32_MAX ? 0.0f : m->look.uv[2 * (size_t)u];
        out->uv[2 * (size_t)i + 1] = u == UINT32_MAX ? 0.0f : m->look.uv[2 * (size_t)u + 1];
    }
    free(first_uv);
    free(copy_uv);
    free(copy_next);
    free(head);
    if (err)
        mesh_split_free(out);
    return err;
}

void mesh_split_free(mesh_split_t *s)
{
    if (!s)
        return;
    free(s->source);
    free(s->faces);
    free(s->uv);
    memset(s, 0, sizeof *s);
}

/* Groups: vertices of one welded position with agreeing authored normals. */
static int assign_groups(const mesh_t *m, const mesh_topology_t *t, uint32_t *of_vertex, uint32_t *count)
{
    uint32_t nv = m->vertex_count;
    const float *an = m->look.normal;
    if (!an || !t || t->vertex_count != nv) {
        for (uint32_t i = 0; i < nv; i++)
            of_vertex[i] = i;
        *count = nv;
        return 0;
    }
    /* The vertices of each welded id, in vertex order (counting sort). */
    uint32_t nw = t->welded_count;
    uint32_t *off = calloc((size_t)nw + 1, sizeof(uint32_t)), *members = malloc(sizeof(uint32_t) * (nv ? nv : 1));
    if (!off || !members) {
        free(off);
        free(members);
        return MT_ERR_NOMEM;
    }
    for (uint32_t i = 0; i < nv; i++)
        off[t->weld[i] + 1]++;
    for (uint32_t w = 0; w < nw; w++)
        off[w + 1] += off[w];
    for (uint32_t i = 0; i < nv; i++)
        members[off[t->weld[i]]++] = i;
    for (uint32_t w = nw; w > 0; w--)
        off[w] = off[w - 1];
    off[0] = 0;
    /* A vertex joins the first earlier vertex of its position whose normal
     * agrees (that vertex's group), else starts a group. Groups are numbered
     * in vertex order, so the result does not depend on the welding order. */
    for (uint32_t i = 0; i < nv; i++)
        of_vertex[i] = MESH_NONE;
    uint32_t n = 0;
    for (uint32_t i = 0; i < nv; i++) {
        uint32_t w = t->weld[i];
        const float *a = an + 3 * (size_t)i;
        for (uint32_t k = off[w]; k < off[w + 1] && of_vertex[i] == MESH_NONE; k++) {
            uint32_t j = members[k];
            if (j >= i)
                break;
            const float *b = an + 3 * (size_t)j;
            if (a[0] * b[0] + a[1] * b[1] + a[2] * b[2] >= MESH_NORMAL_GROUP_COS)
                of_vertex[i] = of_vertex[j];
        }
        if (of_vertex[i] == MESH_NONE)
            of_vertex[i] = n++;
    }
    free(off);
    free(members);
    *count = n;
    return 0;
}

/* The CSR group -> faces of g->of_vertex over `faces`. */
static int build_face_lists(mesh_normal_groups_t *g, const uint32_t *faces, uint32_t nf)
{
    uint32_t ng = g->count;
    g->face_offset = calloc((size_t)ng + 1, sizeof(uint32_t));
    if (!g->face_offset)
        return MT_ERR_NOMEM;
    /* Two passes over the faces (count, fill); a face is listed once per
     * distinct group of its corners, faces ascending within a group. */
    for (int pass = 0; pass < 2; pass++) {
        if (pass == 1) {
            for (uint32_t k = 0; k < ng; k++)
                g->face_offset[k + 1] += g->face_offset[k];
            size_t total = g->face_offset[ng];
            g->faces = malloc(sizeof(uint32_t) * (total ? total : 1));
            if (!g->faces)
                return MT_ERR_NOMEM;
        }
        for (uint32_t f = 0; f < nf; f++) {
            uint32_t c3[3];
            for (int c = 0; c < 3; c++)
                c3[c] = g->of_vertex[faces[3 * (size_t)f + c]];
            for (int c = 0; c < 3; c++) {
                if ((c > 0 && c3[c] == c3[0]) || (c > 1 && c3[c] == c3[1]))
                    continue;
                if (pass == 0)
                    g->face_offset[c3[c] + 1]++;
                else
                    g->faces[g->face_offset[c3[c]]++] = f;
            }
        }
        if (pass == 1) {
            for (uint32_t k = ng; k > 0; k--)
                g->face_offset[k] = g->face_offset[k - 1];
            g->face_offset[0] = 0;
        }
    }
    return 0;
}

int mesh_normal_groups_build(const mesh_t *m, const mesh_topology_t *t, mesh_normal_groups_t *out)
{
    memset(out, 0, sizeof *out);
    uint32_t nv = m->vertex_count;
    out->vertex_count = nv;
    out->of_vertex = malloc(sizeof(uint32_t) * (nv ? nv : 1));
    if (!out->of_vertex || assign_groups(m, t, out->of_vertex, &out->count) ||
        build_face_lists(out, m->faces, m->face_count)) {
        mesh_normal_groups_free(out);
        return MT_ERR_NOMEM;
    }
    return 0;
}

int mesh_normal_groups_from(const uint32_t *of_vertex, uint32_t nv, uint32_t count, const uint32_t *faces, uint32_t nf,
                            mesh_normal_groups_t *out)
{
    memset(out, 0, sizeof *out);
    for (uint32_t i = 0; of_vertex && i < nv; i++)
        if (of_vertex[i] >= count)
            return MT_ERR_INVALID;
    for (size_t i = 0; i < 3 * (size_t)nf; i++)
        if (faces[i] >= nv)
            return MT_ERR_INVALID;
    out->vertex_count = nv;
    out->count = of_vertex ? count : nv;
    out->of_vertex = malloc(sizeof(uint32_t) * (nv ? nv : 1));
    if (!out->of_vertex) {
        mesh_normal_groups_free(out);
        return MT_ERR_NOMEM;
    }
    for (uint32_t i = 0; i < nv; i++)
        out->of_vertex[i] = of_vertex ? of_vertex[i] : i;
    if (build_face_lists(out, faces, nf)) {
        mesh_normal_groups_free(out);
        return MT_ERR_NOMEM;
    }
    return 0;
}

void mesh_normal_groups_free(mesh_normal_groups_t *g)
{
    if (!g)
        return;
    free(g->of_vertex);
    free(g->face_offset);
    free(g->faces);
    memset(g, 0, sizeof *g);
}

/* (b−a)×(c−a) of face f: |cross| is twice the area (Max 1999). One
 * function for the full and the incremental evaluation, so both give the
 * same bits. */
static inline void face_cross(const float *pos, const uint32_t *f, float out[3])
{
    const float *pa = pos + 3 * (size_t)f[0], *pb = pos + 3 * (size_t)f[1], *pc = pos + 3 * (size_t)f[2];
    float e1x = pb[0] - pa[0], e1y = pb[1] - pa[1], e1z = pb[2] - pa[2];
    float e2x = pc[0] - pa[0], e2y = pc[1] - pa[1], e2z = pc[2] - pa[2];
    out[0] = e1y * e2z - e1z * e2y;
    out[1] = e1z * e2x - e1x * e2z;
    out[2] = e1x * e2y - e1y * e2x;
}

/* The unit normal of the sum s, or (0,0,0) when there is none. */
static inline void store_normal(const float s[3], float *o)
{
    float mx = fmaxf(fabsf(s[0]), fmaxf(fabsf(s[1]), fabsf(s[2])));
    if (mx > 0.0f && isfinite(mx) && !isnan(s[0]) && !isnan(s[1]) && !isnan(s[2])) {
        float x = s[0] / mx, y = s[1] / mx, z = s[2] / mx;
        float inv = 1.0f / sqrtf(x * x + y * y + z * z);
        o[0] = x * inv, o[1] = y * inv, o[2] = z * inv;
    } else {
        o[0] = o[1] = o[2] = 0.0f;
    }
}

void mesh_normal_groups_eval(const mesh_normal_groups_t *g, const float *pos, const uint32_t *faces,
                             const uint32_t *which, uint32_t n, float *normals)
{
    uint32_t count = which ? n : g->count;
    for (uint32_t k = 0; k < count; k++) {
        uint32_t gi = which ? which[k] : k;
        /* Σ (b−a)×(c−a) over the group's faces: |cross| is twice the area, so
         * the sum is area weighted (as mesh_vertex_normals, Max 1999). A face
         * touching the group at two corners counts twice there, as it does
         * for one vertex used twice by a degenerate face in mesh_vertex_normals. */
        float s[3] = {0.0f, 0.0f, 0.0f};
        for (uint32_t j = g->face_offset[gi]; j < g->face_offset[gi + 1]; j++) {
            const uint32_t *f = faces + 3 * (size_t)g->faces[j];
            float c[3];
            face_cross(pos, f, c);
            int times = 0;
            for (int k3 = 0; k3 < 3; k3++)
                times += g->of_vertex[f[k3]] == gi;
            for (int t = 0; t < times; t++) {
                s[0] += c[0];
                s[1] += c[1];
                s[2] += c[2];
            }
        }
        store_normal(s, normals + 3 * (size_t)gi);
    }
}

/* ---- the incremental evaluation ------------------------------------------------ */

void mesh_normal_cache_free(mesh_normal_cache_t *c)
{
    if (!c)
        return;
    free(c->vf_offset);
    free(c->vf);
    free(c->gf_offset);
    free(c->gf);
    free(c->cross);
    free(c->face_mark);
    free(c->group_mark);
    free(c->face_list);
    free(c->group_list);
    memset(c, 0, sizeof *c);
}

/* Group gi's normal from the cached cross products, term by term as
 * mesh_normal_groups_eval sums them. */
static void cached_group_normal(const mesh_normal_cache_t *c, uint32_t gi, float *normals)
{
    float s[3] = {0.0f, 0.0f, 0.0f};
    for (uint32_t j = c->gf_offset[gi]; j < c->gf_offset[gi + 1]; j++) {
        const float *x = c->cross + 3 * (size_t)c->gf[j];
        s[0] += x[0];
        s[1] += x[1];
        s[2] += x[2];
    }
    store_normal(s, normals + 3 * (size_t)gi);
}

int mesh_normal_cache_build(const mesh_normal_groups_t *g, const uint32_t *faces, uint32_t nf, const float *pos,
                            mesh_normal_cache_t *c, float *normals)
{
    memset(c, 0, sizeof *c);
    uint32_t nv = g->vertex_count, ng = g->count;
    size_t gf_total = 0;
    for (uint32_t gi = 0; gi < ng; gi++)
        for (uint32_t j = g->face_offset[gi]; j < g->face_offset[gi + 1]; j++)
            for (int k = 0; k < 3; k++)
                gf_total += g->of_vertex[faces[3 * (size_t)g->faces[j] + k]] == gi;
    c->vertex_count = nv;
    c->face_count = nf;
    c->group_count = ng;
    c->vf_offset = calloc((size_t)nv + 1, sizeof(uint32_t));
    c->vf = malloc(sizeof(uint32_t) * (3 * (size_t)nf + 1));
    c->gf_offset = malloc(sizeof(uint32_t) * ((size_t)ng + 1));
    c->gf = malloc(sizeof(uint32_t) * (gf_total + 1));
    c->cross = malloc(sizeof(float) * (3 * (size_t)nf + 1));
    c->face_mark = calloc((size_t)nf + 1, 1);
    c->group_mark = calloc((size_t)ng + 1, 1);
    c->face_list = malloc(sizeof(uint32_t) * ((size_t)nf + 1));
    c->group_list = malloc(sizeof(uint32_t) * ((size_t)ng + 1));
    if (!c->vf_offset || !c->vf || !c->gf_offset || !c->gf || !c->cross || !c->face_mark || !c->group_mark ||
        !c->face_list || !c->group_list) {
        mesh_normal_cache_free(c);
        return MT_ERR_NOMEM;
    }
    /* Vertex -> incident faces, ascending, a face once per distinct corner. */
    for (uint32_t f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++) {
            const uint32_t *t = faces + 3 * (size_t)f;
            if ((k > 0 && t[k] == t[0]) || (k > 1 && t[k] == t[1]))
                continue;
            c->vf_offset[t[k] + 1]++;
        }
    for (uint32_t v = 0; v < nv; v++)
        c->vf_offset[v + 1] += c->vf_offset[v];
    for (uint32_t f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++) {
            const uint32_t *t = faces + 3 * (size_t)f;
            if ((k > 0 && t[k] == t[0]) || (k > 1 && t[k] == t[1]))
                continue;
            c->vf[c->vf_offset[t[k]]++] = f;
        }
    for (uint32_t v = nv; v > 0; v--)
        c->vf_offset[v] = c->vf_offset[v - 1];
    c->vf_offset[0] = 0;
    /* Group -> faces in mesh_normal_groups_eval's order, a face repeated once
     * per corner in the group: summing the list is eval's sum, term by term. */
    size_t at = 0;
    for (uint32_t gi = 0; gi < ng; gi++) {
        c->gf_offset[gi] = (uint32_t)at;
        for (uint32_t j = g->face_offset[gi]; j < g->face_offset[gi + 1]; j++)
            for (int k = 0; k < 3; k++)
                if (g->of_vertex[faces[3 * (size_t)g->faces[j] + k]] == gi)
                    c->gf[at++] = g->faces[j];
    }
    c->gf_offset[ng] = (uint32_t)at;
    for (uint32_t f = 0; f < nf; f++)
        face_cross(pos, faces + 3 * (size_t)f, c->cross + 3 * (size_t)f);
    for (uint32_t gi = 0; gi < ng; gi++)
        cached_group_normal(c, gi, normals);
    return 0;
}

uint32_t mesh_normal_cache_update(mesh_normal_cache_t *c, const mesh_normal_groups_t *g, const uint32_t *faces,
                                  const float *pos, const uint32_t *moved, uint32_t n, float *normals,
                                  const uint32_t **changed)
{
    uint32_t nfd = 0, ngd = 0;
    uint8_t *fm = c->face_mark, *gm = c->group_mark;
    uint32_t *fl = c->face_list, *gl = c->group_list;
    const uint32_t *of = g->of_vertex;
    /* 1. The faces around the moved vertices; a moved vertex's own group
     * changes even when no face has area (its position is drawn). */
    for (uint32_t k = 0; k < n; k++) {
        uint32_t v = moved[k];
        if (!gm[of[v]]) {
            gm[of[v]] = 1;
            gl[ngd++] = of[v];
        }
        for (uint32_t j = c->vf_offset[v]; j < c->vf_offset[v + 1]; j++) {
            uint32_t f = c->vf[j];
            if (!fm[f]) {
                fm[f] = 1;
                fl[nfd++] = f;
            }
        }
    }
    /* 2. Their cross products once each, and the groups of their corners
     * (every group whose sum has one of these faces in it). */
    for (uint32_t k = 0; k < nfd; k++) {
        uint32_t f = fl[k];
        const uint32_t *t = faces + 3 * (size_t)f;
        fm[f] = 0;
        face_cross(pos, t, c->cross + 3 * (size_t)f);
        for (int i = 0; i < 3; i++) {
            uint32_t gi = of[t[i]];
            if (!gm[gi]) {
                gm[gi] = 1;
                gl[ngd++] = gi;
            }
        }
    }
    /* 3. Those groups' sums, term by term as mesh_normal_groups_eval. */
    for (uint32_t k = 0; k < ngd; k++) {
        uint32_t gi = gl[k];
        gm[gi] = 0;
        cached_group_normal(c, gi, normals);
    }
    if (changed)
        *changed = gl;
    return ngd;
}
