#include <math.h>
#include "test_util.h"
#include "diag_test_util.h"
#include "egrfw/thermal.h"

static egrfw_thermal_cfg_t cfg_winding(void)
{
    egrfw_thermal_cfg_t c;
    c.r_ohm = 0.1f;
    c.rth_K_per_W = 5.0f;
    c.tau_s = 6.0f;  /* a tenth of the default: the same curves in less time */
    c.t_amb_C = 120.0f;
    c.t_derate_C = 160.0f;
    c.t_trip_C = 180.0f;
    c.i_floor_A = 8.0f;
    return c;
}

#define TS 5.0e-3f

static void test_thermal_init_names_the_field(void **state)
{
    egrfw_thermal_t t;
    egrfw_thermal_cfg_t c = cfg_winding();
    (void)state;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_OK);
    c.r_ohm = 0.0f;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_BAD(egrfw_thermal_cfg_t, r_ohm));
    c = cfg_winding();
    c.rth_K_per_W = (float)NAN;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_BAD(egrfw_thermal_cfg_t, rth_K_per_W));
    c = cfg_winding();
    c.tau_s = 1.0e-3f;  /* shorter than a step */
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_BAD(egrfw_thermal_cfg_t, tau_s));
    c.tau_s = 2.0e4f;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_BAD(egrfw_thermal_cfg_t, tau_s));
    c = cfg_winding();
    assert_int_equal(egrfw_thermal_init(&t, &c, 0.0f), EGRFW_BAD(egrfw_thermal_cfg_t, tau_s));
    c.t_amb_C = 250.0f;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_BAD(egrfw_thermal_cfg_t, t_amb_C));
    c = cfg_winding();
    c.t_derate_C = 120.0f;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_BAD(egrfw_thermal_cfg_t, t_derate_C));
    c = cfg_winding();
    c.t_trip_C = 160.0f;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_BAD(egrfw_thermal_cfg_t, t_trip_C));
    c.t_trip_C = 500.0f;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_BAD(egrfw_thermal_cfg_t, t_trip_C));
    c = cfg_winding();
    c.i_floor_A = 11.0f;  /* 11^2 * 0.5 = 60.5 K: would hold the part above the trip */
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_BAD(egrfw_thermal_cfg_t, i_floor_A));
    c.i_floor_A = 0.0f;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_BAD(egrfw_thermal_cfg_t, i_floor_A));
    c.i_floor_A = 10.9f;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_OK);
}

/* on each edge of each range, just inside and just outside */
static void test_thermal_init_range_edges(void **state)
{
    egrfw_thermal_t t;
    egrfw_thermal_cfg_t c = cfg_winding();
    (void)state;
    c.t_amb_C = -60.0f;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_OK);
    c.t_amb_C = -60.01f;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_BAD(egrfw_thermal_cfg_t, t_amb_C));
    c = cfg_winding();
    c.tau_s = 1.0e4f;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_OK);
    c.tau_s = 1.001e4f;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_BAD(egrfw_thermal_cfg_t, tau_s));
    c.tau_s = TS;  /* one step */
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_OK);
    /* i_floor^2 r rth must stay below t_trip - t_amb: equal is refused (exact in float) */
    c = cfg_winding();
    c.r_ohm = 0.125f;
    c.rth_K_per_W = 4.0f;
    c.t_amb_C = 120.0f;
    c.t_derate_C = 140.0f;
    c.t_trip_C = 152.0f;
    c.i_floor_A = 8.0f;  /* 64 * 0.5 = 32 K = 152 - 120 */
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_BAD(egrfw_thermal_cfg_t, i_floor_A));
    c.i_floor_A = 7.99f;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_OK);
}

/* the estimate held at a temperature: a NaN sample leaves it where it is */
static float at(egrfw_thermal_t *t, float t_C, float i_max_A)
{
    t->t_C = t_C;
    return egrfw_thermal_step(t, (float)NAN, i_max_A);
}

/* trip AT t_trip (limit i_floor exactly), heal only BELOW t_derate (limit i_max) */
static void test_thermal_edges_of_the_trip_and_the_derating(void **state)
{
    egrfw_thermal_t t;
    egrfw_thermal_cfg_t c = cfg_winding();
    (void)state;
    /* numbers where the derating line at t_trip rounds away from i_floor */
    c.r_ohm = 0.125f;
    c.rth_K_per_W = 4.0f;
    c.t_amb_C = 20.0f;
    c.t_derate_C = 53.86f;
    c.t_trip_C = 58.79f;
    c.i_floor_A = 3.36f;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_OK);
    assert_true(at(&t, c.t_trip_C, 38.93f) == c.i_floor_A);
    assert_int_equal(t.result, EGRFW_TEST_FAIL);
    assert_true(at(&t, c.t_derate_C, 38.93f) == 38.93f);
    assert_int_equal(t.result, EGRFW_TEST_FAIL);  /* not healed at t_derate itself */
    (void)at(&t, c.t_trip_C - 1.0e-3f, 38.93f);
    assert_int_equal(t.result, EGRFW_TEST_FAIL);
    (void)at(&t, c.t_derate_C - 1.0e-3f, 38.93f);
    assert_int_equal(t.result, EGRFW_TEST_PASS);
    (void)at(&t, c.t_trip_C - 1.0e-3f, 38.93f);
    assert_int_equal(t.result, EGRFW_TEST_PASS);  /* kept until the trip */
}

/* the slow part at the 2 kHz position task: the estimate reaches its steady state (a plain
 * sum stalls where k (target - T) is below half an ulp of T) */
static void test_thermal_reaches_the_steady_state_at_a_long_time_constant(void **state)
{
    egrfw_thermal_t t;
    egrfw_thermal_cfg_t c = cfg_winding();
    const float ts = 5.0e-4f;
    (void)state;
    c.tau_s = 60.0f;
    assert_int_equal(egrfw_thermal_init(&t, &c, ts), EGRFW_OK);
    for (int k = 0; k < (int)(600.0f / ts); k++) {  /* 10 time constants */
        (void)egrfw_thermal_step(&t, 100.0f, 20.0f);  /* 10 A: 50 K */
    }
    ASSERT_NEAR(t.t_C, 170.0f, 0.01f);
    for (int k = 0; k < (int)(600.0f / ts); k++) {
        (void)egrfw_thermal_step(&t, 0.0f, 20.0f);
    }
    ASSERT_NEAR(t.t_C, 120.0f, 0.01f);
}

/* reset is a power-up: from any state the estimate then follows a fresh instance's bit for bit */
static void test_thermal_reset_is_a_fresh_start(void **state)
{
    egrfw_thermal_t t, fresh;
    egrfw_thermal_cfg_t c = cfg_winding();
    const float ts = 5.0e-4f;
    int differs = 0;
    (void)state;
    c.tau_s = 60.0f;
    assert_int_equal(egrfw_thermal_init(&t, &c, ts), EGRFW_OK);
    assert_int_equal(egrfw_thermal_init(&fresh, &c, ts), EGRFW_OK);
    for (int k = 0; k < 1000; k++) {
        (void)egrfw_thermal_step(&t, 400.0f, 20.0f);
    }
    egrfw_thermal_reset(&t);
    assert_true(t.i_lim_A > 1.0e30f);  /* no limit before the first step */
    for (int k = 0; k < 1000; k++) {
        const float a = egrfw_thermal_step(&t, 100.0f, 20.0f), b = egrfw_thermal_step(&fresh, 100.0f, 20.0f);
        assert_true(a == b);
        differs |= t.t_C != fresh.t_C;
    }
    assert_false(differs);
}

static void run(egrfw_thermal_t *t, float i_A, float seconds)
{
    const int n = (int)(seconds / TS);
    for (int k = 0; k < n; k++) {
        (void)egrfw_thermal_step(t, i_A * i_A, 20.0f);
    }
}

static void test_thermal_first_order_response(void **state)
{
    egrfw_thermal_t t;
    const egrfw_thermal_cfg_t c = cfg_winding();
    (void)state;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_OK);
    ASSERT_NEAR(t.t_C, 120.0f, 0.0f);
    /* 10 A: 10 W, 50 K at steady state; one time constant gives 63 % of it */
    run(&t, 10.0f, 6.0f);
    ASSERT_NEAR(t.t_C, 120.0f + 50.0f * (1.0f - t_exp_neg(1.0f)), 0.1f);
    assert_int_equal(t.result, EGRFW_TEST_PASS);
    ASSERT_NEAR(t.i_lim_A, 20.0f, 0.0f);
    run(&t, 0.0f, 60.0f);
    ASSERT_NEAR(t.t_C, 120.0f, 0.01f);
    egrfw_thermal_reset(&t);
    assert_int_equal(t.result, EGRFW_TEST_NONE);
}

static void test_thermal_derates_before_it_trips(void **state)
{
    egrfw_thermal_t t;
    const egrfw_thermal_cfg_t c = cfg_winding();
    float lim = 20.0f;
    (void)state;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_OK);
    /* a controller that obeys the limit: stall current at the limit for 60 time constants */
    for (int k = 0; k < (int)(360.0f / TS); k++) {
        lim = egrfw_thermal_step(&t, lim * lim, 20.0f);
        assert_true(t.t_C < c.t_trip_C);
    }
    assert_int_not_equal(t.result, EGRFW_TEST_FAIL);
    /* it settles where the derated limit holds the temperature: between floor and 20 A */
    assert_true(lim > c.i_floor_A && lim < 20.0f);
    ASSERT_NEAR(t.t_C, 120.0f + lim * lim * 0.5f, 0.5f);
    /* the derating line: halfway between t_derate and t_trip, halfway between i_max and the floor */
    t.t_C = 170.0f;
    ASSERT_NEAR(egrfw_thermal_step(&t, 0.0f, 20.0f), 14.0f, 0.05f);  /* the step cools it a little */
}

static void test_thermal_trips_on_excess_current_and_heals_when_cool(void **state)
{
    egrfw_thermal_t t;
    const egrfw_thermal_cfg_t c = cfg_winding();
    (void)state;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_OK);
    /* the sensor reads low: 20 A flows whatever the limit says, 200 K at steady state */
    run(&t, 20.0f, 3.0f);
    assert_true(t.t_C >= c.t_trip_C);
    assert_int_equal(t.result, EGRFW_TEST_FAIL);
    ASSERT_NEAR(t.i_lim_A, c.i_floor_A, 0.0f);
    /* cooling below the trip is not enough: it heals below the derating start */
    while (t.t_C >= 165.0f) {
        (void)egrfw_thermal_step(&t, 0.0f, 20.0f);
    }
    assert_int_equal(t.result, EGRFW_TEST_FAIL);
    run(&t, 0.0f, 3.0f);
    assert_true(t.t_C < c.t_derate_C);
    assert_int_equal(t.result, EGRFW_TEST_PASS);
}

static void test_thermal_guards(void **state)
{
    egrfw_thermal_t t;
    const egrfw_thermal_cfg_t c = cfg_winding();
    (void)state;
    assert_int_equal(egrfw_thermal_init(&t, &c, TS), EGRFW_OK);
    (void)egrfw_thermal_step(&t, (float)NAN, 20.0f);
    (void)egrfw_thermal_step(&t, -1.0f, 20.0f);
    ASSERT_NEAR(t.t_C, 120.0f, 0.0f);  /* ignored */
    for (int k = 0; k < 10000; k++) {
        (void)egrfw_thermal_step(&t, 3.0e38f, 20.0f);
    }
    assert_true(t.t_C <= c.t_trip_C + 1000.0f);  /* a wild sample cannot make it infinite */
    assert_int_equal(t.result, EGRFW_TEST_FAIL);
    ASSERT_NEAR(egrfw_thermal_step(&t, 0.0f, (float)NAN), 0.0f, 0.0f);
    ASSERT_NEAR(egrfw_thermal_step(&t, 0.0f, 5.0f), 5.0f, 0.0f);  /* never above i_max */
    t.t_C = 120.0f;
    ASSERT_NEAR(egrfw_thermal_step(&t, 0.0f, -3.0f), 0.0f, 0.0f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_thermal_init_names_the_field),
        cmocka_unit_test(test_thermal_init_range_edges),
        cmocka_unit_test(test_thermal_edges_of_the_trip_and_the_derating),
        cmocka_unit_test(test_thermal_reaches_the_steady_state_at_a_long_time_constant),
        cmocka_unit_test(test_thermal_reset_is_a_fresh_start),
        cmocka_unit_test(test_thermal_first_order_response),
        cmocka_unit_test(test_thermal_derates_before_it_trips),
        cmocka_unit_test(test_thermal_trips_on_excess_current_and_heals_when_cool),
        cmocka_unit_test(test_thermal_guards),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
