#include <math.h>
#include "test_util.h"
#include "egrfw/devmon.h"
#include "egrfw/diag.h"

static egrfw_devmon_cfg_t cfg_default(void)
{
    egrfw_diag_cfg_t d;
    egrfw_diag_cfg_default(&d);
    return d.dev;
}

static void test_devmon_init_names_the_field(void **state)
{
    egrfw_devmon_t m;
    egrfw_devmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_OK);
    c.err_pct = 0.0f;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_BAD(egrfw_devmon_cfg_t, err_pct));
    c = cfg_default();
    c.progress_pct = (float)NAN;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_BAD(egrfw_devmon_cfg_t, progress_pct));
    c = cfg_default();
    c.step_pct = -1.0f;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_BAD(egrfw_devmon_cfg_t, step_pct));
    c = cfg_default();
    c.move_n_per_pct = 1001.0f;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_BAD(egrfw_devmon_cfg_t, move_n_per_pct));
    c = cfg_default();
    c.step_pct = 0.0f;  /* the edges are accepted: every change is a move */
    c.move_n_per_pct = 0.0f;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_OK);
    c.move_n_per_pct = 1000.0f;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_OK);
    c = cfg_default();
    c.deb.fail_at = 0;
    assert_int_equal(egrfw_devmon_init(&m, &c),
                     (int32_t)(EGRFW_BAD(egrfw_debounce_cfg_t, fail_at) + offsetof(egrfw_devmon_cfg_t, deb)));
}

/* samples until the monitor fails, the valve at pos while the setpoint is sp */
static int until_fail(egrfw_devmon_t *m, float sp, float pos, int max)
{
    for (int k = 1; k <= max; k++) {
        egrfw_devmon_step(m, sp, pos, 1u);
        if (m->deb.result == EGRFW_TEST_FAIL) {
            return k;
        }
    }
    return -1;
}

static void test_devmon_stuck_valve_after_a_step(void **state)
{
    egrfw_devmon_t m;
    const egrfw_devmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_OK);
    for (int k = 0; k < 440; k++) {  /* power-up: the first setpoint is a move (from 0 %) */
        egrfw_devmon_step(&m, 10.0f, 10.2f, 1u);
        assert_int_equal(m.deb.result, EGRFW_TEST_NONE);
    }
    for (int k = 0; k < 39; k++) {
        egrfw_devmon_step(&m, 10.0f, 10.2f, 1u);
    }
    assert_int_equal(m.deb.result, EGRFW_TEST_NONE);  /* 40 passes to qualify */
    egrfw_devmon_step(&m, 10.0f, 10.2f, 1u);
    assert_int_equal(m.deb.result, EGRFW_TEST_PASS);
    /* 10 -> 60 %, the valve does not follow: the move's allowance (0.2 s + 2 ms/%), then 0.2 s */
    assert_int_equal(until_fail(&m, 60.0f, 10.0f, 5000), 400 + 200 + 400);
    egrfw_devmon_reset(&m);
    assert_int_equal(m.deb.result, EGRFW_TEST_NONE);
}

static void test_devmon_progress_is_a_move(void **state)
{
    egrfw_devmon_t m;
    const egrfw_devmon_cfg_t c = cfg_default();
    float pos = 0.0f;
    (void)state;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_OK);
    egrfw_devmon_step(&m, 0.0f, 0.0f, 1u);
    /* a valve that ratchets towards 10 %: 0.6 % every 0.3 s, takes 5 s, never deviates */
    for (int k = 0; k < 10000; k++) {
        if (k > 0 && k % 600 == 0 && pos < 9.5f) {
            pos += 0.6f;
        }
        egrfw_devmon_step(&m, 10.0f, pos, 1u);
        assert_int_not_equal(m.deb.result, EGRFW_TEST_FAIL);
    }
    assert_int_equal(m.deb.result, EGRFW_TEST_PASS);
    /* ... but one that stops short by more than err_pct does */
    egrfw_devmon_reset(&m);
    egrfw_devmon_step(&m, 0.0f, 0.0f, 1u);
    pos = 0.0f;
    for (int k = 0; k < 2000; k++) {
        if (k % 100 == 0 && pos < 4.0f) {
            pos += 0.6f;
        }
        egrfw_devmon_step(&m, 10.0f, pos, 1u);
    }
    assert_int_equal(m.deb.result, EGRFW_TEST_FAIL);
}

static void test_devmon_ramp_and_enable(void **state)
{
    egrfw_devmon_t m;
    const egrfw_devmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_OK);
    egrfw_devmon_step(&m, 20.0f, 20.0f, 1u);
    /* a setpoint ramp of 10 %/s that the valve follows 3 % behind: each 0.5 % re-arms */
    for (int k = 0; k < 4000; k++) {
        const float sp = 20.0f + 0.005f * (float)k;
        egrfw_devmon_step(&m, sp, sp - 3.0f, 1u);
    }
    assert_int_equal(m.deb.result, EGRFW_TEST_PASS);
    /* the valve sticks during the ramp: caught although the setpoint keeps changing */
    {
        int k = 0;
        while (m.deb.result != EGRFW_TEST_FAIL && k < 4000) {
            egrfw_devmon_step(&m, 40.0f + 0.005f * (float)k, 37.0f, 1u);
            k++;
        }
        assert_int_equal(m.deb.result, EGRFW_TEST_FAIL);
        assert_true(k > 400 && k < 1500);  /* 5 % behind after 0.2 s, then 0.2 s, plus what is left */
    }
    /* disabled: no verdict, and the clock waits */
    egrfw_devmon_reset(&m);
    for (int k = 0; k < 3000; k++) {
        egrfw_devmon_step(&m, 50.0f, 10.0f, 0u);
    }
    assert_int_equal(m.deb.result, EGRFW_TEST_NONE);
    /* the first sample (still disabled) was the move from 0 %: 400 + 200, then 0.2 s */
    assert_int_equal(until_fail(&m, 50.0f, 10.0f, 5000), 400 + 200 + 400);
    /* non-finite inputs change nothing */
    egrfw_devmon_step(&m, (float)NAN, 10.0f, 1u);
    egrfw_devmon_step(&m, 50.0f, (float)INFINITY, 1u);
    ASSERT_NEAR(m.sp_last, 50.0f, 0.0f);
    /* a huge step saturates the allowance */
    egrfw_devmon_step(&m, 3.0e38f, 10.0f, 1u);
    assert_int_equal(m.allow, 65534u);  /* saturated, one sample used */
    egrfw_devmon_step(&m, -3.0e38f, 10.0f, 1u);
    assert_int_equal(m.allow, 65534u);  /* saturated, one sample used */
}

/* found with UBSan: a step between two huge setpoints is inf; with no allowance per %
 * the product was NaN, converted to an integer (undefined) */
static void test_devmon_huge_step_without_allowance_per_pct(void **state)
{
    egrfw_devmon_t m;
    egrfw_devmon_cfg_t c = cfg_default();
    (void)state;
    c.move_n_per_pct = 0.0f;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_OK);
    egrfw_devmon_step(&m, 3.0e38f, 0.0f, 1u);
    egrfw_devmon_step(&m, -3.0e38f, 0.0f, 1u);
    /* the second step joins the move still in progress: nothing added, two samples used */
    assert_int_equal(m.allow, c.move_n - 2u);
    ASSERT_NEAR(m.sp_last, -3.0e38f, 0.0f);
}

static void run(egrfw_devmon_t *m, float sp, float pos, uint8_t enable, int n)
{
    for (int k = 0; k < n; k++) {
        egrfw_devmon_step(m, sp, pos, enable);
    }
}

/* settled and passed at sp = pos = 10 %, the power-up move's allowance used up */
static void settle(egrfw_devmon_t *m)
{
    run(m, 10.0f, 10.0f, 1u, 1000);
    assert_int_equal(m->deb.result, EGRFW_TEST_PASS);
    assert_int_equal(m->allow, 0u);
}

/* the numbers of the default config: move_n 400, 4 samples per %, fail_at 400, progress_n 400 */
static void test_devmon_step_edges(void **state)
{
    egrfw_devmon_t m;
    const egrfw_devmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_OK);
    /* a change of exactly step_pct is no move: the deviation counts at once */
    settle(&m);
    assert_int_equal(until_fail(&m, 10.5f, 4.0f, 5000), c.deb.fail_at);
    /* a step of exactly err_pct is a move but not a new one: its part only, 5 % x 4 */
    egrfw_devmon_reset(&m);
    settle(&m);
    assert_int_equal(until_fail(&m, 15.0f, 9.0f, 5000), 20 + c.deb.fail_at);
    /* a deviation of exactly err_pct passes */
    egrfw_devmon_reset(&m);
    settle(&m);
    run(&m, 15.0f, 10.0f, 1u, 20 + 1);
    assert_int_equal(m.deb.result, EGRFW_TEST_PASS);
    assert_int_equal(m.deb.count, c.deb.pass_at);
}

/* reset: the first setpoint after it is a move again (from 0 %), like at power-up */
static void test_devmon_reset_makes_the_next_setpoint_a_move(void **state)
{
    egrfw_devmon_t m;
    const egrfw_devmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_OK);
    settle(&m);
    egrfw_devmon_reset(&m);
    /* 0.3 % is less than step_pct from 0, but the first setpoint is a move: move_n + 0.3 x 4 */
    assert_int_equal(until_fail(&m, 0.3f, 10.0f, 5000), 401 + c.deb.fail_at);
}

/* a new move restarts the deviation clock: the failures before it do not count */
static void test_devmon_a_new_move_restarts_the_clock(void **state)
{
    egrfw_devmon_t m;
    const egrfw_devmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_OK);
    settle(&m);
    run(&m, 10.0f, 20.0f, 1u, 200);  /* half way to a failure */
    assert_int_equal(m.deb.count, 200);
    /* a step of 20 % with no move in progress: 400 + 80 samples, then the whole 400 again */
    assert_int_equal(until_fail(&m, 30.0f, 20.0f, 5000), 480 + c.deb.fail_at);
}

/* progress is measured from the smallest deviation since the move: getting closer, then
 * away again, is not progress; one progress allows progress_n once, not for ever */
static void test_devmon_progress_counts_from_the_best(void **state)
{
    egrfw_devmon_t m;
    const egrfw_devmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_OK);
    settle(&m);
    run(&m, 50.0f, 10.0f, 1u, 100);  /* move 10 -> 50 %: allowance 400 + 160 */
    run(&m, 50.0f, 40.0f, 1u, 100);  /* gets within 10 % */
    run(&m, 50.0f, 35.0f, 1u, 360);  /* falls back to 15 % */
    assert_int_equal(m.allow, 0u);
    assert_int_equal(until_fail(&m, 50.0f, 35.0f, 5000), c.deb.fail_at);
    /* a single progress, then stuck: progress_n, then the deviation counts */
    egrfw_devmon_reset(&m);
    settle(&m);
    run(&m, 50.0f, 10.0f, 1u, 560);  /* the allowance used up, no progress */
    assert_int_equal(m.allow, 0u);
    /* the sample that sees the progress, progress_n more, then the deviation counts */
    assert_int_equal(until_fail(&m, 50.0f, 20.0f, 5000), 1 + c.progress_n + c.deb.fail_at);
    /* the same with no samples allowed after a progress: the progress itself is the new best */
    {
        egrfw_devmon_t q;
        egrfw_devmon_cfg_t c0 = cfg_default();
        c0.progress_n = 0u;
        assert_int_equal(egrfw_devmon_init(&q, &c0), EGRFW_OK);
        settle(&q);
        run(&q, 50.0f, 10.0f, 1u, 560);
        assert_int_equal(until_fail(&q, 50.0f, 20.0f, 5000), 1 + c0.deb.fail_at);
    }
    /* exactly progress_pct closer is not progress (more than it is) */
    egrfw_devmon_reset(&m);
    settle(&m);
    run(&m, 50.0f, 10.0f, 1u, 560);
    assert_int_equal(until_fail(&m, 50.0f, 10.5f, 5000), c.deb.fail_at);
    /* a pass in between: the smallest deviation is the passed one */
    egrfw_devmon_reset(&m);
    settle(&m);
    run(&m, 50.0f, 10.0f, 1u, 560);
    run(&m, 50.0f, 50.0f, 1u, 1);
    assert_int_equal(until_fail(&m, 50.0f, 11.0f, 5000), c.deb.fail_at);
}

/* the clock starts when the monitor is enabled: the deviation reached while disabled is
 * the reference, not a progress */
static void test_devmon_enable_starts_from_the_present_deviation(void **state)
{
    egrfw_devmon_t m;
    const egrfw_devmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_OK);
    settle(&m);
    run(&m, 50.0f, 10.0f, 1u, 560);
    run(&m, 50.0f, 30.0f, 0u, 100);
    assert_int_equal(until_fail(&m, 50.0f, 30.0f, 5000), c.deb.fail_at);
}

/* one non-finite input changes nothing: no sample, no move */
static void test_devmon_one_non_finite_input_changes_nothing(void **state)
{
    egrfw_devmon_t m;
    const egrfw_devmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_OK);
    settle(&m);
    run(&m, 10.0f, 30.0f, 1u, 100);
    const int16_t count = m.deb.count;
    run(&m, (float)NAN, 30.0f, 1u, 100);
    run(&m, 10.0f, (float)NAN, 1u, 100);
    run(&m, (float)INFINITY, 30.0f, 1u, 100);
    run(&m, 10.0f, -(float)INFINITY, 1u, 100);
    assert_int_equal(m.deb.count, count);
    ASSERT_NEAR(m.sp_last, 10.0f, 0.0f);
    assert_int_equal(m.allow, 0u);
}

/* the allowance saturates at 65535 samples, from a step that asks for more */
static void test_devmon_allowance_saturates(void **state)
{
    egrfw_devmon_t m;
    const egrfw_devmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_devmon_init(&m, &c), EGRFW_OK);
    settle(&m);
    egrfw_devmon_step(&m, 10.0f + 20000.0f, 10.0f, 1u);  /* 80,000 samples asked */
    assert_int_equal(m.allow, 65534u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_devmon_init_names_the_field),
        cmocka_unit_test(test_devmon_stuck_valve_after_a_step),
        cmocka_unit_test(test_devmon_progress_is_a_move),
        cmocka_unit_test(test_devmon_ramp_and_enable),
        cmocka_unit_test(test_devmon_huge_step_without_allowance_per_pct),
        cmocka_unit_test(test_devmon_step_edges),
        cmocka_unit_test(test_devmon_reset_makes_the_next_setpoint_a_move),
        cmocka_unit_test(test_devmon_a_new_move_restarts_the_clock),
        cmocka_unit_test(test_devmon_progress_counts_from_the_best),
        cmocka_unit_test(test_devmon_enable_starts_from_the_present_deviation),
        cmocka_unit_test(test_devmon_one_non_finite_input_changes_nothing),
        cmocka_unit_test(test_devmon_allowance_saturates),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
