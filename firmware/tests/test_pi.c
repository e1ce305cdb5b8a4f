#include "test_util.h"
#include "egrfw/pi.h"

static egrfw_pi_cfg_t cfg_default(void)
{
    egrfw_pi_cfg_t c;
    c.kp = 1.0f;
    c.ki = 100.0f;
    c.ts = 1.0e-3f;
    c.out_min = -1.0f;
    c.out_max = 1.0f;
    return c;
}

static void test_pi_init_rejects_bad_cfg(void **state)
{
    egrfw_pi_t pi;
    egrfw_pi_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_pi_init(&pi, &c), EGRFW_OK);
    c.ts = 0.0f;
    assert_int_not_equal(egrfw_pi_init(&pi, &c), EGRFW_OK);
    c = cfg_default();
    c.out_min = 2.0f;
    assert_int_not_equal(egrfw_pi_init(&pi, &c), EGRFW_OK);
    c = cfg_default();
    c.kp = -1.0f;
    assert_int_not_equal(egrfw_pi_init(&pi, &c), EGRFW_OK);
    c = cfg_default();
    c.ki = -1.0f;
    assert_int_not_equal(egrfw_pi_init(&pi, &c), EGRFW_OK);
}

static void test_pi_linear(void **state)
{
    egrfw_pi_t pi;
    egrfw_pi_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_pi_init(&pi, &c), EGRFW_OK);
    /* e = 0.1: u = 0.1 + 100*1e-3*0.1 = 0.11, then 0.12 */
    ASSERT_NEAR(egrfw_pi_step(&pi, 0.1f), 0.11f, 1e-6f);
    ASSERT_NEAR(egrfw_pi_step(&pi, 0.1f), 0.12f, 1e-6f);
    assert_int_equal(pi.saturated, 0);
    egrfw_pi_reset(&pi);
    ASSERT_NEAR(pi.integ, 0.0f, 0.0f);
}

static void test_pi_antiwindup(void **state)
{
    egrfw_pi_t pi;
    egrfw_pi_cfg_t c = cfg_default();
    int k;
    int steps_to_leave = -1;
    (void)state;
    assert_int_equal(egrfw_pi_init(&pi, &c), EGRFW_OK);
    /* long saturation: 10 s at e = 0.5 would integrate to 500 without anti-windup */
    for (k = 0; k < 10000; k++) {
        (void)egrfw_pi_step(&pi, 0.5f);
    }
    ASSERT_NEAR(pi.u, 1.0f, 1e-6f);
    assert_int_equal(pi.saturated, 0); /* integrated exactly up to the edge */
    /* the integrator holds the output at the edge: 0.5 + 0.5 */
    ASSERT_NEAR(pi.integ, 0.5f, 1e-5f);
    assert_true(pi.integ <= c.out_max);
    assert_true(pi.integ >= c.out_min);
    /* error changes sign: output must leave saturation within a couple of steps */
    for (k = 0; k < 5; k++) {
        const float u = egrfw_pi_step(&pi, -0.2f);
        if (u < c.out_max) {
            steps_to_leave = k + 1;
            break;
        }
    }
    assert_true(steps_to_leave >= 1);
    assert_true(steps_to_leave <= 2);
}

static void test_pi_ki_zero_freezes(void **state)
{
    egrfw_pi_t pi;
    egrfw_pi_cfg_t c = cfg_default();
    float held;
    (void)state;
    assert_int_equal(egrfw_pi_init(&pi, &c), EGRFW_OK);
    (void)egrfw_pi_step(&pi, 0.2f);
    held = pi.integ;
    (void)egrfw_pi_step_ex(&pi, 0.3f, 0.0f, -1.0f, 1.0f);
    ASSERT_NEAR(pi.integ, held, 0.0f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pi_init_rejects_bad_cfg),
        cmocka_unit_test(test_pi_linear),
        cmocka_unit_test(test_pi_antiwindup),
        cmocka_unit_test(test_pi_ki_zero_freezes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
