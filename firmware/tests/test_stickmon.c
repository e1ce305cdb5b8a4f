#include <math.h>
#include "test_util.h"
#include "egrfw/stickmon.h"
#include "egrfw/diag.h"

static egrfw_stickmon_cfg_t cfg_default(void)
{
    egrfw_diag_cfg_t d;
    egrfw_diag_cfg_default(&d);
    return d.stick;
}

#define BAD(field) EGRFW_BAD(egrfw_stickmon_cfg_t, field)

static void test_stickmon_init_names_the_field(void **state)
{
    egrfw_stickmon_t m;
    egrfw_stickmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    ASSERT_NEAR(m.learned.brk_A[0], c.brk_nom_A, 0.0f);
    ASSERT_NEAR(m.learned.brk_A[1], c.brk_nom_A, 0.0f);
#define CHECK(field, value, code)                            \
    do {                                                     \
        c = cfg_default();                                   \
        c.field = (value);                                   \
        assert_int_equal(egrfw_stickmon_init(&m, &c), (code)); \
    } while (0)
    CHECK(brk_nom_A, 0.0f, BAD(brk_nom_A));
    CHECK(brk_nom_A, 2000.0f, BAD(brk_nom_A));
    CHECK(warn_ratio, 1.0f, BAD(warn_ratio));
    CHECK(warn_ratio, 11.0f, BAD(warn_ratio));
    CHECK(heal_ratio, 1.5f, BAD(heal_ratio));
    CHECK(heal_ratio, -1.0f, BAD(heal_ratio));
    CHECK(learn, 0.0f, BAD(learn));
    CHECK(learn, 1.1f, BAD(learn));
    CHECK(brk_min_A, (float)NAN, BAD(brk_min_A));
    CHECK(still_n, 0u, BAD(still_n));
    CHECK(lag_n, EGRFW_STICK_HIST - 2u, BAD(lag_n));
    CHECK(lag_n, EGRFW_STICK_HIST - 3u, EGRFW_OK);
#undef CHECK
}

/* a breakaway: still at adc with the current ramping to brk above the spring, then a move */
static uint16_t breakaway(egrfw_stickmon_t *m, uint16_t adc, float spring, float brk, int dir)
{
    for (int k = 0; k < 40; k++) {
        const float i = spring + (float)dir * brk * (float)k / 39.0f;
        egrfw_stickmon_step(m, adc, i, spring, 1u);
    }
    /* the lagged sensor shows it 2 samples later, the current already falling (sliding friction) */
    egrfw_stickmon_step(m, adc, spring + (float)dir * 3.0f, spring, 1u);
    adc = (uint16_t)((int)adc + dir * 5);
    egrfw_stickmon_step(m, adc, spring + (float)dir * 1.0f, spring, 1u);
    return adc;
}

static void test_stickmon_learns_each_direction(void **state)
{
    egrfw_stickmon_t m;
    const egrfw_stickmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    (void)breakaway(&m, 400u, 4.0f, 12.0f, 1);  /* opening, at 12 A above a 4 A spring */
    ASSERT_NEAR(m.learned.brk_A[0], 10.7f + 0.3f * (12.0f - 10.7f), 1e-4f);
    ASSERT_NEAR(m.learned.brk_A[1], 10.7f, 0.0f);
    (void)breakaway(&m, 600u, 5.0f, 9.0f, -1);  /* closing: the spring helps, 9 A the other way */
    ASSERT_NEAR(m.learned.brk_A[1], 10.7f + 0.3f * (9.0f - 10.7f), 1e-4f);
    assert_int_equal(m.result, EGRFW_TEST_PASS);
    /* a short still spell is no breakaway */
    egrfw_stickmon_reset(&m);
    for (int k = 0; k < 10; k++) {
        egrfw_stickmon_step(&m, 300u, 15.0f, 0.0f, 1u);
    }
    egrfw_stickmon_step(&m, 301u, 15.0f, 0.0f, 1u);
    ASSERT_NEAR(m.learned.brk_A[0], 10.7f + 0.3f * (12.0f - 10.7f), 1e-4f);
    /* nor one below brk_min (a push that was not stuck), nor one without a spring calibration */
    (void)breakaway(&m, 300u, 1.0f, 1.0f, 1);
    ASSERT_NEAR(m.learned.brk_A[0], 10.7f + 0.3f * (12.0f - 10.7f), 1e-4f);
    for (int k = 0; k < 40; k++) {
        egrfw_stickmon_step(&m, 310u, 15.0f, (float)NAN, 1u);
    }
    egrfw_stickmon_step(&m, 320u, 15.0f, (float)NAN, 1u);
    ASSERT_NEAR(m.learned.brk_A[0], 10.7f + 0.3f * (12.0f - 10.7f), 1e-4f);
    /* nor a controller's current step (to -20 A, closing): the valve gave way at once, the
     * lagged counts show it only at the step's current */
    for (int k = 0; k < 40; k++) {
        egrfw_stickmon_step(&m, 500u, 6.0f, 6.0f, 1u);
    }
    egrfw_stickmon_step(&m, 500u, -20.0f, 6.0f, 1u);
    egrfw_stickmon_step(&m, 500u, -20.0f, 6.0f, 1u);
    egrfw_stickmon_step(&m, 495u, -20.0f, 6.0f, 1u);
    ASSERT_NEAR(m.learned.brk_A[1], 10.7f + 0.3f * (9.0f - 10.7f), 1e-4f);  /* unchanged */
}

static void test_stickmon_warns_before_the_valve_fails(void **state)
{
    egrfw_stickmon_t m;
    const egrfw_stickmon_cfg_t c = cfg_default();
    uint16_t adc = 300u;
    int moves = 0;
    (void)state;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    /* soot: the breakaway rises to 17 A (still movable at 20 A) */
    while (m.result != EGRFW_TEST_FAIL && moves < 20) {
        adc = breakaway(&m, adc, 2.0f, 17.0f, 1);
        moves++;
    }
    assert_int_equal(m.result, EGRFW_TEST_FAIL);
    assert_true(moves >= 3 && moves <= 6);
    assert_true(m.learned.brk_A[0] > 1.5f * 10.7f);
    /* cleaned: the breakaway falls back, the warning heals below 1.3 x nominal */
    for (moves = 0; moves < 20 && m.result == EGRFW_TEST_FAIL; moves++) {
        adc = breakaway(&m, adc, 2.0f, 10.0f, 1);
    }
    assert_int_equal(m.result, EGRFW_TEST_PASS);
    assert_true(m.learned.brk_A[0] < 1.3f * 10.7f);
    /* disabled: no verdict, no learning */
    egrfw_stickmon_reset(&m);
    for (int k = 0; k < 40; k++) {
        egrfw_stickmon_step(&m, 300u, 25.0f, 0.0f, 0u);
    }
    egrfw_stickmon_step(&m, 310u, 25.0f, 0.0f, 0u);
    assert_int_equal(m.result, EGRFW_TEST_NONE);
    egrfw_stickmon_step(&m, 310u, (float)NAN, 0.0f, 1u);
    assert_int_equal(m.result, EGRFW_TEST_NONE);
}

/* the controller's adaptation at its drift bound fails the monitor while its own estimate is
 * nominal; judged only while enabled; gone, it heals below heal_ratio; a reset forgets it */
static void test_stickmon_fails_on_the_adaptation_drift(void **state)
{
    egrfw_stickmon_t m;
    egrfw_stickmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    egrfw_stickmon_step(&m, 100u, 0.0f, 0.0f, 1u);
    assert_int_equal(m.result, EGRFW_TEST_PASS);
    egrfw_stickmon_drift(&m, 1u);
    egrfw_stickmon_step(&m, 100u, 0.0f, 0.0f, 0u);
    assert_int_equal(m.result, EGRFW_TEST_PASS);  /* not enabled: not judged */
    egrfw_stickmon_step(&m, 100u, 0.0f, 0.0f, 1u);
    assert_int_equal(m.result, EGRFW_TEST_FAIL);
    egrfw_stickmon_drift(&m, 0u);
    egrfw_stickmon_step(&m, 100u, 0.0f, 0.0f, 1u);
    assert_int_equal(m.result, EGRFW_TEST_PASS);
    egrfw_stickmon_drift(&m, 1u);
    egrfw_stickmon_reset(&m);
    assert_int_equal(m.drift, 0u);
}

static void test_stickmon_save_restore(void **state)
{
    egrfw_stickmon_t m;
    const egrfw_stickmon_cfg_t c = cfg_default();
    egrfw_stickmon_nvm_t nvm, bad;
    (void)state;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    (void)breakaway(&m, 400u, 4.0f, 14.0f, 1);
    egrfw_stickmon_save(&m, &nvm);
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    assert_int_equal(egrfw_stickmon_restore(&m, &nvm), EGRFW_OK);
    ASSERT_NEAR(m.learned.brk_A[0], nvm.brk_A[0], 0.0f);
    egrfw_stickmon_reset(&m);  /* a reset keeps what was learned */
    ASSERT_NEAR(m.learned.brk_A[0], nvm.brk_A[0], 0.0f);
    bad = nvm;
    bad.brk_A[1] = (float)NAN;
    assert_int_equal(egrfw_stickmon_restore(&m, &bad),
                     (int32_t)(1 + offsetof(egrfw_stickmon_nvm_t, brk_A) + sizeof(float)));
    bad = nvm;
    bad.brk_A[0] = -1.0f;
    assert_int_equal(egrfw_stickmon_restore(&m, &bad), (int32_t)(1 + offsetof(egrfw_stickmon_nvm_t, brk_A)));
    bad.brk_A[0] = 10.0f * c.brk_nom_A + 1.0f;
    assert_int_equal(egrfw_stickmon_restore(&m, &bad), (int32_t)(1 + offsetof(egrfw_stickmon_nvm_t, brk_A)));
    ASSERT_NEAR(m.learned.brk_A[1], nvm.brk_A[1], 0.0f);  /* unchanged */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_stickmon_init_names_the_field),
        cmocka_unit_test(test_stickmon_learns_each_direction),
        cmocka_unit_test(test_stickmon_warns_before_the_valve_fails),
        cmocka_unit_test(test_stickmon_fails_on_the_adaptation_drift),
        cmocka_unit_test(test_stickmon_save_restore),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
