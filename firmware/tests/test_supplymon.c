#include <math.h>
#include "test_util.h"
#include "egrfw/supplymon.h"
#include "egrfw/diag.h"

static egrfw_supplymon_cfg_t cfg_default(void)
{
    egrfw_diag_cfg_t d;
    egrfw_diag_cfg_default(&d);
    d.supply.under_V = 8.0f;  /* the thresholds these tests were written for (the defaults: 5 / 5.5 V) */
    d.supply.under_resume_V = 8.5f;
    return d.supply;
}

#define BAD(field) EGRFW_BAD(egrfw_supplymon_cfg_t, field)

static void test_supplymon_init_names_the_field(void **state)
{
    egrfw_supplymon_t m;
    egrfw_supplymon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_supplymon_init(&m, &c), EGRFW_OK);
#define CHECK(field, value, code)                          \
    do {                                                   \
        c = cfg_default();                                 \
        c.field = (value);                                 \
        assert_int_equal(egrfw_supplymon_init(&m, &c), (code)); \
    } while (0)
    CHECK(under_V, 0.0f, BAD(under_V));
    CHECK(under_resume_V, 8.0f, BAD(under_resume_V));
    CHECK(over_resume_V, 8.5f, BAD(over_resume_V));
    CHECK(over_V, 16.2f, BAD(over_V));
    CHECK(over_V, 61.0f, BAD(over_V));
    CHECK(perf_min_V, (float)NAN, BAD(perf_min_V));
    CHECK(suppress_V, (float)INFINITY, BAD(suppress_V));
    CHECK(resume_n, 0u, BAD(resume_n));
    CHECK(low_deb.inc, 0, (int32_t)(EGRFW_BAD(egrfw_debounce_cfg_t, inc) + offsetof(egrfw_supplymon_cfg_t, low_deb)));
    CHECK(high_deb.pass_at, 3,
          (int32_t)(EGRFW_BAD(egrfw_debounce_cfg_t, pass_at) + offsetof(egrfw_supplymon_cfg_t, high_deb)));
    CHECK(over_V, 60.0f, EGRFW_OK);
    CHECK(resume_n, 1u, EGRFW_OK);
#undef CHECK
}

static void run(egrfw_supplymon_t *m, float v, int n)
{
    for (int k = 0; k < n; k++) {
        egrfw_supplymon_step(m, v);
    }
}

static void test_supplymon_suspend_and_resume_with_hysteresis(void **state)
{
    egrfw_supplymon_t m;
    const egrfw_supplymon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_supplymon_init(&m, &c), EGRFW_OK);
    run(&m, 12.0f, 10);
    assert_false(m.suspend);
    run(&m, 9.0f, 10);   /* the low end of the operating range */
    assert_false(m.suspend);
    run(&m, 7.9f, 1);    /* suspends at once */
    assert_true(m.suspend);
    run(&m, 8.2f, 100);  /* above under_V, below the resume level: stays */
    assert_true(m.suspend);
    run(&m, 8.5f, c.resume_n - 1);
    assert_true(m.suspend);
    run(&m, 8.2f, 1);    /* a dip restarts the count */
    run(&m, 8.5f, c.resume_n - 1);
    assert_true(m.suspend);
    run(&m, 8.5f, 1);
    assert_false(m.suspend);  /* resumed: a crank dip does not latch */
    run(&m, 16.0f, 10);
    assert_false(m.suspend);
    run(&m, 24.0f, 1);   /* jump start */
    assert_true(m.suspend);
    run(&m, 16.5f, 100);
    assert_true(m.suspend);
    run(&m, 16.2f, c.resume_n);
    assert_false(m.suspend);
    run(&m, (float)NAN, 1);
    assert_true(m.suspend);
    assert_false(m.perf_ok);
}

/* the levels themselves: suspend BELOW under_V and ABOVE over_V, resume AT the resume levels */
static void test_supplymon_levels_are_inclusive(void **state)
{
    egrfw_supplymon_t m;
    const egrfw_supplymon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_supplymon_init(&m, &c), EGRFW_OK);
    run(&m, c.under_V, 5);
    assert_int_equal(m.suspend, 0);
    run(&m, c.over_V, 5);
    assert_int_equal(m.suspend, 0);
    run(&m, c.over_V + 0.01f, 1);
    assert_int_equal(m.suspend, 1);  /* the documented flag value */
    run(&m, c.over_resume_V, c.resume_n);
    assert_int_equal(m.suspend, 0);
    run(&m, c.under_V - 0.01f, 1);
    assert_int_equal(m.suspend, 1);
    run(&m, c.under_resume_V, c.resume_n);
    assert_int_equal(m.suspend, 0);
}

/* a new suspension before the resume starts the count over */
static void test_supplymon_a_new_suspension_restarts_the_resume_count(void **state)
{
    egrfw_supplymon_t m;
    const egrfw_supplymon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_supplymon_init(&m, &c), EGRFW_OK);
    run(&m, 4.0f, 1);
    run(&m, 12.0f, c.resume_n - 1);
    run(&m, 4.0f, 1);
    run(&m, 12.0f, c.resume_n - 1);
    assert_int_equal(m.suspend, 1);
    run(&m, 24.0f, 1);
    run(&m, 12.0f, c.resume_n - 1);
    assert_int_equal(m.suspend, 1);
    run(&m, 12.0f, 1);
    assert_int_equal(m.suspend, 0);
}

/* the DTC samples: failed BELOW under_V / ABOVE over_V, passed AT the resume levels */
static void test_supplymon_dtc_levels(void **state)
{
    egrfw_supplymon_t m;
    egrfw_supplymon_cfg_t c = cfg_default();
    (void)state;
    c.low_deb.fail_at = 1;
    c.low_deb.pass_at = 0;
    c.high_deb.fail_at = 1;
    c.high_deb.pass_at = 0;
    assert_int_equal(egrfw_supplymon_init(&m, &c), EGRFW_OK);
    run(&m, c.under_V, 1);
    assert_int_equal(m.low.result, EGRFW_TEST_NONE);  /* neither failed nor passed */
    egrfw_supplymon_reset(&m);
    run(&m, c.over_V, 1);
    assert_int_equal(m.high.result, EGRFW_TEST_NONE);
    egrfw_supplymon_reset(&m);
    run(&m, c.under_resume_V, 1);
    assert_int_equal(m.low.result, EGRFW_TEST_PASS);
    run(&m, c.under_V - 0.01f, 1);
    assert_int_equal(m.low.result, EGRFW_TEST_FAIL);
    run(&m, c.under_resume_V, 1);
    assert_int_equal(m.low.result, EGRFW_TEST_PASS);
    egrfw_supplymon_reset(&m);
    run(&m, c.over_V + 0.01f, 1);
    assert_int_equal(m.high.result, EGRFW_TEST_FAIL);
    run(&m, c.over_resume_V, 1);
    assert_int_equal(m.high.result, EGRFW_TEST_PASS);
    /* reset from failed: no verdict */
    run(&m, c.over_V + 0.01f, 1);
    run(&m, c.under_V - 0.01f, 1);
    egrfw_supplymon_reset(&m);
    assert_int_equal(m.low.result, EGRFW_TEST_NONE);
    assert_int_equal(m.high.result, EGRFW_TEST_NONE);
    assert_int_equal(m.suspend, 0);
}

static void test_supplymon_dtcs_are_slow_and_heal(void **state)
{
    egrfw_supplymon_t m;
    const egrfw_supplymon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_supplymon_init(&m, &c), EGRFW_OK);
    run(&m, 12.0f, 30);
    assert_int_equal(m.low.result, EGRFW_TEST_PASS);
    assert_int_equal(m.high.result, EGRFW_TEST_PASS);
    /* an ISO 16750-2 start: 50 ms at 4.5 V, 10 s at 6.5 V: suspended, no DTC */
    run(&m, 4.5f, 100);
    run(&m, 6.5f, 20000);
    assert_true(m.suspend);
    assert_int_equal(m.low.result, EGRFW_TEST_PASS);
    run(&m, 12.0f, 40);
    assert_false(m.suspend);
    /* a supply that stays low sets it */
    run(&m, 6.5f, c.low_deb.fail_at);
    assert_int_equal(m.low.result, EGRFW_TEST_FAIL);
    run(&m, 8.2f, 1000);  /* between the levels: no verdict */
    assert_int_equal(m.low.result, EGRFW_TEST_FAIL);
    run(&m, 12.0f, c.low_deb.fail_at);  /* healing counts all the way down */
    assert_int_equal(m.low.result, EGRFW_TEST_FAIL);
    run(&m, 12.0f, 20);
    assert_int_equal(m.low.result, EGRFW_TEST_PASS);
    run(&m, 18.0f, c.high_deb.fail_at);
    assert_int_equal(m.high.result, EGRFW_TEST_FAIL);
    run(&m, (float)NAN, 100);  /* no verdict either way */
    assert_int_equal(m.high.result, EGRFW_TEST_FAIL);
    run(&m, 16.2f, c.high_deb.fail_at + 20);
    assert_int_equal(m.high.result, EGRFW_TEST_PASS);
}

static void test_supplymon_performance_enable(void **state)
{
    egrfw_supplymon_t m;
    const egrfw_supplymon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_supplymon_init(&m, &c), EGRFW_OK);
    run(&m, 12.0f, c.powerup_n - 1);
    assert_false(m.perf_ok);  /* a few seconds after power-up */
    run(&m, 12.0f, 1);
    assert_true(m.perf_ok);
    run(&m, 9.9f, 1);
    assert_false(m.perf_ok);  /* below 10 V */
    run(&m, 10.0f, 1);
    assert_true(m.perf_ok);
    run(&m, 6.9f, 1);         /* below 7 V ... */
    run(&m, 12.0f, c.resume_n);
    assert_false(m.suspend);
    run(&m, 12.0f, c.suppress_n - c.resume_n - 1);
    assert_false(m.perf_ok);  /* ... suppresses for suppress_n */
    run(&m, 12.0f, 1);
    assert_true(m.perf_ok);
    egrfw_supplymon_reset(&m);
    assert_int_equal(m.powerup, c.powerup_n);
    assert_false(m.perf_ok);
    /* at suppress_V itself: not suppressed */
    run(&m, 12.0f, c.powerup_n);
    assert_true(m.perf_ok);
    egrfw_supplymon_step(&m, c.suppress_V);
    assert_int_equal(m.suppress, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_supplymon_init_names_the_field),
        cmocka_unit_test(test_supplymon_suspend_and_resume_with_hysteresis),
        cmocka_unit_test(test_supplymon_levels_are_inclusive),
        cmocka_unit_test(test_supplymon_a_new_suspension_restarts_the_resume_count),
        cmocka_unit_test(test_supplymon_dtc_levels),
        cmocka_unit_test(test_supplymon_dtcs_are_slow_and_heal),
        cmocka_unit_test(test_supplymon_performance_enable),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
