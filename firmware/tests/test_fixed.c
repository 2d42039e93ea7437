/* Q16.16 edge cases against values recorded from protocol/fixed.py (saturation, rounding of
 * negative halves, division by zero, sin/cos at the folds and wraps, isqrt). */
#include "ns_test_util.h"

#include "ns_fixed.h"

typedef struct {
    int32_t a, b, mul, div;
} binop_t;

/* Recorded with netsim_protocol.fixed (div 0 where b == 0 is not tested here). */
static const binop_t BINOPS[] = {
    {2147483647, 2147483647, 2147483647, 65536},
    {-2147483647 - 1, -2147483647 - 1, 2147483647, 65536},
    {-2147483647 - 1, 2147483647, -2147483647 - 1, -65536},
    {-2147483647 - 1, -65536, 2147483647, 2147483647},
    {65536, -2147483647 - 1, -2147483647 - 1, -2},
    {-32768, 1, -1, -2147483647 - 1},
    {32768, 1, 1, 2147483647},
    {-98304, 1, -2, -2147483647 - 1},
    {-1, 32768, -1, -2},
    {1, 32768, 1, 2},
    {-1, -32768, 1, 2},
    {-98304, 98304, -147456, -65536},
    {3, -21846, -1, -9},
    {2147483647, 2, 65536, 2147483647},
    {123456789, -987654, -1860543693, -8192003},
    {-7, 3, 0, -152917},
};

typedef struct {
    int32_t theta, wrap, sin, cos;
} trig_t;

static const trig_t TRIG[] = {
    {0, 0, 0, 65536},
    {1, 1, 1, 65536},
    {-1, -1, -1, 65536},
    {102944, 102944, 65536, 0},
    {102945, 102945, 65536, -1},
    {102943, 102943, 65536, 0},
    {-102944, -102944, -65536, 0},
    {-102945, -102945, -65536, -1},
    {205887, 205887, 0, -65536},
    {205886, 205886, 1, -65536},
    {205888, -205887, 0, -65536},
    {-205887, -205887, 0, -65536},
    {-205888, 205887, 0, -65536},
    {411775, 0, 0, 65536},
    {-411775, 0, 0, 65536},
    {2147483647, 77022, 60476, 25250},
    {-2147483647 - 1, -77023, -60476, 25250},
    {1000000, 176450, 28457, -59035},
    {-1000000, -176450, -28457, -59035},
};

static void test_mul_div_recorded(void **state)
{
    size_t i;
    (void)state;
    for (i = 0; i < sizeof BINOPS / sizeof BINOPS[0]; i++) {
        int32_t q = 0;
        assert_int_equal(ns_fx_mul(BINOPS[i].a, BINOPS[i].b), BINOPS[i].mul);
        assert_int_equal(ns_fx_div(BINOPS[i].a, BINOPS[i].b, &q), NS_OK);
        assert_int_equal(q, BINOPS[i].div);
    }
}

static void test_div_by_zero_is_an_error(void **state)
{
    int32_t q = 12345;
    (void)state;
    assert_int_equal(ns_fx_div(NS_FX_ONE, 0, &q), NS_ERR_ARG);
    assert_int_equal(q, 12345); /* untouched */
    assert_int_equal(ns_fx_div(0, 0, &q), NS_ERR_ARG);
    assert_int_equal(ns_fx_div(1, 1, NULL), NS_ERR_ARG);
}

static void test_saturation(void **state)
{
    (void)state;
    assert_int_equal(ns_fx_add(INT32_MAX, 1), INT32_MAX);
    assert_int_equal(ns_fx_add(INT32_MIN, -1), INT32_MIN);
    assert_int_equal(ns_fx_sub(INT32_MIN, 1), INT32_MIN);
    assert_int_equal(ns_fx_sub(INT32_MAX, -1), INT32_MAX);
    assert_int_equal(ns_fx_neg(INT32_MIN), INT32_MAX);
    assert_int_equal(ns_fx_abs(INT32_MIN), INT32_MAX);
    assert_int_equal(ns_fx_from_int(32767), 32767 * 65536);
    assert_int_equal(ns_fx_from_int(32768), INT32_MAX);
    assert_int_equal(ns_fx_from_int(-32768), INT32_MIN);
    assert_int_equal(ns_fx_from_int(-32769), INT32_MIN);
    assert_int_equal(ns_fx_sat((int64_t)1 << 40), INT32_MAX);
}

static void test_rounding_of_halves(void **state)
{
    (void)state;
    /* Ties go away from zero, on both signs. */
    assert_int_equal(ns_fx_to_int_round(32768), 1);
    assert_int_equal(ns_fx_to_int_round(-32768), -1);
    assert_int_equal(ns_fx_to_int_round(32767), 0);
    assert_int_equal(ns_fx_to_int_round(-32767), 0);
    assert_int_equal(ns_fx_to_int_round(-98304), -2);
    assert_int_equal(ns_fx_to_int_round(INT32_MIN), -32768);
    assert_int_equal(ns_fx_to_int_round(INT32_MAX), 32768);
    assert_int_equal(ns_fx_mul(-32768, 1), -1); /* -0.5 LSB rounds to -1 */
    assert_int_equal(ns_fx_mul(32768, 1), 1);
    assert_int_equal(ns_fx_floor_int(-1), -1);
    assert_int_equal(ns_fx_floor_int(-65536), -1);
    assert_int_equal(ns_fx_floor_int(-65537), -2);
    assert_int_equal(ns_fx_floor_int(INT32_MIN), -32768);
    assert_int_equal(ns_fx_floor_int(INT32_MAX), 32767);
}

static void test_trig_folds_recorded(void **state)
{
    size_t i;
    (void)state;
    for (i = 0; i < sizeof TRIG / sizeof TRIG[0]; i++) {
        assert_int_equal(ns_fx_wrap_angle(TRIG[i].theta), TRIG[i].wrap);
        assert_int_equal(ns_fx_sin(TRIG[i].theta), TRIG[i].sin);
        assert_int_equal(ns_fx_cos(TRIG[i].theta), TRIG[i].cos);
    }
}

static void test_isqrt(void **state)
{
    static const int32_t cases[][2] = {{0, 0},           {1, 256},          {65536, 65536},
                                       {262144, 131072}, {131072, 92681}, {2147483647, 11863283}};
    size_t i;
    int32_t r = 0;
    (void)state;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        assert_int_equal(ns_fx_isqrt(cases[i][0], &r), NS_OK);
        assert_int_equal(r, cases[i][1]);
    }
    assert_int_equal(ns_fx_isqrt(-1, &r), NS_ERR_ARG);
    assert_int_equal(ns_fx_isqrt(1, NULL), NS_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mul_div_recorded),  cmocka_unit_test(test_div_by_zero_is_an_error),
        cmocka_unit_test(test_saturation),        cmocka_unit_test(test_rounding_of_halves),
        cmocka_unit_test(test_trig_folds_recorded), cmocka_unit_test(test_isqrt),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
