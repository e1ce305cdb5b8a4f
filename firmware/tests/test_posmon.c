#include <math.h>
#include "test_util.h"
#include "egrfw/posmon.h"
#include "egrfw/diag.h"

static egrfw_posmon_cfg_t cfg_default(void)
{
    egrfw_diag_cfg_t d;
    egrfw_diag_cfg_default(&d);
    return d.pos;
}

static void test_posmon_init_names_the_field(void **state)
{
    egrfw_posmon_t m;
    egrfw_posmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_OK);
    c.adc_max = c.adc_min;
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_BAD(egrfw_posmon_cfg_t, adc_max));
    c = cfg_default();
    c.jump_counts = 0u;
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_BAD(egrfw_posmon_cfg_t, jump_counts));
    c = cfg_default();
    c.still_n = 0u;
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_BAD(egrfw_posmon_cfg_t, still_n));
    c = cfg_default();
    c.stuck_pct = 0.0f;
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_BAD(egrfw_posmon_cfg_t, stuck_pct));
    c = cfg_default();
    c.pct_per_Vs_min = (float)INFINITY;
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_BAD(egrfw_posmon_cfg_t, pct_per_Vs_min));
    c = cfg_default();
    c.stuck_i_min_A = -1.0f;
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_BAD(egrfw_posmon_cfg_t, stuck_i_min_A));
    c = cfg_default();
    c.range_deb.dec = 0;
    assert_int_equal(egrfw_posmon_init(&m, &c),
                     (int32_t)(EGRFW_BAD(egrfw_debounce_cfg_t, dec) + offsetof(egrfw_posmon_cfg_t, range_deb)));
    c = cfg_default();
    c.stuck_deb.fail_at = 0;
    assert_int_equal(egrfw_posmon_init(&m, &c), (int32_t)(EGRFW_BAD(egrfw_debounce_cfg_t, fail_at) +
                                                          offsetof(egrfw_posmon_cfg_t, stuck_deb)));
    c = cfg_default();
    c.range_win.window_n = 0u;
    assert_int_equal(egrfw_posmon_init(&m, &c), (int32_t)(EGRFW_BAD(egrfw_window_cfg_t, window_n) +
                                                          offsetof(egrfw_posmon_cfg_t, range_win)));
    c = cfg_default();
    c.jump_win.pass_n = c.jump_win.fail_n;
    assert_int_equal(egrfw_posmon_init(&m, &c), (int32_t)(EGRFW_BAD(egrfw_window_cfg_t, pass_n) +
                                                          offsetof(egrfw_posmon_cfg_t, jump_win)));
}

static void steps(egrfw_posmon_t *m, uint16_t adc, int n)
{
    for (int k = 0; k < n; k++) {
        egrfw_posmon_step(m, adc, 0.0f, 0.0f, 0u);
    }
}

static void test_posmon_init_range_edges(void **state)
{
    egrfw_posmon_t m;
    egrfw_posmon_cfg_t c = cfg_default();
    (void)state;
    c.jump_counts = 1u;
    c.still_n = 1u;
    c.stuck_i_min_A = 0.0f;
    c.adc_max = (uint16_t)(c.adc_min + 1u);
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_OK);
}

/* reset: every test starts over, nothing of the old state leaks into the new verdicts */
static void test_posmon_reset_starts_every_test_over(void **state)
{
    egrfw_posmon_t m;
    egrfw_posmon_cfg_t c = cfg_default();
    int k;
    (void)state;
    c.stuck_deb.fail_at = 1;
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_OK);
    steps(&m, 0u, 20);      /* low: counter and window failed */
    steps(&m, 2000u, 20);   /* high too */
    steps(&m, 500u, 1);
    steps(&m, 600u, 1);     /* a jump */
    for (k = 0; k < 20; k++) {
        egrfw_posmon_step(&m, 600u, 0.01f, 5.0f, 1u);  /* stuck, and still */
    }
    assert_int_equal(egrfw_posmon_low(&m), EGRFW_TEST_FAIL);
    assert_int_equal(egrfw_posmon_high(&m), EGRFW_TEST_FAIL);
    assert_int_equal(m.jump.result, EGRFW_TEST_FAIL);
    assert_int_equal(m.stuck.result, EGRFW_TEST_FAIL);
    assert_true(egrfw_posmon_still(&m));
    egrfw_posmon_reset(&m);
    assert_int_equal(egrfw_posmon_low(&m), EGRFW_TEST_NONE);
    assert_int_equal(egrfw_posmon_high(&m), EGRFW_TEST_NONE);
    assert_int_equal(m.jump.result, EGRFW_TEST_NONE);
    assert_int_equal(m.stuck.result, EGRFW_TEST_NONE);
    assert_int_equal(egrfw_window_count(&m.low_win), 0u);
    assert_int_equal(egrfw_window_count(&m.high_win), 0u);
    assert_int_equal(egrfw_window_count(&m.jump), 0u);
    ASSERT_NEAR(m.travel_pct, 0.0f, 0.0f);
    assert_false(egrfw_posmon_still(&m));
    /* the first sample after a reset has nothing to compare: no jump, not still */
    egrfw_posmon_step(&m, 900u, 0.01f, 5.0f, 1u);
    assert_int_equal(m.jump.result, EGRFW_TEST_NONE);
    assert_int_equal(egrfw_window_count(&m.jump), 0u);
    assert_int_equal(m.stuck.result, EGRFW_TEST_NONE);
    assert_false(egrfw_posmon_still(&m));
    /* one in range: the window passes at once, the counter has not qualified: not passed yet */
    assert_int_equal(m.low_win.result, EGRFW_TEST_PASS);
    assert_int_equal(m.low.result, EGRFW_TEST_NONE);
    assert_int_equal(egrfw_posmon_low(&m), EGRFW_TEST_NONE);
    assert_int_equal(egrfw_posmon_high(&m), EGRFW_TEST_NONE);
}

static void test_posmon_range_counter(void **state)
{
    egrfw_posmon_t m;
    const egrfw_posmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_OK);
    steps(&m, 500u, 30);
    assert_int_equal(egrfw_posmon_low(&m), EGRFW_TEST_PASS);
    assert_int_equal(egrfw_posmon_high(&m), EGRFW_TEST_PASS);
    /* open circuit: the ADC reads 0; 3 samples (1.5 ms) qualify */
    steps(&m, 0u, 2);
    assert_int_equal(egrfw_posmon_low(&m), EGRFW_TEST_PASS);
    steps(&m, 0u, 1);
    assert_int_equal(egrfw_posmon_low(&m), EGRFW_TEST_FAIL);
    assert_int_equal(egrfw_posmon_high(&m), EGRFW_TEST_PASS);
    /* the edges of the valid range are valid */
    egrfw_posmon_reset(&m);
    steps(&m, c.adc_min, 30);
    steps(&m, c.adc_max, 30);
    assert_int_equal(egrfw_posmon_low(&m), EGRFW_TEST_PASS);
    assert_int_equal(egrfw_posmon_high(&m), EGRFW_TEST_PASS);
    steps(&m, (uint16_t)(c.adc_max + 1u), 3);
    assert_int_equal(egrfw_posmon_high(&m), EGRFW_TEST_FAIL);
    /* healing: the counter down to pass_at and the window emptied */
    steps(&m, 500u, 22);
    assert_int_equal(egrfw_posmon_high(&m), EGRFW_TEST_FAIL);
    steps(&m, 500u, 400);
    assert_int_equal(egrfw_posmon_high(&m), EGRFW_TEST_PASS);
}

static void test_posmon_range_intermittent(void **state)
{
    egrfw_posmon_t m;
    const egrfw_posmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_OK);
    /* a loose contact: one sample in four reads 0; the counter never gets to 3 */
    for (int k = 0; k < 100; k++) {
        egrfw_posmon_step(&m, (k % 4 == 0) ? 0u : 500u, 0.0f, 0.0f, 0u);
    }
    assert_int_not_equal(m.low.result, EGRFW_TEST_FAIL);
    assert_int_equal(m.low_win.result, EGRFW_TEST_FAIL);
    assert_int_equal(egrfw_posmon_low(&m), EGRFW_TEST_FAIL);
    assert_int_equal(egrfw_posmon_high(&m), EGRFW_TEST_PASS);
}

static void test_posmon_jump(void **state)
{
    egrfw_posmon_t m;
    const egrfw_posmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_OK);
    steps(&m, 500u, 5);
    egrfw_posmon_step(&m, (uint16_t)(500u + c.jump_counts), 0.0f, 0.0f, 0u);  /* fast, not impossible */
    assert_int_equal(m.jump.result, EGRFW_TEST_PASS);
    steps(&m, 500u, 1);  /* back by exactly jump_counts */
    assert_int_equal(m.jump.result, EGRFW_TEST_PASS);
    egrfw_posmon_step(&m, 550u, 0.0f, 0.0f, 0u);  /* a 5 % offset step */
    assert_int_equal(m.jump.result, EGRFW_TEST_FAIL);
    steps(&m, 550u, 500);
    assert_int_equal(m.jump.result, EGRFW_TEST_PASS);
    /* into and out of the invalid range is the range test's, not a jump */
    steps(&m, 0u, 1);
    steps(&m, 550u, 1);
    assert_int_equal(m.jump.result, EGRFW_TEST_PASS);
}

static void test_posmon_still(void **state)
{
    egrfw_posmon_t m;
    const egrfw_posmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_OK);
    steps(&m, 500u, c.still_n);  /* the first sample has nothing to compare */
    assert_false(egrfw_posmon_still(&m));
    steps(&m, 500u, 1);
    assert_true(egrfw_posmon_still(&m));
    steps(&m, 501u, 1);
    assert_false(egrfw_posmon_still(&m));
    steps(&m, 501u, c.still_n - 1);  /* the count starts over at the change */
    assert_false(egrfw_posmon_still(&m));
    steps(&m, 501u, 1);
    assert_true(egrfw_posmon_still(&m));
    steps(&m, 0u, 1);
    assert_false(egrfw_posmon_still(&m));
    /* out of range and back: it starts over, the first sample has nothing to compare */
    steps(&m, 501u, c.still_n);
    assert_false(egrfw_posmon_still(&m));
    steps(&m, 501u, 1);
    assert_true(egrfw_posmon_still(&m));
}

/* stuck: EMF travel MORE than stuck_pct without a count, at stuck_i_min_A of current or more */
static void test_posmon_stuck_edges(void **state)
{
    egrfw_posmon_t m;
    egrfw_posmon_cfg_t c = cfg_default();
    int k;
    (void)state;
    c.stuck_pct = 4.0f;
    c.pct_per_Vs_min = 1.0f;
    c.stuck_i_min_A = 2.0f;
    c.stuck_deb.inc = 1;
    c.stuck_deb.fail_at = 1;  /* the first failed sample qualifies */
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_OK);
    steps(&m, 500u, 1);
    for (k = 0; k < 16; k++) {  /* 16 x 0.25 % = exactly stuck_pct: not more */
        egrfw_posmon_step(&m, 500u, 0.25f, c.stuck_i_min_A, 1u);
    }
    ASSERT_NEAR(m.travel_pct, 4.0f, 0.0f);
    assert_int_equal(m.stuck.result, EGRFW_TEST_NONE);
    egrfw_posmon_step(&m, 500u, 0.25f, c.stuck_i_min_A, 1u);
    assert_int_equal(m.stuck.result, EGRFW_TEST_FAIL);
    for (k = 0; k < 100; k++) {
        egrfw_posmon_step(&m, 500u, 0.25f, c.stuck_i_min_A, 1u);
    }
    ASSERT_NEAR(m.travel_pct, 2.0f * c.stuck_pct, 0.0f);  /* bounded at twice the threshold */
    /* below stuck_i_min_A the test does not run: no travel counted */
    egrfw_posmon_reset(&m);
    steps(&m, 500u, 1);
    for (k = 0; k < 30; k++) {
        egrfw_posmon_step(&m, 500u, 0.25f, 1.99f, 1u);
    }
    ASSERT_NEAR(m.travel_pct, 0.0f, 0.0f);
    assert_int_equal(m.stuck.result, EGRFW_TEST_NONE);
}

static void test_posmon_stuck(void **state)
{
    egrfw_posmon_t m;
    const egrfw_posmon_cfg_t c = cfg_default();
    /* 10 V of back-EMF for a position sample: 5 mV s, 0.14 % of travel at the least gain */
    const float emf = 10.0f * 0.5e-3f;
    int k;
    (void)state;
    assert_int_equal(egrfw_posmon_init(&m, &c), EGRFW_OK);
    steps(&m, 500u, 3);
    /* no current (an open circuit): the EMF reads high but proves nothing */
    for (k = 0; k < 50; k++) {
        egrfw_posmon_step(&m, 500u, emf, 0.5f, 1u);
    }
    assert_int_equal(m.stuck.result, EGRFW_TEST_NONE);
    ASSERT_NEAR(m.travel_pct, 0.0f, 0.0f);
    /* not enabled */
    for (k = 0; k < 50; k++) {
        egrfw_posmon_step(&m, 500u, emf, 5.0f, 0u);
    }
    ASSERT_NEAR(m.travel_pct, 0.0f, 0.0f);
    /* enabled, current flowing: 1 % of EMF travel without a count */
    for (k = 0; k < 7; k++) {
        egrfw_posmon_step(&m, 500u, emf, 5.0f, 1u);
    }
    assert_int_equal(m.stuck.result, EGRFW_TEST_NONE);
    egrfw_posmon_step(&m, 500u, emf, 5.0f, 1u);
    egrfw_posmon_step(&m, 500u, emf, 5.0f, 1u);
    assert_int_equal(m.stuck.result, EGRFW_TEST_FAIL);
    for (k = 0; k < 100; k++) {
        egrfw_posmon_step(&m, 500u, emf, 5.0f, 1u);
        egrfw_posmon_step(&m, 500u, (float)NAN, 5.0f, 1u);  /* ignored */
    }
    assert_true(m.travel_pct <= 2.0f * c.stuck_pct);  /* bounded */
    /* the sensor follows again: passes */
    for (k = 0; k < 12; k++) {
        egrfw_posmon_step(&m, (uint16_t)(501u + k), emf, 5.0f, 1u);
    }
    assert_int_equal(m.stuck.result, EGRFW_TEST_PASS);
    ASSERT_NEAR(m.travel_pct, 0.0f, 0.0f);
    /* counts moving while not enabled: no verdict */
    egrfw_posmon_reset(&m);
    for (k = 0; k < 30; k++) {
        egrfw_posmon_step(&m, (uint16_t)(500u + k), emf, 5.0f, 0u);
    }
    assert_int_equal(m.stuck.result, EGRFW_TEST_NONE);
    /* an out-of-range sample clears the travel */
    for (k = 0; k < 5; k++) {
        egrfw_posmon_step(&m, 600u, emf, 5.0f, 1u);
    }
    assert_true(m.travel_pct > 0.0f);
    egrfw_posmon_step(&m, 2000u, emf, 5.0f, 1u);
    ASSERT_NEAR(m.travel_pct, 0.0f, 0.0f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_posmon_init_names_the_field),
        cmocka_unit_test(test_posmon_init_range_edges),
        cmocka_unit_test(test_posmon_reset_starts_every_test_over),
        cmocka_unit_test(test_posmon_stuck_edges),
        cmocka_unit_test(test_posmon_range_counter),
        cmocka_unit_test(test_posmon_range_intermittent),
        cmocka_unit_test(test_posmon_jump),
        cmocka_unit_test(test_posmon_still),
        cmocka_unit_test(test_posmon_stuck),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
