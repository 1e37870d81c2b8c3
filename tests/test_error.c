/* Diagnostics (src/core/error.h): mt_sanitize's rule, and mt_diag_set / mt_diag_prefix applying it. */
#include "helpers.h"

#include "core/error.h"
#include "core/parse.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static const char *san(const char *s, size_t n)
{
    static char buf[512];
    mt_sanitize(buf, sizeof buf, s, n);
    return buf;
}
#define SAN(lit) san(lit, sizeof lit - 1)

/* Every byte of the result is printable ASCII or part of valid, non-control UTF-8. */
static void assert_clean(const char *s)
{
    for (const unsigned char *p = (const unsigned char *)s; *p; p++)
        assert_true(*p >= 0x20 && *p != 0x7f && *p != 0x9b && *p != 0x1b);
}

static void test_error_sanitize_escapes_control_bytes(void **state)
{
    (void)state;
    /* The terminal-title and clear-screen sequences of the issue. */
    assert_string_equal(SAN("a\x1b]0;title\x07.obj"), "a\\x1B]0;title\\x07.obj");
    assert_string_equal(SAN("\x1b[2J"), "\\x1B[2J");
    assert_string_equal(SAN("tab\there"), "tab\\x09here");
    assert_string_equal(SAN("del\x7f"), "del\\x7F");
    assert_string_equal(SAN("nul\0x"), "nul\\x00x");
    /* One line: newlines become spaces. */
    assert_string_equal(SAN("two\nlines\r\n"), "two lines  ");
    /* C1 controls, as UTF-8 (U+009B is CSI on 8-bit terminals). */
    assert_string_equal(SAN("x\xc2\x9b" "31m"), "x\\xC2\\x9B31m");
}

static void test_error_sanitize_keeps_valid_utf8_and_escapes_malformed(void **state)
{
    (void)state;
    assert_string_equal(SAN("[0,1]\xc2\xb2 caf\xc3\xa9 \xe2\x80\xa6 \xf0\x9f\x99\x82"),
                        "[0,1]\xc2\xb2 caf\xc3\xa9 \xe2\x80\xa6 \xf0\x9f\x99\x82");
    assert_string_equal(SAN("\xff"), "\\xFF");                    /* never valid */
    assert_string_equal(SAN("\xc3"), "\\xC3");                    /* truncated */
    assert_string_equal(SAN("\xc3(x"), "\\xC3(x");                /* bad continuation */
    assert_string_equal(SAN("\xc0\xaf"), "\\xC0\\xAF");           /* overlong '/' */
    assert_string_equal(SAN("\xe0\x80\xaf"), "\\xE0\\x80\\xAF");  /* overlong, 3 bytes */
    assert_string_equal(SAN("\xed\xa0\x80"), "\\xED\\xA0\\x80");  /* a surrogate */
    assert_string_equal(SAN("\xf4\x90\x80\x80"), "\\xF4\\x90\\x80\\x80"); /* past U+10FFFF */
    assert_string_equal(SAN("\x80"), "\\x80");                    /* a lone continuation */
}

static void test_error_sanitize_is_idempotent_and_cuts_whole_units(void **state)
{
    (void)state;
    const char raw[] = "p\x1b\xff\xc3\xa9\n\xe2\x80\xa6";
    char once[64], twice[64];
    mt_sanitize(once, sizeof once, raw, sizeof raw - 1);
    mt_sanitize(twice, sizeof twice, once, strlen(once));
    assert_string_equal(once, twice);
    assert_clean(once);
    /* Small buffers: nothing is cut inside an escape or a character. */
    char small[6];
    assert_int_equal(mt_sanitize(small, sizeof small, "ab\x1b", 3), 2);
    assert_string_equal(small, "ab");
    assert_int_equal(mt_sanitize(small, sizeof small, "abcd\xc3\xa9", 6), 4);
    assert_string_equal(small, "abcd");
    assert_int_equal(mt_sanitize(small, 1, "abc", 3), 0);
    assert_string_equal(small, "");
    assert_int_equal(mt_sanitize(small, sizeof small, NULL, 3), 0);
}

static void test_error_diag_set_and_prefix_sanitize(void **state)
{
    (void)state;
    mt_diag_t d = {{0}};
    assert_int_equal(mt_diag_set(&d, MT_ERR_FORMAT, "solver '%s': unknown", "ar\xff\x1b[31map"), MT_ERR_FORMAT);
    assert_string_equal(d.msg, "solver 'ar\\xFF\\x1B[31map': unknown");
    mt_diag_prefix(&d, "dir/\x1b]0;x\x07.ini");
    assert_string_equal(d.msg, "dir/\\x1B]0;x\\x07.ini: solver 'ar\\xFF\\x1B[31map': unknown");
    /* The message may quote itself (it is formatted apart first). */
    mt_diag_set(&d, MT_ERR_IO, "again: %s", d.msg);
    assert_non_null(strstr(d.msg, "again: dir/\\x1B]0;"));
    /* A long prefix never hides the message. */
    char longp[2000];
    memset(longp, 'p', sizeof longp - 1);
    longp[sizeof longp - 1] = 0;
    mt_diag_set(&d, MT_ERR_IO, "the reason");
    mt_diag_prefix(&d, longp);
    assert_non_null(strstr(d.msg, ": the reason"));
    /* A message of escapes is cut whole. */
    char many[400];
    memset(many, 0x1b, sizeof many - 1);
    many[sizeof many - 1] = 0;
    mt_diag_set(&d, MT_ERR_IO, "%s", many);
    size_t n = strlen(d.msg);
    assert_true(n < sizeof d.msg && n % 4 == 0);
    assert_clean(d.msg);
}

static void test_error_parse_decimal_is_strict(void **state)
{
    (void)state;
    double v = 0;
    assert_true(mt_parse_decimal_str("16.5", &v) && v == 16.5);
    assert_true(mt_parse_decimal_str("-0.25", &v) && v == -0.25);
    assert_true(mt_parse_decimal_str(".5", &v) && v == 0.5);
    assert_true(mt_parse_decimal_str("5.", &v) && v == 5.0);
    assert_true(mt_parse_decimal_str("1e-3", &v) && v == 1e-3);
    assert_true(mt_parse_decimal_str("+2E2", &v) && v == 200.0);
    assert_true(mt_parse_decimal_str("1e999", &v) && isinf(v)); /* the caller range-checks */
    const char *bad[] = {"", "0x10", "0X1p3", "inf", "nan", "1e", "1e+", "--1", "1.2.3", " 1", "1 ", "1f", ".", "e5", "+"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        assert_false(mt_parse_decimal_str(bad[i], &v));
    assert_false(mt_parse_decimal("12", 0, &v));
    assert_true(mt_parse_decimal("12x", 2, &v) && v == 12.0); /* exactly n bytes */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_error_sanitize_escapes_control_bytes),
        cmocka_unit_test(test_error_sanitize_keeps_valid_utf8_and_escapes_malformed),
        cmocka_unit_test(test_error_sanitize_is_idempotent_and_cuts_whole_units),
        cmocka_unit_test(test_error_diag_set_and_prefix_sanitize),
        cmocka_unit_test(test_error_parse_decimal_is_strict),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
