#include <math.h>
#include "test_util.h"
#include "egrfw/clean.h"

static egrfw_clean_cfg_t cfg_default(void)
{
    egrfw_clean_cfg_t c;
    c.low_pct = 0.0f;
    c.high_pct = 100.0f;
    c.dwell_n = 3u;
    c.strokes = 2u;
    return c;
}

static void test_clean_init_names_the_field(void **state)
{
    egrfw_clean_t m;
    egrfw_clean_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_clean_init(&m, &c), EGRFW_OK);
    c.low_pct = (float)NAN;
    assert_int_equal(egrfw_clean_init(&m, &c), EGRFW_BAD(egrfw_clean_cfg_t, low_pct));
    c = cfg_default();
    c.high_pct = 0.0f;
    assert_int_equal(egrfw_clean_init(&m, &c), EGRFW_BAD(egrfw_clean_cfg_t, high_pct));
    c = cfg_default();
    c.dwell_n = 0u;
    assert_int_equal(egrfw_clean_init(&m, &c), EGRFW_BAD(egrfw_clean_cfg_t, dwell_n));
    c = cfg_default();
    c.strokes = 0u;
    assert_int_equal(egrfw_clean_init(&m, &c), EGRFW_BAD(egrfw_clean_cfg_t, strokes));
    c.strokes = 1u;  /* the edges */
    c.dwell_n = 1u;
    assert_int_equal(egrfw_clean_init(&m, &c), EGRFW_OK);
}

/* every request after the end, or after a cancel mid-dwell, is a whole new routine */
static void test_clean_each_request_is_a_whole_routine(void **state)
{
    egrfw_clean_t m;
    const egrfw_clean_cfg_t c = cfg_default();
    const float want[12] = {100, 100, 100, 0, 0, 0, 100, 100, 100, 0, 0, 0};
    int k, n;
    (void)state;
    assert_int_equal(egrfw_clean_init(&m, &c), EGRFW_OK);
    for (int round = 0; round < 3; round++) {
        egrfw_clean_request(&m);
        for (k = 0; k < 12; k++) {
            assert_int_equal(egrfw_clean_step(&m), 1);
            ASSERT_NEAR(m.setpoint_pct, want[k], 0.0f);
        }
        assert_int_equal(egrfw_clean_step(&m), 0);
    }
    /* cancelled at each point of the routine, then requested again */
    for (n = 1; n < 12; n++) {
        egrfw_clean_request(&m);
        for (k = 0; k < n; k++) {
            (void)egrfw_clean_step(&m);
        }
        egrfw_clean_cancel(&m);
        egrfw_clean_request(&m);
        for (k = 0; k < 12; k++) {
            assert_int_equal(egrfw_clean_step(&m), 1);
            ASSERT_NEAR(m.setpoint_pct, want[k], 0.0f);
        }
        assert_int_equal(egrfw_clean_step(&m), 0);
    }
}

static void test_clean_full_strokes_then_ends(void **state)
{
    egrfw_clean_t m;
    const egrfw_clean_cfg_t c = cfg_default();
    const float want[12] = {100, 100, 100, 0, 0, 0, 100, 100, 100, 0, 0, 0};
    (void)state;
    assert_int_equal(egrfw_clean_init(&m, &c), EGRFW_OK);
    assert_int_equal(egrfw_clean_step(&m), 0);  /* idle until requested */
    egrfw_clean_request(&m);
    for (int k = 0; k < 12; k++) {
        assert_int_equal(egrfw_clean_step(&m), 1);
        ASSERT_NEAR(m.setpoint_pct, want[k], 0.0f);
        if (k == 4) {
            egrfw_clean_request(&m);  /* a request while running does not restart it */
        }
    }
    assert_int_equal(m.strokes_done, 2);
    assert_int_equal(egrfw_clean_step(&m), 0);
    /* cancelled by a fault reaction */
    egrfw_clean_request(&m);
    assert_int_equal(egrfw_clean_step(&m), 1);
    egrfw_clean_cancel(&m);
    assert_int_equal(egrfw_clean_step(&m), 0);
    egrfw_clean_reset(&m);
    assert_int_equal(m.active, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_clean_init_names_the_field),
        cmocka_unit_test(test_clean_full_strokes_then_ends),
        cmocka_unit_test(test_clean_each_request_is_a_whole_routine),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
