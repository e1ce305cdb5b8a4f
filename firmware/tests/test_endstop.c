#include <math.h>
#include <string.h>
#include "test_util.h"
#include "egrfw/endstop.h"
#include "egrfw/diag.h"

static egrfw_endstop_cfg_t cfg_default(void)
{
    egrfw_diag_cfg_t d;
    egrfw_diag_cfg_default(&d);
    return d.stop;
}

#define BAD(field) EGRFW_BAD(egrfw_endstop_cfg_t, field)

static void test_endstop_init_names_the_field(void **state)
{
    egrfw_endstop_t m;
    egrfw_endstop_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_endstop_init(&m, &c), EGRFW_OK);
    assert_int_equal(m.learned.closed_valid, 0);
#define CHECK(field, value, code)                           \
    do {                                                    \
        c = cfg_default();                                  \
        c.field = (value);                                  \
        assert_int_equal(egrfw_endstop_init(&m, &c), (code)); \
    } while (0)
    CHECK(closed_max, 5u, BAD(closed_max));
    CHECK(open_min, 40u, BAD(open_min));
    CHECK(open_max, 970u, BAD(open_max));
    CHECK(still_n, 0u, BAD(still_n));
    CHECK(park_pct, (float)NAN, BAD(park_pct));
    CHECK(open_pct, 0.5f, BAD(open_pct));
    CHECK(park_max_A, (float)INFINITY, BAD(park_max_A));
    CHECK(hold_min_A, (float)NAN, BAD(hold_min_A));
    CHECK(learn, 0.0f, BAD(learn));
    CHECK(learn, 2.0f, BAD(learn));
    CHECK(closed_max, 6u, EGRFW_OK);  /* a one-count window */
    CHECK(open_max, 980u, EGRFW_OK);
    CHECK(still_n, 1u, EGRFW_OK);
    CHECK(learn, 1.0e-6f, EGRFW_OK);
    CHECK(learn, 0.9e-6f, BAD(learn));
    CHECK(learn, 1.0f, EGRFW_OK);
    CHECK(learn, 1.01f, BAD(learn));
#undef CHECK
}

static void run(egrfw_endstop_t *m, uint16_t adc, float sp, float i, uint8_t on, int n)
{
    for (int k = 0; k < n; k++) {
        egrfw_endstop_step(m, adc, sp, i, on, 1u);
    }
}

static void test_endstop_learns_the_closed_stop_at_power_up(void **state)
{
    egrfw_endstop_t m;
    const egrfw_endstop_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_endstop_init(&m, &c), EGRFW_OK);
    /* the spring holds the valve closed, the bridge off, the setpoint closed */
    run(&m, 12u, 0.0f, 0.0f, 0u, c.still_n);
    assert_int_equal(m.closed_result, EGRFW_TEST_NONE);  /* still_n samples after the first */
    run(&m, 12u, 0.0f, 0.0f, 0u, 1);
    assert_int_equal(m.closed_result, EGRFW_TEST_PASS);
    assert_int_equal(m.learned.closed_valid, 1);
    ASSERT_NEAR(m.learned.closed_adc, 12.0f, 0.0f);
    assert_true(m.at_closed);
    /* later readings move it by the learning weight */
    run(&m, 14u, 0.0f, -3.0f, 1u, c.still_n + 1);  /* pushed closed by the controller counts too */
    ASSERT_NEAR(m.learned.closed_adc, 12.0f + 0.2f * 2.0f, 1e-4f);
    /* the valve rests above the window: it no longer closes (soot) or the sensor drifted */
    run(&m, 60u, 0.0f, 0.0f, 0u, c.still_n + 1);
    assert_int_equal(m.closed_result, EGRFW_TEST_FAIL);
    ASSERT_NEAR(m.learned.closed_adc, 12.4f, 1e-4f);  /* not learned */
    assert_false(m.at_closed);
    run(&m, 12u, 0.0f, 0.0f, 0u, c.still_n + 1);
    assert_int_equal(m.closed_result, EGRFW_TEST_PASS);
}

static void test_endstop_not_a_stop(void **state)
{
    egrfw_endstop_t m;
    const egrfw_endstop_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_endstop_init(&m, &c), EGRFW_OK);
    run(&m, 500u, 50.0f, 5.0f, 1u, 100);            /* a hold in mid-stroke */
    run(&m, 60u, 0.0f, 5.0f, 1u, 100);              /* closed setpoint, pushed open: not resting on the stop */
    run(&m, 1000u, 100.0f, 0.5f, 1u, 100);          /* open setpoint, not pushed */
    run(&m, 1000u, 100.0f, 5.0f, 0u, 100);          /* bridge off */
    run(&m, 60u, 0.0f, (float)NAN, 0u, 100);
    for (int k = 0; k < 100; k++) {
        egrfw_endstop_step(&m, 12u, 0.0f, 0.0f, 0u, 0u);  /* position sensor faulty */
    }
    assert_int_equal(m.closed_result, EGRFW_TEST_NONE);
    assert_int_equal(m.open_result, EGRFW_TEST_NONE);
    assert_false(m.at_closed);
    /* a moving valve is no stop */
    for (int k = 0; k < 100; k++) {
        egrfw_endstop_step(&m, (uint16_t)(12 + (k & 1)), 0.0f, 0.0f, 0u, 1u);
    }
    assert_int_equal(m.closed_result, EGRFW_TEST_NONE);
}

static void test_endstop_open_stop(void **state)
{
    egrfw_endstop_t m;
    const egrfw_endstop_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_endstop_init(&m, &c), EGRFW_OK);
    run(&m, 1010u, 100.0f, 8.0f, 1u, 4 * c.still_n);
    assert_int_equal(m.open_result, EGRFW_TEST_NONE);  /* the open stop needs 4 still_n */
    run(&m, 1010u, 100.0f, 8.0f, 1u, 1);
    assert_int_equal(m.open_result, EGRFW_TEST_PASS);
    ASSERT_NEAR(m.learned.open_adc, 1010.0f, 0.0f);
    assert_true(m.at_open);
    run(&m, 1005u, 100.0f, 8.0f, 1u, 1);
    assert_true(m.at_open);   /* within band_counts */
    run(&m, 1004u, 100.0f, 8.0f, 1u, 1);
    assert_false(m.at_open);
    /* the valve stops short of the open window: it cannot reach its stop */
    run(&m, 900u, 100.0f, 8.0f, 1u, 4 * c.still_n + 1);
    assert_int_equal(m.open_result, EGRFW_TEST_FAIL);
    /* held near the closed stop (a valve at its breakaway, or jammed): no open-stop result */
    egrfw_endstop_reset(&m);
    run(&m, 30u, 100.0f, 8.0f, 1u, 10 * c.still_n);
    assert_int_equal(m.open_result, EGRFW_TEST_NONE);
    egrfw_endstop_reset(&m);  /* keeps the learned stops */
    assert_int_equal(m.open_result, EGRFW_TEST_NONE);
    assert_int_equal(m.learned.open_valid, 1);
}

static void test_endstop_save_restore(void **state)
{
    egrfw_endstop_t m;
    const egrfw_endstop_cfg_t c = cfg_default();
    egrfw_endstop_nvm_t nvm, bad;
    (void)state;
    assert_int_equal(egrfw_endstop_init(&m, &c), EGRFW_OK);
    run(&m, 13u, 0.0f, 0.0f, 0u, 30);
    egrfw_endstop_save(&m, &nvm);
    assert_int_equal(egrfw_endstop_init(&m, &c), EGRFW_OK);
    assert_int_equal(egrfw_endstop_restore(&m, &nvm), EGRFW_OK);
    ASSERT_NEAR(m.learned.closed_adc, 13.0f, 0.0f);
    assert_int_equal(m.learned.open_valid, 0);
    bad = nvm;
    bad.closed_valid = 2u;
    assert_int_equal(egrfw_endstop_restore(&m, &bad), EGRFW_BAD(egrfw_endstop_nvm_t, closed_valid));
    bad = nvm;
    bad.open_valid = 7u;
    assert_int_equal(egrfw_endstop_restore(&m, &bad), EGRFW_BAD(egrfw_endstop_nvm_t, open_valid));
    bad = nvm;
    bad.closed_adc = 100.0f;
    assert_int_equal(egrfw_endstop_restore(&m, &bad), EGRFW_BAD(egrfw_endstop_nvm_t, closed_adc));
    bad = nvm;
    bad.open_adc = (float)NAN;  /* not learned, but still must be a number */
    assert_int_equal(egrfw_endstop_restore(&m, &bad), EGRFW_BAD(egrfw_endstop_nvm_t, open_adc));
    bad = nvm;
    bad.open_valid = 1u;
    bad.open_adc = 500.0f;
    assert_int_equal(egrfw_endstop_restore(&m, &bad), EGRFW_BAD(egrfw_endstop_nvm_t, open_adc));
    bad.closed_valid = 0u;
    bad.closed_adc = (float)INFINITY;
    assert_int_equal(egrfw_endstop_restore(&m, &bad), EGRFW_BAD(egrfw_endstop_nvm_t, closed_adc));
    ASSERT_NEAR(m.learned.closed_adc, 13.0f, 0.0f);  /* unchanged */
}

/* the limits themselves: a setpoint AT park_pct / open_pct, a current AT park_max_A /
 * hold_min_A, a reading AT the window's ends all count; the open stop needs a reading
 * beyond closed_max */
static void test_endstop_edges(void **state)
{
    egrfw_endstop_t m;
    const egrfw_endstop_cfg_t c = cfg_default();
    const int n = 4 * c.still_n + 1;
    (void)state;
    assert_int_equal(egrfw_endstop_init(&m, &c), EGRFW_OK);
    run(&m, 12u, c.park_pct, c.park_max_A, 1u, c.still_n + 1);
    assert_int_equal(m.closed_result, EGRFW_TEST_PASS);
    egrfw_endstop_reset(&m);
    run(&m, c.closed_min, 0.0f, 0.0f, 0u, c.still_n + 1);
    assert_int_equal(m.closed_result, EGRFW_TEST_PASS);
    egrfw_endstop_reset(&m);
    run(&m, c.closed_max, 0.0f, 0.0f, 0u, c.still_n + 1);
    assert_int_equal(m.closed_result, EGRFW_TEST_PASS);
    egrfw_endstop_reset(&m);
    run(&m, (uint16_t)(c.closed_min - 1u), 0.0f, 0.0f, 0u, c.still_n + 1);
    assert_int_equal(m.closed_result, EGRFW_TEST_FAIL);
    egrfw_endstop_reset(&m);
    run(&m, c.open_min, c.open_pct, c.hold_min_A, 1u, n);
    assert_int_equal(m.open_result, EGRFW_TEST_PASS);
    egrfw_endstop_reset(&m);
    run(&m, c.open_max, 100.0f, 8.0f, 1u, n);
    assert_int_equal(m.open_result, EGRFW_TEST_PASS);
    egrfw_endstop_reset(&m);
    run(&m, (uint16_t)(c.open_max + 1u), 100.0f, 8.0f, 1u, n);
    assert_int_equal(m.open_result, EGRFW_TEST_FAIL);
    egrfw_endstop_reset(&m);
    run(&m, c.closed_max, 100.0f, 8.0f, 1u, n);  /* in the closed window: not the open stop */
    assert_int_equal(m.open_result, EGRFW_TEST_NONE);
    run(&m, (uint16_t)(c.closed_max + 1u), 100.0f, 8.0f, 1u, n);
    assert_int_equal(m.open_result, EGRFW_TEST_FAIL);  /* beyond it: a valve short of its stop */
}

/* reset: the first reading after it has nothing to compare; no stop until a reading says so */
static void test_endstop_reset_starts_the_still_count_over(void **state)
{
    egrfw_endstop_t m;
    egrfw_endstop_cfg_t c = cfg_default();
    (void)state;
    c.closed_min = 0u;  /* a stop that reads 0 */
    assert_int_equal(egrfw_endstop_init(&m, &c), EGRFW_OK);
    run(&m, 0u, 0.0f, 0.0f, 0u, c.still_n + 1);
    assert_int_equal(m.closed_result, EGRFW_TEST_PASS);
    assert_true(m.at_closed);
    egrfw_endstop_reset(&m);
    assert_false(m.at_closed);
    assert_false(m.at_open);
    assert_int_equal(m.closed_result, EGRFW_TEST_NONE);
    run(&m, 0u, 0.0f, 0.0f, 0u, c.still_n);
    assert_int_equal(m.closed_result, EGRFW_TEST_NONE);
    run(&m, 0u, 0.0f, 0.0f, 0u, 1);
    assert_int_equal(m.closed_result, EGRFW_TEST_PASS);
    /* the open stop too */
    run(&m, 1010u, 100.0f, 8.0f, 1u, 4 * c.still_n + 1);
    assert_true(m.at_open);
    egrfw_endstop_reset(&m);
    assert_false(m.at_open);
}

/* a faulty position sensor learns nothing, whatever still_n */
static void test_endstop_disabled_learns_nothing(void **state)
{
    egrfw_endstop_t m;
    egrfw_endstop_cfg_t c = cfg_default();
    (void)state;
    c.still_n = 1u;
    assert_int_equal(egrfw_endstop_init(&m, &c), EGRFW_OK);
    for (int k = 0; k < 100; k++) {
        egrfw_endstop_step(&m, 12u, 0.0f, 0.0f, 0u, 0u);
    }
    assert_int_equal(m.closed_result, EGRFW_TEST_NONE);
    assert_int_equal(m.learned.closed_valid, 0);
    run(&m, 12u, 0.0f, 0.0f, 0u, 2);
    assert_int_equal(m.closed_result, EGRFW_TEST_PASS);
}

/* a new ECU's learned memory is one that restore accepts, whatever the RAM held before */
static void test_endstop_new_memory_is_restorable(void **state)
{
    egrfw_endstop_t m;
    const egrfw_endstop_cfg_t c = cfg_default();
    egrfw_endstop_nvm_t nvm;
    (void)state;
    memset(&m, 0xFF, sizeof m);  /* NaN in every float */
    assert_int_equal(egrfw_endstop_init(&m, &c), EGRFW_OK);
    egrfw_endstop_save(&m, &nvm);
    assert_int_equal(egrfw_endstop_restore(&m, &nvm), EGRFW_OK);
    nvm.open_valid = 2u;
    assert_int_equal(egrfw_endstop_restore(&m, &nvm), EGRFW_BAD(egrfw_endstop_nvm_t, open_valid));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_endstop_init_names_the_field),
        cmocka_unit_test(test_endstop_learns_the_closed_stop_at_power_up),
        cmocka_unit_test(test_endstop_not_a_stop),
        cmocka_unit_test(test_endstop_open_stop),
        cmocka_unit_test(test_endstop_save_restore),
        cmocka_unit_test(test_endstop_edges),
        cmocka_unit_test(test_endstop_reset_starts_the_still_count_over),
        cmocka_unit_test(test_endstop_disabled_learns_nothing),
        cmocka_unit_test(test_endstop_new_memory_is_restorable),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
