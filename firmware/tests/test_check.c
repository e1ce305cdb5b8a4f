#include "test_util.h"
#include "egrfw_check.h"

typedef struct {
    float a;
    uint8_t b;
    float c;
    float d;
} cfg_t;

static const egrfw_range_t rows[] = {
    {(uint16_t)offsetof(cfg_t, a), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_1},
    {(uint16_t)offsetof(cfg_t, b), EGRFW_U8, 1u, 30u},
    {(uint16_t)offsetof(cfg_t, c), 0u, EGRFW_V_100, EGRFW_V_1E3},
    {(uint16_t)offsetof(cfg_t, d), EGRFW_HI_OPEN, EGRFW_V_NBIG, EGRFW_V_1},
};

/* each named bound is its value */
static void test_check_bound_table(void **state)
{
    const struct {
        uint8_t v;
        float x;
    } names[] = {{EGRFW_V_0, 0.0f},       {EGRFW_V_1, 1.0f},      {EGRFW_V_100, 100.0f}, {EGRFW_V_50, 50.0f},
                 {EGRFW_V_0_01, 0.01f},   {EGRFW_V_1E_3, 1.0e-3f}, {EGRFW_V_1E3, 1.0e3f},
                 {EGRFW_V_1E4, 1.0e4f},   {EGRFW_V_BIG, T_BIG},    {EGRFW_V_NBIG, -T_BIG},
                 {EGRFW_V_1E6, 1.0e6f},   {EGRFW_V_10, 10.0f},     {EGRFW_V_N1E3, -1.0e3f},
                 {EGRFW_V_1E_4, 1.0e-4f}, {EGRFW_V_1E_6, 1.0e-6f}, {EGRFW_V_1E_7, 1.0e-7f},
                 {EGRFW_V_0_8, 0.8f},     {EGRFW_V_2, 2.0f},       {EGRFW_V_60, 60.0f},
                 {EGRFW_V_N60, -60.0f},   {EGRFW_V_200, 200.0f},   {EGRFW_V_400, 400.0f}};
    size_t k;
    (void)state;
    for (k = 0; k < sizeof names / sizeof names[0]; k++) {
        const egrfw_range_t r = {0u, 0u, names[k].v, names[k].v};
        float x = names[k].x;
        assert_int_equal(egrfw_check_ranges(&x, &r, 1u), EGRFW_OK);
        x = nextafterf(names[k].x, 0.0f);
        if (names[k].x != 0.0f) {
            assert_int_equal(egrfw_check_ranges(&x, &r, 1u), 1);
        }
    }
}

static int32_t check(const cfg_t *c)
{
    return egrfw_check_ranges(c, rows, EGRFW_NROWS(rows));
}

/* each row: finite, within lo..hi, each end open or closed; the first failing row is named */
static void test_check_rows(void **state)
{
    const cfg_t good = {0.5f, 4u, 500.0f, 0.0f};
    cfg_t c = good;
    (void)state;
    assert_int_equal(check(&c), EGRFW_OK);
    c.a = 1.0f;
    assert_int_equal(check(&c), EGRFW_OK);
    c.a = 0.0f;
    assert_int_equal(check(&c), EGRFW_BAD(cfg_t, a));
    c.a = nextafterf(1.0f, 2.0f);
    assert_int_equal(check(&c), EGRFW_BAD(cfg_t, a));
    c.a = t_nanf();
    c.d = 5.0f;  /* a is reported, the first */
    assert_int_equal(check(&c), EGRFW_BAD(cfg_t, a));
    c = good;
    c.b = 0u;
    assert_int_equal(check(&c), EGRFW_BAD(cfg_t, b));
    c.b = 30u;
    assert_int_equal(check(&c), EGRFW_OK);
    c.b = 31u;
    assert_int_equal(check(&c), EGRFW_BAD(cfg_t, b));
    c = good;
    c.c = 99.99f;
    assert_int_equal(check(&c), EGRFW_BAD(cfg_t, c));
    c.c = 1000.0f;
    assert_int_equal(check(&c), EGRFW_OK);
    c.c = 1000.01f;
    assert_int_equal(check(&c), EGRFW_BAD(cfg_t, c));
    c = good;
    c.d = -1.0f;
    assert_int_equal(check(&c), EGRFW_OK);
    c.d = 1.0f;
    assert_int_equal(check(&c), EGRFW_BAD(cfg_t, d));
    c.d = -t_inff();
    assert_int_equal(check(&c), EGRFW_BAD(cfg_t, d));
    assert_int_equal(egrfw_check_ranges(&c, rows, 0u), EGRFW_OK);
}

typedef struct {
    uint16_t n_lo;
    uint16_t n;
    int16_t s;
    uint8_t b_lo;
    uint8_t b;
    float f_lo;
    float f;
    float f_hi;
} typed_t;

static const egrfw_range_t typed_rows[] = {
    {(uint16_t)offsetof(typed_t, n), EGRFW_U16 | EGRFW_LO_FIELD | EGRFW_LO_OPEN, EGRFW_AT(typed_t, n_lo, 2u),
     EGRFW_V_1E3},
    {(uint16_t)offsetof(typed_t, s), EGRFW_S16, EGRFW_V_N60, EGRFW_V_2},
    {(uint16_t)offsetof(typed_t, b), EGRFW_U8 | EGRFW_HI_FIELD, 1u, EGRFW_AT(typed_t, b_lo, 1u)},
    {(uint16_t)offsetof(typed_t, f), EGRFW_LO_FIELD | EGRFW_HI_FIELD | EGRFW_HI_OPEN, EGRFW_AT(typed_t, f_lo, 4u),
     EGRFW_AT(typed_t, f_hi, 4u)},
};

static int32_t check_typed(const typed_t *c)
{
    return egrfw_check_ranges(c, typed_rows, EGRFW_NROWS(typed_rows));
}

/* uint16_t, int16_t and uint8_t fields, and bounds that are other fields of the same type */
static void test_check_types_and_field_bounds(void **state)
{
    const typed_t good = {10u, 11u, -60, 5u, 5u, -1.0f, -1.0f, 2.0f};
    typed_t c = good;
    (void)state;
    assert_int_equal(check_typed(&c), EGRFW_OK);
    c.n = 10u;  /* open: n > n_lo */
    assert_int_equal(check_typed(&c), EGRFW_BAD(typed_t, n));
    c.n = 1000u;
    assert_int_equal(check_typed(&c), EGRFW_OK);
    c.n = 1001u;
    assert_int_equal(check_typed(&c), EGRFW_BAD(typed_t, n));
    c = good;
    c.n_lo = 65535u;
    c.n = 65535u;
    assert_int_equal(check_typed(&c), EGRFW_BAD(typed_t, n));
    c = good;
    c.s = -61;
    assert_int_equal(check_typed(&c), EGRFW_BAD(typed_t, s));
    c.s = 2;
    assert_int_equal(check_typed(&c), EGRFW_OK);
    c.s = 3;
    assert_int_equal(check_typed(&c), EGRFW_BAD(typed_t, s));
    c = good;
    c.b = 6u;  /* above b_lo */
    assert_int_equal(check_typed(&c), EGRFW_BAD(typed_t, b));
    c.b = 0u;
    assert_int_equal(check_typed(&c), EGRFW_BAD(typed_t, b));
    c = good;
    c.f = nextafterf(-1.0f, -2.0f);
    assert_int_equal(check_typed(&c), EGRFW_BAD(typed_t, f));
    c.f = nextafterf(2.0f, 0.0f);
    assert_int_equal(check_typed(&c), EGRFW_OK);
    c.f = 2.0f;
    assert_int_equal(check_typed(&c), EGRFW_BAD(typed_t, f));
    c = good;
    c.f_hi = t_nanf();  /* a NaN bound fails the field */
    assert_int_equal(check_typed(&c), EGRFW_BAD(typed_t, f));
}

/* EGRFW_IN adds the sub-config's offset to a failure, passes EGRFW_OK through */
static void test_check_offsets_compose(void **state)
{
    typedef struct {
        float x;
        cfg_t sub;
    } parent_t;
    (void)state;
    assert_int_equal(EGRFW_IN(parent_t, sub, EGRFW_OK), EGRFW_OK);
    assert_int_equal(EGRFW_IN(parent_t, sub, EGRFW_BAD(cfg_t, d)), EGRFW_BAD(parent_t, sub.d));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_check_rows),
        cmocka_unit_test(test_check_bound_table),
        cmocka_unit_test(test_check_types_and_field_bounds),
        cmocka_unit_test(test_check_offsets_compose),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
