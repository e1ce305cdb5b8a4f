#include "test_util.h"
#include "egrfw/debounce.h"

static egrfw_debounce_cfg_t deb(int16_t inc, int16_t dec, int16_t fail_at, int16_t pass_at)
{
    egrfw_debounce_cfg_t c;
    c.inc = inc;
    c.dec = dec;
    c.fail_at = fail_at;
    c.pass_at = pass_at;
    return c;
}

static void test_debounce_init_names_the_field(void **state)
{
    egrfw_debounce_t d;
    egrfw_debounce_cfg_t c = deb(1, 1, 3, -2);
    (void)state;
    assert_int_equal(egrfw_debounce_init(&d, &c), EGRFW_OK);
    c.inc = 0;
    assert_int_equal(egrfw_debounce_init(&d, &c), EGRFW_BAD(egrfw_debounce_cfg_t, inc));
    c = deb(1, 0, 3, -2);
    assert_int_equal(egrfw_debounce_init(&d, &c), EGRFW_BAD(egrfw_debounce_cfg_t, dec));
    c = deb(1, 1, 0, -2);
    assert_int_equal(egrfw_debounce_init(&d, &c), EGRFW_BAD(egrfw_debounce_cfg_t, fail_at));
    c = deb(1, 1, 3, 1);
    assert_int_equal(egrfw_debounce_init(&d, &c), EGRFW_BAD(egrfw_debounce_cfg_t, pass_at));
    c = deb(1, 1, 1, 0);  /* the edges of the ranges are accepted */
    assert_int_equal(egrfw_debounce_init(&d, &c), EGRFW_OK);
}

static void test_debounce_counts_up_and_down(void **state)
{
    egrfw_debounce_t d;
    const egrfw_debounce_cfg_t c = deb(2, 1, 5, -3);
    (void)state;
    assert_int_equal(egrfw_debounce_init(&d, &c), EGRFW_OK);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_FAIL), EGRFW_TEST_NONE);  /* 2 */
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_FAIL), EGRFW_TEST_NONE);  /* 4 */
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_NONE), EGRFW_TEST_NONE);  /* not run: 4 */
    assert_int_equal(d.count, 4);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_FAIL), EGRFW_TEST_FAIL);  /* 6 -> 5 */
    assert_int_equal(d.count, 5);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_FAIL), EGRFW_TEST_FAIL);  /* stays at fail_at */
    assert_int_equal(d.count, 5);
    /* healing takes the way down to pass_at: 8 passes, failed until then */
    for (int k = 0; k < 7; k++) {
        assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_PASS), EGRFW_TEST_FAIL);
    }
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_PASS), EGRFW_TEST_PASS);
    assert_int_equal(d.count, -3);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_PASS), EGRFW_TEST_PASS);
    assert_int_equal(d.count, -3);
    /* a fail sample in between does not change the qualification; the counter jumps up
     * to 0 first, so fail_at / inc failures in a row qualify however long it passed */
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_FAIL), EGRFW_TEST_PASS);
    assert_int_equal(d.count, 2);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_PASS), EGRFW_TEST_PASS);
    assert_int_equal(d.count, 1);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_FAIL), EGRFW_TEST_PASS);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_FAIL), EGRFW_TEST_FAIL);
    egrfw_debounce_restart(&d);  /* the counter only */
    assert_int_equal(d.count, 0);
    assert_int_equal(d.result, EGRFW_TEST_FAIL);
    egrfw_debounce_reset(&d);
    assert_int_equal(d.count, 0);
    assert_int_equal(d.result, EGRFW_TEST_NONE);
}

static void test_debounce_chatter_never_qualifies(void **state)
{
    egrfw_debounce_t d;
    const egrfw_debounce_cfg_t c = deb(1, 1, 3, -3);
    (void)state;
    assert_int_equal(egrfw_debounce_init(&d, &c), EGRFW_OK);
    for (int k = 0; k < 100; k++) {
        (void)egrfw_debounce_step(&d, (k & 1) ? EGRFW_TEST_PASS : EGRFW_TEST_FAIL);
    }
    /* what the time window is for: alternating samples cancel in a counter */
    assert_int_equal(d.result, EGRFW_TEST_NONE);
}

static void test_debounce_large_steps_do_not_overflow(void **state)
{
    egrfw_debounce_t d;
    const egrfw_debounce_cfg_t c = deb(32767, 32767, 32767, -32767);
    (void)state;
    assert_int_equal(egrfw_debounce_init(&d, &c), EGRFW_OK);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_FAIL), EGRFW_TEST_FAIL);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_FAIL), EGRFW_TEST_FAIL);
    assert_int_equal(d.count, 32767);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_PASS), EGRFW_TEST_FAIL);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_PASS), EGRFW_TEST_PASS);
    assert_int_equal(d.count, -32767);
}

static void test_debounce_stays_within_pass_at_and_fail_at(void **state)
{
    egrfw_debounce_t d;
    const egrfw_debounce_cfg_t c = deb(2, 2, 5, -3);
    (void)state;
    assert_int_equal(egrfw_debounce_init(&d, &c), EGRFW_OK);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_PASS), EGRFW_TEST_NONE);  /* -2 */
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_PASS), EGRFW_TEST_PASS);  /* -4 -> -3 */
    assert_int_equal(d.count, -3);
    assert_int_equal(egrfw_debounce_step_n(&d, EGRFW_TEST_PASS, 200u), EGRFW_TEST_PASS);
    assert_int_equal(d.count, -3);
    assert_int_equal(egrfw_debounce_step_n(&d, EGRFW_TEST_FAIL, 200u), EGRFW_TEST_FAIL);
    assert_int_equal(d.count, 5);
}

static void test_debounce_pass_at_zero_heals_on_the_first_pass(void **state)
{
    /* pass_at 0 is in range: the counter starts there, so one passed sample qualifies */
    egrfw_debounce_t d;
    const egrfw_debounce_cfg_t c = deb(1, 1, 2, 0);
    (void)state;
    assert_int_equal(egrfw_debounce_init(&d, &c), EGRFW_OK);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_PASS), EGRFW_TEST_PASS);
    assert_int_equal(d.result, EGRFW_TEST_PASS);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_FAIL), EGRFW_TEST_PASS);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_FAIL), EGRFW_TEST_FAIL);
    egrfw_debounce_restart(&d);  /* counter at 0 = pass_at, result still failed */
    assert_int_equal(d.result, EGRFW_TEST_FAIL);
    assert_int_equal(egrfw_debounce_step(&d, EGRFW_TEST_PASS), EGRFW_TEST_PASS);
    assert_int_equal(d.result, EGRFW_TEST_PASS);
}

static egrfw_window_cfg_t win(uint16_t n, uint16_t fail_n, uint16_t pass_n)
{
    egrfw_window_cfg_t c;
    c.window_n = n;
    c.fail_n = fail_n;
    c.pass_n = pass_n;
    return c;
}

static void test_window_init_names_the_field(void **state)
{
    egrfw_window_t w;
    egrfw_window_cfg_t c = win(10u, 3u, 1u);
    (void)state;
    assert_int_equal(egrfw_window_init(&w, &c), EGRFW_OK);
    c.window_n = 0u;
    assert_int_equal(egrfw_window_init(&w, &c), EGRFW_BAD(egrfw_window_cfg_t, window_n));
    c = win(10u, 0u, 0u);
    assert_int_equal(egrfw_window_init(&w, &c), EGRFW_BAD(egrfw_window_cfg_t, fail_n));
    c = win(10u, 11u, 1u);
    assert_int_equal(egrfw_window_init(&w, &c), EGRFW_BAD(egrfw_window_cfg_t, fail_n));
    c = win(10u, 3u, 3u);
    assert_int_equal(egrfw_window_init(&w, &c), EGRFW_BAD(egrfw_window_cfg_t, pass_n));
    c = win(10u, 10u, 9u);
    assert_int_equal(egrfw_window_init(&w, &c), EGRFW_OK);
    c = win(1u, 1u, 0u);  /* the smallest window */
    assert_int_equal(egrfw_window_init(&w, &c), EGRFW_OK);
}

static void test_window_reset_is_a_fresh_start(void **state)
{
    egrfw_window_t w, fresh;
    const egrfw_window_cfg_t c = win(10u, 8u, 1u);
    int k;
    (void)state;
    assert_int_equal(egrfw_window_init(&w, &c), EGRFW_OK);
    assert_int_equal(egrfw_window_init(&fresh, &c), EGRFW_OK);
    for (k = 0; k < 15; k++) {  /* a block and a half, so the previous block holds failures */
        (void)egrfw_window_step(&w, EGRFW_TEST_FAIL);
    }
    egrfw_window_reset(&w);
    for (k = 0; k < 25; k++) {
        const uint8_t s = (k % 4 == 3) ? EGRFW_TEST_PASS : EGRFW_TEST_FAIL;
        assert_int_equal(egrfw_window_step(&w, s), egrfw_window_step(&fresh, s));
        assert_int_equal(egrfw_window_count(&w), egrfw_window_count(&fresh));
    }
}

static void test_window_counts_time_not_edges(void **state)
{
    egrfw_window_t w;
    const egrfw_window_cfg_t c = win(20u, 6u, 1u);
    int k;
    (void)state;
    assert_int_equal(egrfw_window_init(&w, &c), EGRFW_OK);
    /* chatter that a counter cancels: one failed sample in three qualifies here */
    for (k = 0; k < 18; k++) {
        (void)egrfw_window_step(&w, (k % 3 == 0) ? EGRFW_TEST_FAIL : EGRFW_TEST_PASS);
    }
    assert_int_equal(w.result, EGRFW_TEST_FAIL);
    assert_int_equal(egrfw_window_count(&w), 6u * 20u);
}

static void test_window_slides_and_heals(void **state)
{
    egrfw_window_t w;
    const egrfw_window_cfg_t c = win(10u, 4u, 1u);
    int k;
    (void)state;
    assert_int_equal(egrfw_window_init(&w, &c), EGRFW_OK);
    assert_int_equal(egrfw_window_step(&w, EGRFW_TEST_PASS), EGRFW_TEST_PASS);
    for (k = 0; k < 3; k++) {
        assert_int_equal(egrfw_window_step(&w, EGRFW_TEST_FAIL), EGRFW_TEST_PASS);
    }
    assert_int_equal(egrfw_window_step(&w, EGRFW_TEST_FAIL), EGRFW_TEST_FAIL);  /* 4 in the window */
    /* the rest of the block passes: still 4 */
    for (k = 0; k < 5; k++) {
        assert_int_equal(egrfw_window_step(&w, EGRFW_TEST_PASS), EGRFW_TEST_FAIL);
    }
    /* a new block: the previous one counts pro rata as it slides out */
    assert_int_equal(egrfw_window_step(&w, EGRFW_TEST_PASS), EGRFW_TEST_FAIL);
    assert_int_equal(egrfw_window_count(&w), 4u * 9u);  /* 3.6 samples */
    for (k = 0; k < 6; k++) {
        (void)egrfw_window_step(&w, EGRFW_TEST_PASS);
    }
    assert_int_equal(egrfw_window_count(&w), 4u * 3u);  /* 1.2 */
    assert_int_equal(w.result, EGRFW_TEST_FAIL);
    assert_int_equal(egrfw_window_step(&w, EGRFW_TEST_PASS), EGRFW_TEST_PASS);  /* 0.8 <= 1 */
    /* a NONE sample is time but no verdict */
    assert_int_equal(egrfw_window_step(&w, EGRFW_TEST_NONE), EGRFW_TEST_PASS);
    egrfw_window_reset(&w);
    assert_int_equal(w.result, EGRFW_TEST_NONE);
    assert_int_equal(egrfw_window_count(&w), 0u);
    assert_int_equal(egrfw_window_step(&w, EGRFW_TEST_NONE), EGRFW_TEST_NONE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_debounce_init_names_the_field),
        cmocka_unit_test(test_debounce_counts_up_and_down),
        cmocka_unit_test(test_debounce_chatter_never_qualifies),
        cmocka_unit_test(test_debounce_large_steps_do_not_overflow),
        cmocka_unit_test(test_debounce_stays_within_pass_at_and_fail_at),
        cmocka_unit_test(test_debounce_pass_at_zero_heals_on_the_first_pass),
        cmocka_unit_test(test_window_init_names_the_field),
        cmocka_unit_test(test_window_reset_is_a_fresh_start),
        cmocka_unit_test(test_window_counts_time_not_edges),
        cmocka_unit_test(test_window_slides_and_heals),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
