/* Tests for the ECS core: entity ids, component storage, queries, deferred commands, phases. */
#include "helpers.h"

#include "ecs/ecs.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct pos {
    float x, y, z;
} pos_t;

typedef struct vel {
    float dx, dy, dz;
} vel_t;

typedef struct big {
    double v[64]; /* larger than one staging alignment unit */
} big_t;

/* A world with three components registered, shared by most tests. */
typedef struct fixture {
    ecs_world_t *w;
    ecs_comp_t pos, vel, tag;
} fixture_t;

static int setup(void **state)
{
    fixture_t *f = calloc(1, sizeof *f);
    if (!f)
        return -1;
    mt_diag_t diag = {0};
    if (ecs_world_create(NULL, &f->w, &diag) != 0)
        return -1;
    if (ecs_component_register(f->w, &ECS_COMPONENT_DESC(pos_t), &f->pos) ||
        ecs_component_register(f->w, &ECS_COMPONENT_DESC(vel_t), &f->vel) ||
        ecs_component_register(f->w, &(ecs_component_desc_t){.name = "selected"}, &f->tag))
        return -1;
    *state = f;
    return 0;
}

static int teardown(void **state)
{
    fixture_t *f = *state;
    ecs_world_destroy(&f->w);
    assert_null(f->w);
    free(f);
    return 0;
}

/* ---- world -------------------------------------------------------------- */

static void test_ecs_world_desc_defaults_and_limits(void **state)
{
    (void)state;
    ecs_world_t *w = NULL;
    mt_diag_t diag = {0};
    assert_int_equal(ecs_world_create(&(ecs_world_desc_t){0}, &w, &diag), 0);
    assert_non_null(w);
    ecs_world_destroy(&w);
    assert_null(w);
    ecs_world_destroy(&w); /* NULL-safe */
    ecs_world_destroy(NULL);

    assert_int_equal(
        ecs_world_create(&(ecs_world_desc_t){.max_entities = ECS_MAX_ENTITIES_LIMIT + 1}, &w,
                         &diag),
        MT_ERR_RANGE);
    assert_null(w);
    assert_non_null(strstr(diag.msg, "max_entities"));
    assert_int_equal(
        ecs_world_create(&(ecs_world_desc_t){.max_components = ECS_MAX_COMPONENTS_LIMIT + 1}, &w,
                         &diag),
        MT_ERR_RANGE);
    assert_non_null(strstr(diag.msg, "max_components"));
    assert_int_equal(
        ecs_world_create(&(ecs_world_desc_t){.max_systems = ECS_MAX_SYSTEMS_LIMIT + 1}, &w, &diag),
        MT_ERR_RANGE);
    assert_non_null(strstr(diag.msg, "max_systems"));
    assert_int_equal(ecs_world_create(NULL, NULL, &diag), MT_ERR_INVALID);
}

/* ---- entities ----------------------------------------------------------- */

static void test_ecs_stale_id_after_destroy(void **state)
{
    fixture_t *f = *state;
    ecs_entity_t e = ecs_create(f->w);
    assert_true(e.id != 0);
    assert_true(ecs_is_alive(f->w, e));
    pos_t *p = ecs_add(f->w, e, f->pos);
    assert_non_null(p);
    p->x = 7.0f;

    assert_int_equal(ecs_destroy(f->w, e), 0);
    assert_false(ecs_is_alive(f->w, e));
    assert_int_equal(ecs_component_count(f->w, f->pos), 0);

    /* Every use of the stale id is refused with the exact code. */
    assert_null(ecs_get(f->w, e, f->pos));
    assert_int_equal(ecs_last_error(f->w), MT_ERR_STALE);
    assert_non_null(strstr(ecs_last_error_msg(f->w), "not alive"));
    assert_null(ecs_add(f->w, e, f->pos));
    assert_int_equal(ecs_last_error(f->w), MT_ERR_STALE);
    assert_int_equal(ecs_remove(f->w, e, f->pos), MT_ERR_STALE);
    assert_int_equal(ecs_set(f->w, e, f->pos, &(pos_t){0}, sizeof(pos_t)), MT_ERR_STALE);
    assert_int_equal(ecs_destroy(f->w, e), MT_ERR_STALE);
    assert_false(ecs_has(f->w, e, f->pos));
    assert_int_equal(ecs_component_count(f->w, f->pos), 0);
}

static void test_ecs_generation_reuse(void **state)
{
    fixture_t *f = *state;
    ecs_entity_t a = ecs_create(f->w);
    ecs_add(f->w, a, f->pos);
    assert_int_equal(ecs_destroy(f->w, a), 0);

    /* The freed slot is reused with the next generation. */
    ecs_entity_t b = ecs_create(f->w);
    assert_int_equal(ecs_entity_index(b), ecs_entity_index(a));
    assert_int_equal(ecs_entity_generation(b), ecs_entity_generation(a) + 1);
    assert_false(ecs_entity_eq(a, b));
    assert_true(ecs_is_alive(f->w, b));
    assert_false(ecs_is_alive(f->w, a));
    /* The new entity does not inherit the old one's components. */
    assert_false(ecs_has(f->w, b, f->pos));
    assert_null(ecs_get(f->w, b, f->pos));
    assert_int_equal(ecs_last_error(f->w), 0);
    /* The old id cannot touch the new entity. */
    assert_int_equal(ecs_destroy(f->w, a), MT_ERR_STALE);
    assert_true(ecs_is_alive(f->w, b));
    assert_null(ecs_add(f->w, a, f->vel));
    assert_false(ecs_has(f->w, b, f->vel));
}

static void test_ecs_invalid_ids_are_not_alive(void **state)
{
    fixture_t *f = *state;
    assert_false(ecs_is_alive(f->w, ECS_ENTITY_NULL));
    assert_false(
        ecs_is_alive(f->w, (ecs_entity_t){((uint64_t)1 << 32) | 1000000u})); /* never issued */
    ecs_entity_t e = ecs_create(f->w);
    /* Same index, wrong generation (forged). */
    assert_false(ecs_is_alive(f->w, (ecs_entity_t){e.id + ((uint64_t)1 << 32)}));
    assert_false(
        ecs_is_alive(f->w, (ecs_entity_t){(uint64_t)ecs_entity_index(e)})); /* generation 0 */
    assert_false(ecs_is_alive(NULL, e));
    assert_int_equal(ecs_destroy(f->w, ECS_ENTITY_NULL), MT_ERR_STALE);
}

static void test_ecs_entity_limit(void **state)
{
    (void)state;
    ecs_world_t *w = NULL;
    assert_int_equal(ecs_world_create(&(ecs_world_desc_t){.max_entities = 3}, &w, NULL), 0);
    ecs_entity_t e[3];
    for (int i = 0; i < 3; i++) {
        e[i] = ecs_create(w);
        assert_true(ecs_is_alive(w, e[i]));
    }
    ecs_entity_t extra = ecs_create(w);
    assert_true(ecs_entity_eq(extra, ECS_ENTITY_NULL));
    assert_int_equal(ecs_last_error(w), MT_ERR_LIMIT);
    assert_non_null(strstr(ecs_last_error_msg(w), "max_entities"));
    assert_int_equal(ecs_entity_count(w), 3);
    /* Freeing one makes room again. */
    assert_int_equal(ecs_destroy(w, e[1]), 0);
    assert_true(ecs_is_alive(w, ecs_create(w)));
    assert_int_equal(ecs_last_error(w), 0);
    ecs_world_destroy(&w);
}

/* ---- components --------------------------------------------------------- */

static void test_ecs_component_register_errors(void **state)
{
    fixture_t *f = *state;
    ecs_comp_t c;
    assert_int_equal(ecs_component_register(f->w, &ECS_COMPONENT_DESC(pos_t), &c), MT_ERR_INVALID);
    assert_int_equal(c.id, 0);
    assert_non_null(strstr(ecs_last_error_msg(f->w), "already registered"));
    assert_int_equal(ecs_component_register(f->w, &(ecs_component_desc_t){.size = 4}, &c),
                     MT_ERR_INVALID);
    assert_int_equal(
        ecs_component_register(f->w, &(ecs_component_desc_t){.name = "", .size = 4}, &c),
        MT_ERR_INVALID);
    assert_int_equal(
        ecs_component_register(
            f->w, &(ecs_component_desc_t){.name = "a_name_that_is_much_longer_than_32_bytes"}, &c),
        MT_ERR_INVALID);
    assert_int_equal(
        ecs_component_register(
            f->w, &(ecs_component_desc_t){.name = "huge", .size = ECS_COMPONENT_SIZE_LIMIT + 1},
            &c),
        MT_ERR_INVALID);
    assert_int_equal(ecs_component_register(f->w, NULL, &c), MT_ERR_INVALID);

    assert_int_equal(ecs_component_lookup(f->w, "vel_t").id, f->vel.id);
    assert_string_equal(ecs_component_name(f->w, f->vel), "vel_t");
    assert_int_equal(ecs_component_size(f->w, f->vel), sizeof(vel_t));
    assert_int_equal(ecs_component_lookup(f->w, "nope").id, 0);
    assert_int_equal(ecs_last_error(f->w), MT_ERR_NOENT);
    assert_null(ecs_component_name(f->w, (ecs_comp_t){99}));

    ecs_world_t *w = NULL;
    assert_int_equal(ecs_world_create(&(ecs_world_desc_t){.max_components = 1}, &w, NULL), 0);
    assert_int_equal(ecs_component_register(w, &ECS_COMPONENT_DESC(pos_t), &c), 0);
    assert_int_equal(ecs_component_register(w, &ECS_COMPONENT_DESC(vel_t), &c), MT_ERR_LIMIT);
    ecs_world_destroy(&w);
}

static void test_ecs_unknown_component_is_an_error(void **state)
{
    fixture_t *f = *state;
    ecs_entity_t e = ecs_create(f->w);
    ecs_comp_t bogus = {42};
    assert_null(ecs_add(f->w, e, bogus));
    assert_int_equal(ecs_last_error(f->w), MT_ERR_INVALID);
    assert_null(ecs_get(f->w, e, bogus));
    assert_int_equal(ecs_last_error(f->w), MT_ERR_INVALID);
    assert_null(ecs_get(f->w, e, (ecs_comp_t){0}));
    assert_int_equal(ecs_last_error(f->w), MT_ERR_INVALID);
    assert_int_equal(ecs_remove(f->w, e, bogus), MT_ERR_INVALID);
    assert_false(ecs_has(f->w, e, bogus));
    assert_int_equal(ecs_set(f->w, e, f->pos, &(vel_t){0}, 1), MT_ERR_INVALID); /* size mismatch */
    assert_int_equal(ecs_set(f->w, e, f->pos, NULL, sizeof(pos_t)), MT_ERR_INVALID);
    assert_false(ecs_has(f->w, e, f->pos));
}

static void test_ecs_add_get_remove(void **state)
{
    fixture_t *f = *state;
    ecs_entity_t e = ecs_create(f->w);
    pos_t *p = ecs_add(f->w, e, f->pos);
    assert_non_null(p);
    assert_true(p->x == 0.0f && p->y == 0.0f && p->z == 0.0f); /* zeroed */
    p->y = 3.0f;
    assert_true(ecs_has(f->w, e, f->pos));
    assert_ptr_equal(ecs_get(f->w, e, f->pos), p);
    /* Adding again keeps the value. */
    pos_t *again = ecs_add(f->w, e, f->pos);
    assert_true(again->y == 3.0f);
    assert_int_equal(ecs_component_count(f->w, f->pos), 1);
    /* ecs_set overwrites. */
    assert_int_equal(ecs_set(f->w, e, f->pos, &(pos_t){1, 2, 3}, sizeof(pos_t)), 0);
    assert_true(((pos_t *)ecs_get(f->w, e, f->pos))->z == 3.0f);
    /* Missing component: NULL but not an error. */
    assert_null(ecs_get(f->w, e, f->vel));
    assert_int_equal(ecs_last_error(f->w), 0);

    assert_int_equal(ecs_remove(f->w, e, f->pos), 0);
    assert_false(ecs_has(f->w, e, f->pos));
    assert_null(ecs_get(f->w, e, f->pos));
    assert_int_equal(ecs_remove(f->w, e, f->pos), 0); /* no-op */
    assert_int_equal(ecs_component_count(f->w, f->pos), 0);
    /* Re-adding after a remove starts from zero again. */
    p = ecs_add(f->w, e, f->pos);
    assert_true(p->y == 0.0f);

    /* Tags have presence only. */
    assert_non_null(ecs_add(f->w, e, f->tag));
    assert_true(ecs_has(f->w, e, f->tag));
    assert_int_equal(ecs_set(f->w, e, f->tag, NULL, 0), 0);
    assert_int_equal(ecs_remove(f->w, e, f->tag), 0);
    assert_false(ecs_has(f->w, e, f->tag));
}

static void test_ecs_values_survive_swap_remove_and_growth(void **state)
{
    fixture_t *f = *state;
    enum { N = 300 }; /* more than the initial capacity, so the store grows */
    ecs_entity_t e[N];
    for (int i = 0; i < N; i++) {
        e[i] = ecs_create(f->w);
        pos_t *p = ecs_add(f->w, e[i], f->pos);
        assert_non_null(p);
        p->x = (float)i;
    }
    for (int i = 0; i < N; i += 2)
        assert_int_equal(ecs_remove(f->w, e[i], f->pos), 0);
    for (int i = 0; i < N; i += 3)
        if (i % 2)
            assert_int_equal(ecs_destroy(f->w, e[i]), 0);
    uint32_t expected = 0;
    for (int i = 0; i < N; i++) {
        bool keep = (i % 2) && (i % 3);
        assert_int_equal(ecs_has(f->w, e[i], f->pos), keep);
        if (keep) {
            expected++;
            assert_true(((pos_t *)ecs_get(f->w, e[i], f->pos))->x == (float)i);
        }
    }
    assert_int_equal(ecs_component_count(f->w, f->pos), expected);
}

static void test_ecs_singleton(void **state)
{
    fixture_t *f = *state;
    pos_t *p = ecs_singleton_add(f->w, f->pos);
    assert_non_null(p);
    p->x = 5.0f;
    assert_ptr_equal(ecs_singleton_get(f->w, f->pos), p);
    ecs_entity_t s = ecs_singleton_entity(f->w);
    assert_true(ecs_is_alive(f->w, s));
    assert_true(ecs_entity_eq(s, ecs_singleton_entity(f->w)));
    assert_int_equal(ecs_destroy(f->w, s), MT_ERR_USAGE);
    assert_true(ecs_is_alive(f->w, s));
    assert_null(ecs_singleton_get(f->w, f->vel));
}

/* ---- queries ------------------------------------------------------------ */

static void test_ecs_query_matches_component_sets(void **state)
{
    fixture_t *f = *state;
    /* Entity i gets pos if bit 0, vel if bit 1, tag if bit 2. */
    enum { N = 64 };
    ecs_entity_t e[N];
    for (int i = 0; i < N; i++) {
        e[i] = ecs_create(f->w);
        if (i & 1)
            ((pos_t *)ecs_add(f->w, e[i], f->pos))->x = (float)i;
        if (i & 2)
            ((vel_t *)ecs_add(f->w, e[i], f->vel))->dx = (float)(100 + i);
        if (i & 4)
            ecs_add(f->w, e[i], f->tag);
    }
    /* A few pos-only entities more, so vel is the smaller set and drives. */
    for (int i = 0; i < 10; i++)
        ecs_add(f->w, ecs_create(f->w), f->pos);

    int seen[N] = {0};
    int visits = 0;
    ecs_iter_t it;
    assert_int_equal(ecs_query_iter(f->w, &(ecs_query_desc_t){.with = {f->pos, f->vel}}, &it), 0);
    assert_int_equal(it.n_fields, 2);
    while (ecs_iter_next(&it)) {
        uint32_t idx = 0;
        while (idx < N && !ecs_entity_eq(e[idx], it.entity))
            idx++;
        assert_true(idx < N);
        seen[idx]++;
        visits++;
        /* Fields come in desc.with order, whichever set drives. */
        const pos_t *p = ecs_iter_field(&it, 0);
        const vel_t *v = ecs_iter_field(&it, 1);
        assert_true(p->x == (float)idx);
        assert_true(v->dx == (float)(100 + idx));
        assert_null(ecs_iter_field(&it, 2));
    }
    assert_false(ecs_is_deferred(f->w));
    for (int i = 0; i < N; i++)
        assert_int_equal(seen[i], (i & 3) == 3 ? 1 : 0);
    assert_int_equal(visits, N / 4);

    /* with + without. */
    memset(seen, 0, sizeof seen);
    assert_int_equal(
        ecs_query_iter(f->w, &(ecs_query_desc_t){.with = {f->vel}, .without = {f->tag}}, &it), 0);
    while (ecs_iter_next(&it)) {
        uint32_t idx = 0;
        while (idx < N && !ecs_entity_eq(e[idx], it.entity))
            idx++;
        assert_true(idx < N);
        seen[idx]++;
    }
    for (int i = 0; i < N; i++)
        assert_int_equal(seen[i], ((i & 2) && !(i & 4)) ? 1 : 0);

    assert_int_equal(ecs_query_count(f->w, &(ecs_query_desc_t){.with = {f->pos}}), N / 2 + 10);
    assert_int_equal(ecs_query_count(f->w, &(ecs_query_desc_t){.with = {f->tag, f->pos, f->vel}}),
                     N / 8);
    assert_int_equal(
        ecs_query_count(f->w, &(ecs_query_desc_t){.with = {f->pos}, .without = {f->pos}}), 0);
}

static void test_ecs_query_invalid_desc(void **state)
{
    fixture_t *f = *state;
    ecs_add(f->w, ecs_create(f->w), f->pos);
    ecs_iter_t it;
    assert_int_equal(ecs_query_iter(f->w, &(ecs_query_desc_t){.with = {f->pos, {77}}}, &it),
                     MT_ERR_INVALID);
    assert_int_equal(it.err, MT_ERR_INVALID);
    assert_non_null(strstr(ecs_last_error_msg(f->w), "with[1]"));
    assert_false(ecs_iter_next(&it));
    assert_false(ecs_is_deferred(f->w)); /* a failed iterator holds no deferral */
    assert_int_equal(
        ecs_query_iter(f->w, &(ecs_query_desc_t){.with = {f->pos}, .without = {{77}}}, &it),
        MT_ERR_INVALID);
    assert_non_null(strstr(ecs_last_error_msg(f->w), "without[0]"));
    assert_int_equal(ecs_query_iter(f->w, &(ecs_query_desc_t){0}, &it), MT_ERR_INVALID);
    assert_int_equal(ecs_query_iter(f->w, NULL, &it), MT_ERR_INVALID);
    assert_int_equal(ecs_query_count(f->w, &(ecs_query_desc_t){0}), 0);
    assert_int_equal(ecs_last_error(f->w), MT_ERR_INVALID);
    assert_int_equal(ecs_query_each(f->w, &(ecs_query_desc_t){.with = {f->pos}}, NULL, NULL),
                     MT_ERR_INVALID);
    assert_false(ecs_is_deferred(f->w));
}

/* ---- deferred structural changes ------------------------------------------ */

static void test_ecs_add_remove_during_iteration_is_deferred(void **state)
{
    fixture_t *f = *state;
    enum { N = 50 };
    ecs_entity_t e[N];
    for (int i = 0; i < N; i++) {
        e[i] = ecs_create(f->w);
        ((pos_t *)ecs_add(f->w, e[i], f->pos))->x = (float)i;
    }

    int visits[N] = {0};
    ecs_iter_t it;
    assert_int_equal(ecs_query_iter(f->w, &(ecs_query_desc_t){.with = {f->pos}}, &it), 0);
    while (ecs_iter_next(&it)) {
        assert_true(ecs_is_deferred(f->w));
        const pos_t *p = it.fields[0];
        int i = (int)p->x;
        visits[i]++;
        /* Add vel to every entity, writing through the staging pointer. */
        vel_t *v = ecs_add(f->w, it.entity, f->vel);
        assert_non_null(v);
        assert_true(v->dx == 0.0f);
        v->dx = (float)(i * 10);
        /* Not visible before the flush. */
        assert_false(ecs_has(f->w, it.entity, f->vel));
        assert_null(ecs_get(f->w, it.entity, f->vel));
        /* Remove pos from even ones: still visible (and iteration unaffected). */
        if (i % 2 == 0) {
            assert_int_equal(ecs_remove(f->w, it.entity, f->pos), 0);
            assert_true(ecs_has(f->w, it.entity, f->pos));
        }
        assert_int_equal(ecs_component_count(f->w, f->pos), N);
    }
    /* The flush happened when the iteration ended. */
    assert_false(ecs_is_deferred(f->w));
    for (int i = 0; i < N; i++) {
        assert_int_equal(visits[i], 1); /* each once, despite the removals */
        const vel_t *v = ecs_get(f->w, e[i], f->vel);
        assert_non_null(v);
        assert_true(v->dx == (float)(i * 10)); /* staged data was copied */
        assert_int_equal(ecs_has(f->w, e[i], f->pos), i % 2 != 0);
    }
    assert_int_equal(ecs_component_count(f->w, f->vel), N);
    assert_int_equal(ecs_component_count(f->w, f->pos), N / 2);
}

static void test_ecs_created_during_iteration_not_visited(void **state)
{
    fixture_t *f = *state;
    enum { N = 20 };
    for (int i = 0; i < N; i++)
        ecs_add(f->w, ecs_create(f->w), f->pos);
    int visits = 0;
    ecs_entity_t made[N];
    ecs_iter_t it;
    ecs_query_iter(f->w, &(ecs_query_desc_t){.with = {f->pos}}, &it);
    while (ecs_iter_next(&it)) {
        /* Creation is immediate: the id is usable at once. */
        made[visits] = ecs_create(f->w);
        assert_true(ecs_is_alive(f->w, made[visits]));
        pos_t *p = ecs_add(f->w, made[visits], f->pos);
        assert_non_null(p);
        p->x = -1.0f;
        assert_int_equal(ecs_set(f->w, made[visits], f->vel, &(vel_t){.dy = 2.0f}, sizeof(vel_t)),
                         0);
        visits++;
        assert_true(visits <= N);
    }
    assert_int_equal(visits, N);
    assert_int_equal(ecs_query_count(f->w, &(ecs_query_desc_t){.with = {f->pos}}), 2 * N);
    for (int i = 0; i < N; i++) {
        assert_true(((pos_t *)ecs_get(f->w, made[i], f->pos))->x == -1.0f);
        assert_true(((vel_t *)ecs_get(f->w, made[i], f->vel))->dy == 2.0f);
    }
}

static void test_ecs_destroy_during_iteration_is_deferred(void **state)
{
    fixture_t *f = *state;
    enum { N = 30 };
    ecs_entity_t e[N];
    for (int i = 0; i < N; i++) {
        e[i] = ecs_create(f->w);
        ((pos_t *)ecs_add(f->w, e[i], f->pos))->x = (float)i;
        ecs_add(f->w, e[i], f->vel);
    }
    int visits[N] = {0};
    ecs_iter_t it;
    ecs_query_iter(f->w, &(ecs_query_desc_t){.with = {f->pos, f->vel}}, &it);
    while (ecs_iter_next(&it)) {
        int i = (int)((pos_t *)it.fields[0])->x;
        visits[i]++;
        assert_int_equal(ecs_destroy(f->w, it.entity), 0);
        /* Still alive (with its data) until the flush. */
        assert_true(ecs_is_alive(f->w, it.entity));
        assert_non_null(ecs_get(f->w, it.entity, f->pos));
        /* Commands after the destroy are dropped at the flush. */
        assert_non_null(ecs_add(f->w, it.entity, f->tag));
    }
    for (int i = 0; i < N; i++) {
        assert_int_equal(visits[i], 1);
        assert_false(ecs_is_alive(f->w, e[i]));
    }
    assert_int_equal(ecs_component_count(f->w, f->pos), 0);
    assert_int_equal(ecs_component_count(f->w, f->vel), 0);
    assert_int_equal(ecs_component_count(f->w, f->tag), 0);
    assert_int_equal(ecs_entity_count(f->w), 0);
}

static void test_ecs_deferred_add_replaces_existing_value(void **state)
{
    fixture_t *f = *state;
    ecs_entity_t e = ecs_create(f->w);
    ((pos_t *)ecs_add(f->w, e, f->pos))->x = 1.0f;
    ecs_comp_t bigc;
    assert_int_equal(ecs_component_register(f->w, &ECS_COMPONENT_DESC(big_t), &bigc), 0);

    ecs_defer_begin(f->w);
    assert_true(ecs_is_deferred(f->w));
    pos_t *staged = ecs_add(f->w, e, f->pos);
    assert_non_null(staged);
    assert_ptr_not_equal(staged, ecs_get(f->w, e, f->pos)); /* staging copy, not storage */
    assert_true(staged->x == 0.0f);
    staged->y = 9.0f;
    /* Many staged values: they must not move (blocks never realloc). */
    big_t *bigs[400];
    ecs_entity_t be[400];
    for (int i = 0; i < 400; i++) {
        be[i] = ecs_create(f->w);
        bigs[i] = ecs_add(f->w, be[i], bigc);
        assert_non_null(bigs[i]);
        bigs[i]->v[0] = i;
        bigs[i]->v[63] = -i;
    }
    /* remove then add in one batch: applied in order, so it ends present. */
    assert_int_equal(ecs_remove(f->w, e, f->vel), 0);
    ecs_add(f->w, e, f->vel);
    assert_int_equal(ecs_defer_end(f->w), 0);
    assert_false(ecs_is_deferred(f->w));

    const pos_t *p = ecs_get(f->w, e, f->pos);
    assert_true(p->x == 0.0f && p->y == 9.0f); /* staged value replaced the old one */
    assert_true(ecs_has(f->w, e, f->vel));
    for (int i = 0; i < 400; i++) {
        const big_t *b = ecs_get(f->w, be[i], bigc);
        assert_non_null(b);
        assert_true(b->v[0] == i && b->v[63] == -i);
    }

    /* Buffers are reused by the next batch. */
    ecs_defer_begin(f->w);
    ((pos_t *)ecs_add(f->w, e, f->pos))->z = 4.0f;
    assert_int_equal(ecs_defer_end(f->w), 0);
    assert_true(((pos_t *)ecs_get(f->w, e, f->pos))->z == 4.0f);

    assert_int_equal(ecs_defer_end(f->w), MT_ERR_USAGE); /* unbalanced */
}

static void test_ecs_nested_iteration_flushes_at_outermost(void **state)
{
    fixture_t *f = *state;
    enum { N = 5 };
    for (int i = 0; i < N; i++) {
        ecs_entity_t e = ecs_create(f->w);
        ecs_add(f->w, e, f->pos);
        ecs_add(f->w, e, f->vel);
    }
    int inner_total = 0;
    ecs_iter_t outer;
    ecs_query_iter(f->w, &(ecs_query_desc_t){.with = {f->pos}}, &outer);
    while (ecs_iter_next(&outer)) {
        ecs_iter_t inner;
        ecs_query_iter(f->w, &(ecs_query_desc_t){.with = {f->vel}}, &inner);
        while (ecs_iter_next(&inner)) {
            inner_total++;
            ecs_add(f->w, inner.entity, f->tag);
        }
        /* The inner iteration ended but the outer one still defers. */
        assert_true(ecs_is_deferred(f->w));
        assert_int_equal(ecs_component_count(f->w, f->tag), 0);
    }
    assert_int_equal(inner_total, N * N);
    assert_false(ecs_is_deferred(f->w));
    assert_int_equal(ecs_component_count(f->w, f->tag), N);
}

static void test_ecs_iter_fini_after_break_flushes(void **state)
{
    fixture_t *f = *state;
    for (int i = 0; i < 10; i++)
        ecs_add(f->w, ecs_create(f->w), f->pos);
    ecs_iter_t it;
    ecs_query_iter(f->w, &(ecs_query_desc_t){.with = {f->pos}}, &it);
    int n = 0;
    while (ecs_iter_next(&it)) {
        ecs_add(f->w, it.entity, f->tag);
        if (++n == 3)
            break;
    }
    assert_true(ecs_is_deferred(f->w));
    ecs_iter_fini(&it);
    ecs_iter_fini(&it); /* idempotent */
    assert_false(ecs_is_deferred(f->w));
    assert_int_equal(ecs_component_count(f->w, f->tag), 3);
    assert_false(ecs_iter_next(&it));
}

typedef struct each_ctx {
    ecs_comp_t vel;
    int n;
} each_ctx_t;

static void each_add_vel(ecs_iter_t *it, void *user)
{
    each_ctx_t *c = user;
    c->n++;
    ((vel_t *)ecs_add(it->world, it->entity, c->vel))->dz = 1.0f;
}

static void test_ecs_query_each_callback(void **state)
{
    fixture_t *f = *state;
    for (int i = 0; i < 7; i++)
        ecs_add(f->w, ecs_create(f->w), f->pos);
    each_ctx_t c = {.vel = f->vel};
    assert_int_equal(ecs_query_each(f->w, &(ecs_query_desc_t){.with = {f->pos}}, each_add_vel, &c),
                     0);
    assert_int_equal(c.n, 7);
    assert_false(ecs_is_deferred(f->w));
    assert_int_equal(ecs_query_count(f->w, &(ecs_query_desc_t){.with = {f->pos, f->vel}}), 7);
}

/* ---- systems and phases --------------------------------------------------- */

typedef struct order_log {
    char seq[64];
    int n;
    double dt;
} order_log_t;

typedef struct sys_ctx {
    order_log_t *log;
    char mark;
} sys_ctx_t;

static void sys_mark(ecs_world_t *w, void *user, double dt)
{
    (void)w;
    sys_ctx_t *c = user;
    c->log->seq[c->log->n++] = c->mark;
    c->log->dt = dt;
}

static void test_ecs_phase_order_and_declaration_order(void **state)
{
    fixture_t *f = *state;
    order_log_t log = {0};
    /* Registered in scrambled phase order; within a phase, declaration order. */
    sys_ctx_t ctx[] = {
        {&log, 'R'}, /* render */
        {&log, 'i'}, /* input, 1st */
        {&log, 's'}, /* solve */
        {&log, 'I'}, /* input, 2nd */
        {&log, 'a'}, /* animation */
        {&log, 'g'}, /* controls */
        {&log, 'c'}, /* volume */
        {&log, 'j'}, /* input, 3rd */
        {&log, 'x'}, /* disabled */
    };
    ecs_phase_t phase[] = {ECS_PHASE_RENDER, ECS_PHASE_INPUT,     ECS_PHASE_SOLVE,
                           ECS_PHASE_INPUT,  ECS_PHASE_ANIMATION, ECS_PHASE_CONTROLS,
                           ECS_PHASE_VOLUME, ECS_PHASE_INPUT,     ECS_PHASE_TOUCH};
    ecs_system_t ids[9];
    for (int i = 0; i < 9; i++) {
        char name[16];
        snprintf(name, sizeof name, "sys_%c", ctx[i].mark);
        assert_int_equal(ecs_system_register(
                             f->w,
                             &(ecs_system_desc_t){
                                 .name = name, .phase = phase[i], .fn = sys_mark, .user = &ctx[i]},
                             &ids[i]),
                         0);
        assert_true(ids[i].id != 0);
    }
    assert_int_equal(ecs_system_set_enabled(f->w, ids[8], false), 0);

    assert_int_equal(ecs_progress(f->w, 0.016), 0);
    assert_string_equal(log.seq, "iIjgscaR");
    assert_true(log.dt == 0.016);
    assert_int_equal(ecs_frame_count(f->w), 1);

    /* Same order every frame; re-enabled system runs in its phase (touch). */
    assert_int_equal(ecs_system_set_enabled(f->w, ids[8], true), 0);
    memset(&log, 0, sizeof log);
    assert_int_equal(ecs_progress(f->w, 0.5), 0);
    assert_string_equal(log.seq, "iIjgxscaR");
    assert_int_equal(ecs_frame_count(f->w), 2);
    assert_int_equal(ecs_system_set_enabled(f->w, (ecs_system_t){99}, true), MT_ERR_INVALID);
}

static void test_ecs_phase_names(void **state)
{
    (void)state;
    assert_string_equal(ecs_phase_name(ECS_PHASE_INPUT), "input");
    assert_string_equal(ecs_phase_name(ECS_PHASE_ROI_BIND), "roi_bind");
    assert_string_equal(ecs_phase_name(ECS_PHASE_RENDER), "render");
    assert_string_equal(ecs_phase_name(ECS_PHASE_COUNT), "?");
    for (int p = 0; p < ECS_PHASE_COUNT; p++)
        assert_string_not_equal(ecs_phase_name((ecs_phase_t)p), "?");
}

static void test_ecs_system_register_errors(void **state)
{
    fixture_t *f = *state;
    ecs_system_t s;
    assert_int_equal(ecs_system_register(f->w, &(ecs_system_desc_t){.name = "a"}, &s),
                     MT_ERR_INVALID);
    assert_non_null(strstr(ecs_last_error_msg(f->w), "fn"));
    assert_int_equal(ecs_system_register(f->w, &(ecs_system_desc_t){.fn = sys_mark}, &s),
                     MT_ERR_INVALID);
    assert_int_equal(
        ecs_system_register(
            f->w, &(ecs_system_desc_t){.name = "a", .fn = sys_mark, .phase = ECS_PHASE_COUNT}, &s),
        MT_ERR_INVALID);
    assert_non_null(strstr(ecs_last_error_msg(f->w), "phase"));
    assert_int_equal(ecs_system_register(
                         f->w, &(ecs_system_desc_t){.name = "a", .fn = sys_mark, .phase = -1}, &s),
                     MT_ERR_INVALID);
    order_log_t log = {0};
    sys_ctx_t c = {&log, 'a'};
    assert_int_equal(ecs_system_register(
                         f->w, &(ecs_system_desc_t){.name = "a", .fn = sys_mark, .user = &c}, &s),
                     0);
    assert_int_equal(ecs_system_register(
                         f->w, &(ecs_system_desc_t){.name = "a", .fn = sys_mark, .user = &c}, &s),
                     MT_ERR_INVALID);
    assert_int_equal(s.id, 0);
    assert_int_equal(ecs_system_register(f->w, NULL, &s), MT_ERR_INVALID);

    ecs_world_t *w = NULL;
    assert_int_equal(ecs_world_create(&(ecs_world_desc_t){.max_systems = 1}, &w, NULL), 0);
    assert_int_equal(
        ecs_system_register(w, &(ecs_system_desc_t){.name = "a", .fn = sys_mark, .user = &c}, &s),
        0);
    assert_int_equal(
        ecs_system_register(w, &(ecs_system_desc_t){.name = "b", .fn = sys_mark, .user = &c}, &s),
        MT_ERR_LIMIT);
    ecs_world_destroy(&w);
}

/* A system in INPUT adds vel (deferred, inside an iteration); the GESTURE
 * system must see it: commands are flushed between systems. */
typedef struct flush_ctx {
    fixture_t *f;
    uint32_t seen_by_second;
    bool leave_open;
    int reentrant_rc;
} flush_ctx_t;

static void sys_add_vel(ecs_world_t *w, void *user, double dt)
{
    (void)dt;
    flush_ctx_t *c = user;
    ecs_iter_t it;
    ecs_query_iter(w, &(ecs_query_desc_t){.with = {c->f->pos}}, &it);
    while (ecs_iter_next(&it)) {
        ecs_add(w, it.entity, c->f->vel);
        if (c->leave_open)
            break; /* and "forget" ecs_iter_fini */
    }
}

static void sys_count_vel(ecs_world_t *w, void *user, double dt)
{
    (void)dt;
    flush_ctx_t *c = user;
    c->seen_by_second = ecs_component_count(w, c->f->vel);
    c->reentrant_rc = ecs_progress(w, 0.0);
}

static void test_ecs_commands_flushed_between_systems(void **state)
{
    fixture_t *f = *state;
    for (int i = 0; i < 4; i++)
        ecs_add(f->w, ecs_create(f->w), f->pos);
    flush_ctx_t c = {.f = f};
    /* Registered second-phase first, to show order is by phase. */
    assert_int_equal(ecs_system_register(f->w,
                                         &(ecs_system_desc_t){.name = "count",
                                                              .phase = ECS_PHASE_CONTROLS,
                                                              .fn = sys_count_vel,
                                                              .user = &c},
                                         NULL),
                     0);
    assert_int_equal(ecs_system_register(f->w,
                                         &(ecs_system_desc_t){.name = "add",
                                                              .phase = ECS_PHASE_INPUT,
                                                              .fn = sys_add_vel,
                                                              .user = &c},
                                         NULL),
                     0);
    assert_int_equal(ecs_progress(f->w, 0.0), 0);
    assert_int_equal(c.seen_by_second, 4);
    assert_int_equal(c.reentrant_rc, MT_ERR_BUSY); /* ecs_progress from inside a system */
    assert_int_equal(ecs_frame_count(f->w), 1);
}

static void test_ecs_progress_reports_unfinished_iteration(void **state)
{
    fixture_t *f = *state;
    ecs_entity_t e[3];
    for (int i = 0; i < 3; i++) {
        e[i] = ecs_create(f->w);
        ecs_add(f->w, e[i], f->pos);
    }
    flush_ctx_t c = {.f = f, .leave_open = true};
    assert_int_equal(ecs_system_register(f->w,
                                         &(ecs_system_desc_t){.name = "leaky",
                                                              .phase = ECS_PHASE_TOUCH,
                                                              .fn = sys_add_vel,
                                                              .user = &c},
                                         NULL),
                     0);
    assert_int_equal(ecs_system_register(f->w,
                                         &(ecs_system_desc_t){.name = "count",
                                                              .phase = ECS_PHASE_RENDER,
                                                              .fn = sys_count_vel,
                                                              .user = &c},
                                         NULL),
                     0);
    assert_int_equal(ecs_progress(f->w, 0.0), MT_ERR_USAGE);
    assert_int_equal(ecs_last_error(f->w), MT_ERR_USAGE);
    assert_non_null(strstr(ecs_last_error_msg(f->w), "leaky"));
    /* The deferral was closed and flushed; later systems and frames still run. */
    assert_false(ecs_is_deferred(f->w));
    assert_int_equal(c.seen_by_second, 1);
    assert_int_equal(ecs_frame_count(f->w), 1);

    /* Progress refuses to start while the caller holds a deferral. */
    ecs_defer_begin(f->w);
    assert_int_equal(ecs_progress(f->w, 0.0), MT_ERR_BUSY);
    assert_int_equal(ecs_frame_count(f->w), 1);
    assert_int_equal(ecs_defer_end(f->w), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_ecs_world_desc_defaults_and_limits),
        cmocka_unit_test_setup_teardown(test_ecs_stale_id_after_destroy, setup, teardown),
        cmocka_unit_test_setup_teardown(test_ecs_generation_reuse, setup, teardown),
        cmocka_unit_test_setup_teardown(test_ecs_invalid_ids_are_not_alive, setup, teardown),
        cmocka_unit_test(test_ecs_entity_limit),
        cmocka_unit_test_setup_teardown(test_ecs_component_register_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_ecs_unknown_component_is_an_error, setup, teardown),
        cmocka_unit_test_setup_teardown(test_ecs_add_get_remove, setup, teardown),
        cmocka_unit_test_setup_teardown(test_ecs_values_survive_swap_remove_and_growth, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_ecs_singleton, setup, teardown),
        cmocka_unit_test_setup_teardown(test_ecs_query_matches_component_sets, setup, teardown),
        cmocka_unit_test_setup_teardown(test_ecs_query_invalid_desc, setup, teardown),
        cmocka_unit_test_setup_teardown(test_ecs_add_remove_during_iteration_is_deferred, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_ecs_created_during_iteration_not_visited, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_ecs_destroy_during_iteration_is_deferred, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_ecs_deferred_add_replaces_existing_value, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_ecs_nested_iteration_flushes_at_outermost, setup,
                                        teardown),
        cmocka_unit_test_setup_teardown(test_ecs_iter_fini_after_break_flushes, setup, teardown),
        cmocka_unit_test_setup_teardown(test_ecs_query_each_callback, setup, teardown),
        cmocka_unit_test_setup_teardown(test_ecs_phase_order_and_declaration_order, setup,
                                        teardown),
        cmocka_unit_test(test_ecs_phase_names),
        cmocka_unit_test_setup_teardown(test_ecs_system_register_errors, setup, teardown),
        cmocka_unit_test_setup_teardown(test_ecs_commands_flushed_between_systems, setup, teardown),
        cmocka_unit_test_setup_teardown(test_ecs_progress_reports_unfinished_iteration, setup,
                                        teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
