/* The built-in solvers' shared plumbing: error text into the caller's buffer, bind/solve argument checks and stats copies, through every vtable. */
#include "helpers.h"

#include "core/error.h"
#include "solver/registry.h"
#include "solver/solver_common.h"

#include <stdio.h>
#include <string.h>

static void test_solver_common_error_text(void **state)
{
    (void)state;
    char err[64];
    mt_diag_t d = {{0}};
    /* No sentence: the code's generic message. */
    assert_int_equal(solver_error(err, sizeof err, &d, MT_ERR_NOMEM), MT_ERR_NOMEM);
    assert_string_equal(err, mt_strerror(MT_ERR_NOMEM));
    assert_int_equal(solver_error(err, sizeof err, NULL, MT_ERR_RANGE), MT_ERR_RANGE);
    assert_string_equal(err, mt_strerror(MT_ERR_RANGE));
    /* A sentence, cut to the buffer, one line. */
    mt_diag_set(&d, MT_ERR_INVALID, "arap bind: roi.rest is NULL");
    assert_int_equal(solver_error(err, 12, &d, MT_ERR_INVALID), MT_ERR_INVALID);
    assert_string_equal(err, "arap bind: ");
    assert_int_equal(solver_fail(err, sizeof err, MT_ERR_RANGE, "x = %u\nover %s", 7u, "9"),
                     MT_ERR_RANGE);
    assert_string_equal(err, "x = 7 over 9");
    /* No buffer: the code still comes back. */
    assert_int_equal(solver_fail(NULL, 0, MT_ERR_INVALID, "ignored"), MT_ERR_INVALID);
    assert_int_equal(solver_error(err, 0, &d, MT_ERR_IO), MT_ERR_IO);
}

static void test_solver_common_checks_and_copies(void **state)
{
    (void)state;
    char err[128];
    void *st = (void *)1;
    mt_solver_options_t o = {.iterations = 99}, in = {.passes = 3};
    assert_int_equal(solver_bind_begin("x", NULL, &in, &o, err, sizeof err), MT_ERR_INVALID);
    assert_string_equal(err, "x bind: state is NULL");
    assert_int_equal(solver_bind_begin("x", &st, &in, &o, err, sizeof err), 0);
    assert_null(st);
    assert_int_equal(o.passes, 3);
    assert_int_equal(solver_bind_begin("x", &st, NULL, &o, err, sizeof err), 0);
    assert_int_equal(o.passes, 0);
    assert_int_equal(o.iterations, 0);

    float t[3] = {0}, out[3];
    int dummy;
    assert_int_equal(solver_check_solve("x", NULL, 0, t, out, err, sizeof err), MT_ERR_INVALID);
    assert_string_equal(err, "x solve: state is NULL");
    assert_int_equal(solver_check_solve("x", &dummy, 0, t, NULL, err, sizeof err), MT_ERR_INVALID);
    assert_string_equal(err, "x solve: out is NULL");
    assert_int_equal(solver_check_solve("x", &dummy, 2, NULL, out, err, sizeof err),
                     MT_ERR_INVALID);
    assert_string_equal(err, "x solve: t is NULL");
    assert_int_equal(solver_check_solve("x", &dummy, 0, NULL, out, err, sizeof err), 0);

    mt_solver_stats_t a = {.seconds_assemble = 1.5, .iterations_run = 4}, b;
    memset(&b, 0xff, sizeof b);
    solver_copy_out(&b, &a, sizeof b);
    assert_memory_equal(&a, &b, sizeof a);
    solver_copy_out(&b, NULL, sizeof b);
    assert_true(b.seconds_assemble == 0.0 && b.iterations_run == 0);
    solver_copy_out(NULL, &a, sizeof a); /* nothing to write: no crash */
}

/* Every built-in reports misuse the same way: the code, and a sentence that
 * starts with its name. */
static void test_solver_common_every_builtin_refuses_misuse_alike(void **state)
{
    (void)state;
    uint32_t builtins = 0;
    for (uint32_t i = 0; i < solver_count(); i++) {
        const mt_solver_vtable_t *vt = solver_at(i);
        if (solver_is_plugin(vt))
            continue;
        builtins++;
        char err[256], want[128];
        err[0] = 0;
        assert_int_equal(vt->bind(NULL, NULL, NULL, err, sizeof err), MT_ERR_INVALID);
        snprintf(want, sizeof want, "%s bind: state is NULL", vt->name);
        assert_string_equal(err, want);
        float out[3];
        assert_int_equal(vt->solve(NULL, NULL, out, err, sizeof err), MT_ERR_INVALID);
        snprintf(want, sizeof want, "%s solve: state is NULL", vt->name);
        assert_string_equal(err, want);
        /* A NULL err buffer is allowed. */
        assert_int_equal(vt->solve(NULL, NULL, out, NULL, 0), MT_ERR_INVALID);
        if (vt->stats) {
            mt_solver_stats_t s;
            memset(&s, 0xff, sizeof s);
            vt->stats(NULL, &s);
            assert_true(s.seconds_assemble == 0.0 && s.factor_nonzeros == 0 &&
                        s.iterations_run == 0);
            vt->stats(NULL, NULL);
        }
    }
    assert_true(builtins >= 3); /* laplacian, laplacian-rot, arap */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_solver_common_error_text),
        cmocka_unit_test(test_solver_common_checks_and_copies),
        cmocka_unit_test(test_solver_common_every_builtin_refuses_misuse_alike),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
