#include <math.h>
#include "test_util.h"
#include "egrfw/jammon.h"
#include "egrfw/diag.h"

static egrfw_jammon_cfg_t cfg_default(void)
{
    egrfw_diag_cfg_t d;
    egrfw_diag_cfg_default(&d);
    return d.jam;
}

#define BAD(field) EGRFW_BAD(egrfw_jammon_cfg_t, field)

static void push(egrfw_jammon_t *m, uint16_t adc, float i, float err, int n);

static void test_jammon_init_names_the_field(void **state)
{
    egrfw_jammon_t m;
    egrfw_jammon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_jammon_init(&m, &c), EGRFW_OK);
    c.i_frac = 0.0f;
    assert_int_equal(egrfw_jammon_init(&m, &c), BAD(i_frac));
    c.i_frac = 1.01f;
    assert_int_equal(egrfw_jammon_init(&m, &c), BAD(i_frac));
    c = cfg_default();
    c.back_frac = -0.1f;
    assert_int_equal(egrfw_jammon_init(&m, &c), BAD(back_frac));
    c = cfg_default();
    c.move_counts = 0u;
    assert_int_equal(egrfw_jammon_init(&m, &c), BAD(move_counts));
    c = cfg_default();
    c.stall_n = 0u;
    assert_int_equal(egrfw_jammon_init(&m, &c), BAD(stall_n));
    c = cfg_default();
    c.push_n = 0u;
    assert_int_equal(egrfw_jammon_init(&m, &c), BAD(push_n));
    c = cfg_default();
    c.retries = 0u;
    assert_int_equal(egrfw_jammon_init(&m, &c), BAD(retries));
    c = cfg_default();
    c.back_n = 0u;
    c.back_frac = 1.0f;
    assert_int_equal(egrfw_jammon_init(&m, &c), EGRFW_OK);
    c.back_frac = 1.01f;
    assert_int_equal(egrfw_jammon_init(&m, &c), BAD(back_frac));
    /* the low edges */
    c = cfg_default();
    c.i_frac = 1.0e-3f;
    c.back_frac = 0.0f;
    c.move_counts = 1u;
    c.stall_n = 1u;
    c.push_n = 1u;
    c.retries = 1u;
    assert_int_equal(egrfw_jammon_init(&m, &c), EGRFW_OK);
    c.i_frac = 0.9e-3f;
    assert_int_equal(egrfw_jammon_init(&m, &c), BAD(i_frac));
}

/* at exactly i_frac of the limit it is a stall; a small limit (below 1 A) is a limit too;
 * any error towards the current counts, none (at the setpoint) does not */
static void test_jammon_stall_edges(void **state)
{
    egrfw_jammon_t m;
    const egrfw_jammon_cfg_t c = cfg_default();
    int k;
    (void)state;
    assert_int_equal(egrfw_jammon_init(&m, &c), EGRFW_OK);
    for (k = 0; k < c.stall_n; k++) {
        egrfw_jammon_step(&m, 300u, c.i_frac * 20.0f, 0.02f, 20.0f, 0u, 1u);
    }
    assert_int_equal(m.phase, EGRFW_JAM_BACK);
    egrfw_jammon_reset(&m);
    for (k = 0; k < c.stall_n; k++) {
        egrfw_jammon_step(&m, 300u, 0.5f, 5.0f, 0.5f, 0u, 1u);
    }
    assert_int_equal(m.phase, EGRFW_JAM_BACK);
    assert_int_equal(m.dir, 1);
    ASSERT_NEAR(m.i_override_A, -c.back_frac * 0.5f, 0.0f);
    for (k = 0; k < c.back_n; k++) {
        egrfw_jammon_step(&m, 300u, 0.5f, 5.0f, 0.5f, 0u, 1u);
    }
    assert_int_equal(m.phase, EGRFW_JAM_PUSH);
    ASSERT_NEAR(m.i_override_A, 0.5f, 0.0f);  /* the full (small) limit, opening */
    egrfw_jammon_reset(&m);
    for (k = 0; k < 1000; k++) {
        egrfw_jammon_step(&m, 300u, 19.0f, 0.0f, 20.0f, 0u, 1u);  /* at the setpoint */
        assert_int_equal(m.timer, 0u);
        egrfw_jammon_step(&m, 300u, 19.0f, 10.0f, (float)NAN, 0u, 1u);  /* no limit known */
        assert_int_equal(m.timer, 0u);
    }
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    for (k = 0; k < 1000; k++) {
        egrfw_jammon_step(&m, 300u, 19.0f, 10.0f, (float)NAN, 0u, 1u);
        egrfw_jammon_step(&m, 300u, 0.5f, 10.0f, -3.0f, 0u, 1u);  /* a negative limit is none */
    }
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    assert_int_equal(m.result, EGRFW_TEST_NONE);
}

/* a stall is stall_n samples in a row: one sample that is not starts it over */
static void test_jammon_an_interrupted_stall_starts_over(void **state)
{
    egrfw_jammon_t m;
    const egrfw_jammon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_jammon_init(&m, &c), EGRFW_OK);
    push(&m, 300u, 19.0f, 10.0f, c.stall_n - 1);
    push(&m, 300u, 5.0f, 10.0f, 1);
    push(&m, 301u, 19.0f, 10.0f, c.stall_n - 1);
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    push(&m, 301u, 19.0f, 10.0f, 1);
    assert_int_equal(m.phase, EGRFW_JAM_BACK);
    /* moving back by exactly move_counts in a stall is motion too */
    egrfw_jammon_reset(&m);
    push(&m, 300u, 19.0f, 10.0f, 10);
    push(&m, (uint16_t)(300u - c.move_counts), 19.0f, 10.0f, 1);
    assert_int_equal(m.result, EGRFW_TEST_PASS);
    assert_int_equal(m.timer, 0u);
}

/* freed by a retry, then stuck again: a whole new stall and the whole number of tries */
static void test_jammon_each_stall_gets_every_try(void **state)
{
    egrfw_jammon_t m;
    const egrfw_jammon_cfg_t c = cfg_default();
    int k;
    (void)state;
    assert_int_equal(egrfw_jammon_init(&m, &c), EGRFW_OK);
    push(&m, 300u, 19.0f, 10.0f, c.stall_n + c.back_n + c.push_n + c.back_n);  /* one try failed */
    assert_int_equal(m.tries, 1u);
    assert_int_equal(m.phase, EGRFW_JAM_PUSH);
    push(&m, 300u, 19.0f, 10.0f, 3);
    push(&m, (uint16_t)(300u + c.move_counts), 19.0f, 10.0f, 1);  /* freed */
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    assert_int_equal(m.timer, 0u);
    /* stuck again at once: stall_n samples before the retry */
    push(&m, 303u, 19.0f, 10.0f, c.stall_n - 1);
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    push(&m, 303u, 19.0f, 10.0f, 1);
    assert_int_equal(m.phase, EGRFW_JAM_BACK);
    assert_int_equal(m.tries, 0u);
    for (k = 0; k < 10000 && m.result != EGRFW_TEST_FAIL; k++) {
        push(&m, 303u, 19.0f, 10.0f, 1);
    }
    assert_int_equal(k, c.retries * (c.back_n + c.push_n));
}

/* a back-off of one sample; none at all: straight back to the push after a try */
static void test_jammon_short_and_no_back_off(void **state)
{
    egrfw_jammon_t m;
    egrfw_jammon_cfg_t c = cfg_default();
    int k, n_back = 0;
    (void)state;
    c.back_n = 1u;
    assert_int_equal(egrfw_jammon_init(&m, &c), EGRFW_OK);
    for (k = 0; k < 10000 && m.result != EGRFW_TEST_FAIL; k++) {
        push(&m, 300u, 19.0f, 10.0f, 1);
        n_back += m.phase == EGRFW_JAM_BACK;
    }
    assert_int_equal(n_back, c.retries);
    c.back_n = 0u;
    c.retries = 2u;
    assert_int_equal(egrfw_jammon_init(&m, &c), EGRFW_OK);
    for (k = 0; k < 10000 && m.result != EGRFW_TEST_FAIL; k++) {
        push(&m, 300u, 19.0f, 10.0f, 1);
        assert_int_not_equal(m.phase, EGRFW_JAM_BACK);
    }
    assert_int_equal(k, c.stall_n + 2 * c.push_n);
}

/* a non-finite current or error stops a retry in progress, as a fault does; reset is idle */
static void test_jammon_non_finite_input_stops_the_retry(void **state)
{
    egrfw_jammon_t m;
    const egrfw_jammon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_jammon_init(&m, &c), EGRFW_OK);
    push(&m, 300u, 19.0f, 10.0f, c.stall_n + c.back_n + 1);
    assert_int_equal(m.phase, EGRFW_JAM_PUSH);
    egrfw_jammon_step(&m, 300u, (float)NAN, 10.0f, 20.0f, 0u, 1u);
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    ASSERT_NEAR(m.i_override_A, 0.0f, 0.0f);
    push(&m, 300u, 19.0f, 10.0f, c.stall_n + c.back_n + 1);
    assert_int_equal(m.phase, EGRFW_JAM_PUSH);
    egrfw_jammon_step(&m, 300u, 19.0f, (float)INFINITY, 20.0f, 0u, 1u);
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    push(&m, 300u, 19.0f, 10.0f, c.stall_n + c.back_n + 1);
    egrfw_jammon_reset(&m);
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    ASSERT_NEAR(m.i_override_A, 0.0f, 0.0f);  /* no retry current */
    assert_int_equal(m.timer, 0u);
}

/* the valve held at adc, the controller pushing with i towards an error err */
static void push(egrfw_jammon_t *m, uint16_t adc, float i, float err, int n)
{
    for (int k = 0; k < n; k++) {
        egrfw_jammon_step(m, adc, i, err, 20.0f, 0u, 1u);
    }
}

static void test_jammon_declares_after_bounded_retries(void **state)
{
    egrfw_jammon_t m;
    const egrfw_jammon_cfg_t c = cfg_default();
    int k, n_back = 0, n_push = 0;
    (void)state;
    assert_int_equal(egrfw_jammon_init(&m, &c), EGRFW_OK);
    push(&m, 300u, 19.0f, 10.0f, c.stall_n - 1);
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    ASSERT_NEAR(m.i_override_A, 0.0f, 0.0f);
    for (k = 0; k < 1000 && m.result != EGRFW_TEST_FAIL; k++) {
        egrfw_jammon_step(&m, 300u, 19.0f, 10.0f, 20.0f, 0u, 1u);
        if (k == 0) {
            assert_int_equal(m.phase, EGRFW_JAM_BACK);  /* a stall, not yet a jam */
        }
        if (m.phase == EGRFW_JAM_BACK) {
            ASSERT_NEAR(m.i_override_A, -10.0f, 0.0f);  /* back off at half the limit */
            n_back++;
        } else if (m.phase == EGRFW_JAM_PUSH) {
            ASSERT_NEAR(m.i_override_A, 20.0f, 0.0f);   /* then push at the full limit */
            n_push++;
        }
    }
    assert_int_equal(m.result, EGRFW_TEST_FAIL);
    assert_int_equal(m.dir, 1);  /* it could not open: stuck closed */
    assert_int_equal(n_back, 3 * c.back_n);
    assert_int_equal(n_push, 3 * c.push_n);
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    ASSERT_NEAR(m.i_override_A, 0.0f, 0.0f);
    /* declared for the rest of the cycle: no retry starts again */
    push(&m, 300u, 19.0f, 10.0f, 1000);
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    assert_int_equal(m.result, EGRFW_TEST_FAIL);
    egrfw_jammon_reset(&m);
    assert_int_equal(m.result, EGRFW_TEST_NONE);
}

static void test_jammon_freed_by_the_retry(void **state)
{
    egrfw_jammon_t m;
    const egrfw_jammon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_jammon_init(&m, &c), EGRFW_OK);
    /* closing against a sticky spot */
    push(&m, 600u, -19.0f, -10.0f, c.stall_n);
    assert_int_equal(m.phase, EGRFW_JAM_BACK);
    assert_int_equal(m.dir, -1);
    egrfw_jammon_step(&m, 600u, 10.0f, -10.0f, 20.0f, 0u, 1u);
    ASSERT_NEAR(m.i_override_A, 10.0f, 0.0f);  /* backing off = opening */
    push(&m, 605u, 10.0f, -10.0f, c.back_n);   /* it moves back easily ... */
    assert_int_equal(m.phase, EGRFW_JAM_PUSH);
    push(&m, 599u, -20.0f, -10.0f, 5);         /* ... and with the run-up gets past: 1 count is not enough */
    assert_int_equal(m.phase, EGRFW_JAM_PUSH);
    push(&m, 597u, -20.0f, -10.0f, 1);
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    assert_int_equal(m.result, EGRFW_TEST_PASS);
    ASSERT_NEAR(m.i_override_A, 0.0f, 0.0f);
}

static void test_jammon_what_is_not_a_stall(void **state)
{
    egrfw_jammon_t m;
    const egrfw_jammon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_jammon_init(&m, &c), EGRFW_OK);
    /* below the limit: a valve stuck by friction that the controller is still ramping up */
    push(&m, 300u, 17.0f, 10.0f, 1000);
    /* at the limit but braking (current against the error) */
    push(&m, 300u, 19.0f, -10.0f, 1000);
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    /* pushing into a learned end stop */
    for (int k = 0; k < 1000; k++) {
        egrfw_jammon_step(&m, 1010u, 19.0f, 1.0f, 20.0f, 1u, 1u);
    }
    /* no limit (derated to nothing), not enabled, non-finite inputs */
    for (int k = 0; k < 1000; k++) {
        egrfw_jammon_step(&m, 300u, 19.0f, 10.0f, 0.0f, 0u, 1u);
        egrfw_jammon_step(&m, 300u, 19.0f, 10.0f, (float)NAN, 0u, 1u);
    }
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    assert_int_equal(m.result, EGRFW_TEST_NONE);
    /* moving at the limit passes; so does a stall that the valve leaves in time */
    push(&m, 300u, 19.0f, 10.0f, 50);
    push(&m, 303u, 19.0f, 10.0f, 1);
    assert_int_equal(m.result, EGRFW_TEST_PASS);
    assert_int_equal(m.timer, 0u);
    push(&m, 303u, 19.0f, 10.0f, 50);
    egrfw_jammon_step(&m, 303u, 19.0f, 10.0f, 20.0f, 0u, 0u);  /* disabled: starts over */
    assert_int_equal(m.timer, 0u);
    push(&m, 303u, 19.0f, 10.0f, 50);
    egrfw_jammon_step(&m, 303u, (float)NAN, 10.0f, 20.0f, 0u, 1u);
    assert_int_equal(m.timer, 0u);
    push(&m, 303u, 19.0f, 10.0f, 50);
    push(&m, 303u, -19.0f, -10.0f, 1);  /* the push reverses: a new stall */
    assert_int_equal(m.timer, 1u);
    assert_int_equal(m.dir, -1);
    push(&m, 303u, -19.0f, -10.0f, 60);
    push(&m, 299u, -19.0f, -10.0f, 1);  /* moved the other way too */
    assert_int_equal(m.timer, 0u);
}

static void test_jammon_interrupted_retry_and_no_back_off(void **state)
{
    egrfw_jammon_t m;
    egrfw_jammon_cfg_t c = cfg_default();
    (void)state;
    c.back_n = 0u;
    c.retries = 1u;
    assert_int_equal(egrfw_jammon_init(&m, &c), EGRFW_OK);
    push(&m, 300u, 19.0f, 10.0f, c.stall_n);
    assert_int_equal(m.phase, EGRFW_JAM_PUSH);  /* straight to the push */
    egrfw_jammon_step(&m, 300u, 19.0f, 10.0f, 20.0f, 0u, 0u);  /* a fault: the retry stops */
    assert_int_equal(m.phase, EGRFW_JAM_IDLE);
    ASSERT_NEAR(m.i_override_A, 0.0f, 0.0f);
    push(&m, 300u, 19.0f, 10.0f, c.stall_n + c.push_n);
    assert_int_equal(m.result, EGRFW_TEST_FAIL);
    /* the retry current follows a derated limit */
    egrfw_jammon_reset(&m);
    push(&m, 300u, 19.0f, 10.0f, c.stall_n);
    egrfw_jammon_step(&m, 300u, 9.0f, 10.0f, 10.0f, 0u, 1u);
    ASSERT_NEAR(m.i_override_A, 10.0f, 0.0f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_jammon_init_names_the_field),
        cmocka_unit_test(test_jammon_declares_after_bounded_retries),
        cmocka_unit_test(test_jammon_freed_by_the_retry),
        cmocka_unit_test(test_jammon_what_is_not_a_stall),
        cmocka_unit_test(test_jammon_interrupted_retry_and_no_back_off),
        cmocka_unit_test(test_jammon_stall_edges),
        cmocka_unit_test(test_jammon_an_interrupted_stall_starts_over),
        cmocka_unit_test(test_jammon_each_stall_gets_every_try),
        cmocka_unit_test(test_jammon_short_and_no_back_off),
        cmocka_unit_test(test_jammon_non_finite_input_stops_the_retry),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
