/* The systems talk through the world: no object of src/systems that registers a system calls (or refers to) a function
 * or variable defined in another such object, directly or through a helper object (read from the built objects). */
#include "helpers.h"

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/*
 * The rule, on the objects of libmt_systems.a as `nm -A -P` lists them:
 *  - a system object is one that refers to ecs_system_register (it registers
 *    systems); the others are helpers (world.o, parts.o, record_store.o, ...);
 *  - X refers to Y when an undefined symbol of X is a global definition of Y;
 *  - from each system object, following references through helpers only, no
 *    other system object may be reached. So touch.o may call world.o, and
 *    record.o its record_*.o helpers (which may call back into record.o), but
 *    touch.o may not call deform.o, nor reach it through world.o.
 */

#define MAX_OBJECTS 64
#define MAX_SYMBOLS 4096

typedef struct object {
    char name[256];
    bool system;
    char *defined[MAX_SYMBOLS];
    uint32_t n_defined;
    char *undefined[MAX_SYMBOLS];
    uint32_t n_undefined;
} object_t;

typedef struct objects {
    object_t obj[MAX_OBJECTS];
    uint32_t count;
} objects_t;

static void objects_free(objects_t *o)
{
    for (uint32_t i = 0; i < o->count; i++) {
        for (uint32_t k = 0; k < o->obj[i].n_defined; k++)
            free(o->obj[i].defined[k]);
        for (uint32_t k = 0; k < o->obj[i].n_undefined; k++)
            free(o->obj[i].undefined[k]);
    }
    free(o);
}

static object_t *object_named(objects_t *o, const char *name, size_t len)
{
    for (uint32_t i = 0; i < o->count; i++)
        if (strlen(o->obj[i].name) == len && !memcmp(o->obj[i].name, name, len))
            return &o->obj[i];
    assert_true(o->count < MAX_OBJECTS);
    object_t *ob = &o->obj[o->count++];
    memset(ob, 0, sizeof *ob);
    assert_true(len < sizeof ob->name);
    memcpy(ob->name, name, len);
    return ob;
}

/* `nm -A -P ARCHIVE` lines: "ARCHIVE[MEMBER]: NAME TYPE [VALUE [SIZE]]" (a
 * plain object: "FILE: NAME TYPE ..."). Global definitions are the upper-case
 * types other than U (T text, D/B/R data, C common, W/V weak). */
static objects_t *parse_nm(const char *text)
{
    objects_t *o = calloc(1, sizeof *o);
    assert_non_null(o);
    for (const char *line = text; line && *line;) {
        const char *end = strchr(line, '\n');
        size_t len = end ? (size_t)(end - line) : strlen(line);
        char buf[1024];
        if (len < sizeof buf) {
            memcpy(buf, line, len);
            buf[len] = 0;
            char *colon = strstr(buf, ": ");
            if (colon) {
                *colon = 0;
                char *member = buf, *open = strchr(buf, '[');
                if (open && colon[-1] == ']') {
                    member = open + 1;
                    colon[-1] = 0;
                }
                const char *base = strrchr(member, '/');
                base = base ? base + 1 : member;
                char name[512], type[8];
                if (sscanf(colon + 2, "%511s %7s", name, type) == 2) {
                    object_t *ob = object_named(o, base, strlen(base));
                    if (type[0] == 'U') {
                        assert_true(ob->n_undefined < MAX_SYMBOLS);
                        ob->undefined[ob->n_undefined++] = strdup(name);
                        if (!strcmp(name, "ecs_system_register"))
                            ob->system = true;
                    } else if (type[0] >= 'A' && type[0] <= 'Z') {
                        assert_true(ob->n_defined < MAX_SYMBOLS);
                        ob->defined[ob->n_defined++] = strdup(name);
                    }
                }
            }
        }
        line = end ? end + 1 : NULL;
    }
    return o;
}

/* The first symbol X needs that Y defines, or NULL. */
static const char *refers(const object_t *x, const object_t *y)
{
    for (uint32_t i = 0; i < x->n_undefined; i++)
        for (uint32_t k = 0; k < y->n_defined; k++)
            if (!strcmp(x->undefined[i], y->defined[k]))
                return x->undefined[i];
    return NULL;
}

/* Appends one line per system object that reaches another; returns how many. */
static int check_calls(const objects_t *o, char *report, size_t size)
{
    int violations = 0;
    report[0] = 0;
    for (uint32_t a = 0; a < o->count; a++) {
        if (!o->obj[a].system)
            continue;
        /* Breadth first from `a` through helpers; via[i] = the object we came from. */
        int via[MAX_OBJECTS], queue[MAX_OBJECTS], head = 0, tail = 0;
        for (uint32_t i = 0; i < o->count; i++)
            via[i] = -2;
        via[a] = -1;
        queue[tail++] = (int)a;
        while (head < tail) {
            int x = queue[head++];
            for (uint32_t y = 0; y < o->count; y++) {
                if (via[y] != -2 || !refers(&o->obj[x], &o->obj[y]))
                    continue;
                via[y] = x;
                if (!o->obj[y].system) {
                    queue[tail++] = (int)y;
                    continue;
                }
                /* Another system: say how it is reached. */
                violations++;
                char path[2048] = "";
                for (int p = (int)y; via[p] >= 0; p = via[p]) {
                    char step[600];
                    snprintf(step, sizeof step, " <- %s (%s)%s", o->obj[via[p]].name,
                             refers(&o->obj[via[p]], &o->obj[p]), path);
                    snprintf(path, sizeof path, "%s", step);
                }
                size_t used = strlen(report);
                snprintf(report + used, size - used, "%s is reached from the system object %s:%s\n",
                         o->obj[y].name, o->obj[a].name, path);
            }
        }
    }
    return violations;
}

static const object_t *find(const objects_t *o, const char *suffix)
{
    for (uint32_t i = 0; i < o->count; i++) {
        size_t n = strlen(o->obj[i].name), s = strlen(suffix);
        if (n >= s && !strcmp(o->obj[i].name + n - s, suffix))
            return &o->obj[i];
    }
    return NULL;
}

static void test_systems_no_system_calls_another(void **state)
{
    (void)state;
    const char *lib = getenv("MORPHTABLE_SYSTEMS_LIB");
    if (!lib || !*lib)
        fail_msg("MORPHTABLE_SYSTEMS_LIB is not set (tests/meson.build sets it to the systems library)");
    if (system("command -v nm >/dev/null 2>&1") != 0) {
        fprintf(stderr, "SKIP: nm (binutils) is not installed\n");
        skip();
    }
    char cmd[4400];
    snprintf(cmd, sizeof cmd, "nm -A -P '%s' 2>/dev/null", lib);
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    size_t cap = 1 << 20, len = 0;
    char *text = malloc(cap);
    assert_non_null(text);
    for (size_t got; (got = fread(text + len, 1, cap - len - 1, p)) > 0;) {
        len += got;
        if (cap - len < 4096) {
            cap *= 2;
            text = realloc(text, cap);
            assert_non_null(text);
        }
    }
    text[len] = 0;
    assert_int_equal(pclose(p), 0);
    objects_t *o = parse_nm(text);
    free(text);
    /* The reading is meaningful: the systems are found as systems, the helpers as helpers. */
    const char *systems[] = {"touch.c.o", "deform.c.o", "controls.c.o", "record.c.o",
                             "kiosk.c.o", "overlay.c.o", "scene.c.o",   "job_results.c.o",
                             "parts.c.o"};
    for (size_t i = 0; i < sizeof systems / sizeof systems[0]; i++) {
        const object_t *s = find(o, systems[i]);
        if (!s || !s->system)
            fail_msg("%s: not found as an object that registers systems in %s", systems[i], lib);
    }
    const object_t *world = find(o, "world.c.o");
    assert_non_null(world);
    assert_false(world->system);
    assert_true(world->n_defined > 10);
    char report[16384];
    int n = check_calls(o, report, sizeof report);
    if (n)
        fail_msg("%d system-to-system reference(s) in %s:\n%s", n, lib, report);
    objects_free(o);
}

/* The checker itself, on made-up nm output: it must find what the rule forbids. */
static void test_systems_checker_finds_a_direct_call(void **state)
{
    (void)state;
    objects_t *o = parse_nm("lib.a[d/touch.c.o]: ecs_system_register U\n"
                            "lib.a[d/touch.c.o]: touch_register T 0 10\n"
                            "lib.a[d/touch.c.o]: deform_grab U\n"
                            "lib.a[d/deform.c.o]: ecs_system_register U\n"
                            "lib.a[d/deform.c.o]: deform_grab T 20 30\n");
    char report[4096];
    assert_int_equal(check_calls(o, report, sizeof report), 1);
    assert_non_null(strstr(report, "deform.c.o is reached from the system object touch.c.o"));
    assert_non_null(strstr(report, "deform_grab"));
    objects_free(o);
}

static void test_systems_checker_finds_a_call_through_a_helper(void **state)
{
    (void)state;
    /* touch -> world -> deform: world registers nothing, but it may not carry the call. */
    objects_t *o = parse_nm("lib.a[touch.c.o]: ecs_system_register U\n"
                            "lib.a[touch.c.o]: notice_post U\n"
                            "lib.a[world.c.o]: notice_post T 0 4\n"
                            "lib.a[world.c.o]: deform_free U\n"
                            "lib.a[deform.c.o]: ecs_system_register U\n"
                            "lib.a[deform.c.o]: deform_free T 0 4\n");
    char report[4096];
    assert_int_equal(check_calls(o, report, sizeof report), 1);
    assert_non_null(strstr(report, "deform.c.o is reached from the system object touch.c.o"));
    assert_non_null(strstr(report, "world.c.o (deform_free)"));
    objects_free(o);
}

static void test_systems_checker_allows_shared_and_own_helpers(void **state)
{
    (void)state;
    /* Both systems use world.o; record.o's own helper calls back into it; static
     * (lower-case) symbols and data of the same name are not references. */
    objects_t *o = parse_nm("lib.a[touch.c.o]: ecs_system_register U\n"
                            "lib.a[touch.c.o]: notice_post U\n"
                            "lib.a[touch.c.o]: apply t 0 4\n"
                            "lib.a[record.c.o]: ecs_system_register U\n"
                            "lib.a[record.c.o]: notice_post U\n"
                            "lib.a[record.c.o]: record__store_drop U\n"
                            "lib.a[record.c.o]: record__go_idle T 0 4\n"
                            "lib.a[record.c.o]: apply t 8 4\n"
                            "lib.a[record_store.c.o]: record__store_drop T 0 4\n"
                            "lib.a[record_store.c.o]: record__go_idle U\n"
                            "lib.a[world.c.o]: notice_post T 0 4\n");
    char report[4096];
    assert_int_equal(check_calls(o, report, sizeof report), 0);
    assert_string_equal(report, "");
    objects_free(o);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_systems_no_system_calls_another),
        cmocka_unit_test(test_systems_checker_finds_a_direct_call),
        cmocka_unit_test(test_systems_checker_finds_a_call_through_a_helper),
        cmocka_unit_test(test_systems_checker_allows_shared_and_own_helpers),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
