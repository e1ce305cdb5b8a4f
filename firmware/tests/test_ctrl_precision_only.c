/* ctrl.c as the product image builds it (firmware/target/flags.sh TARGET_PRODUCT_DEFS and
 * EGRFW_ETB_PID 0): precision, current and off only; the cascade (conventional) and the
 * proposed controller not compiled in. init refuses their modes as cfg.mode naming the mode
 * field, set_mode refuses them, their calibration parts are neither checked nor read (the
 * calibration's layout is the full image's). ctrl.c is compiled into this test (the
 * library's object, with every mode, is not linked: this file defines every egrfw_ctrl_* it
 * uses); the library's egrfw_ctrl_defaults is the full build's (mode proposed). */
#define EGRFW_ETB_PID 0
#define EGRFW_CASCADE 0
#define EGRFW_PROPOSED 0
#include "ctrl.c"
#include "test_util.h"
#include <string.h>

static egrfw_ctrl_cfg_t cfg;

/* the defaults, precision mode, the parts of the blocks not built zeroed (not checked) */
static void precision_cfg(void)
{
    egrfw_ctrl_cfg_default(&cfg);
    cfg.mode = EGRFW_MODE_PRECISION;
    memset(&cfg.etb, 0, sizeof cfg.etb);
    memset(&cfg.cascade, 0, sizeof cfg.cascade);
    memset(&cfg.proposed, 0, sizeof cfg.proposed);
    /* no motor (the current reads 0 for any duty): the supervisor's circuit tests off */
    cfg.diag.elec.open_deb.fail_at = 32767;
    cfg.diag.elec.open_sat_deb.fail_at = 32767;
    cfg.diag.elec.sensor_deb.fail_at = 32767;
    cfg.diag.elec.frozen_V = 1.0e30f;
}

static void test_the_modes_not_built_are_refused(void **state)
{
    egrfw_ctrl_t c;
    static const uint8_t not_built[] = {EGRFW_MODE_CONVENTIONAL, EGRFW_MODE_PROPOSED, EGRFW_MODE_ETB_PID,
                                        EGRFW_MODE_COUNT};
    size_t k;
    (void)state;
    assert_int_equal(EGRFW_MODE_DEFAULT, EGRFW_MODE_PRECISION);
    for (k = 0; k < sizeof not_built; k++) {
        precision_cfg();
        cfg.mode = not_built[k];
        assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_BAD(egrfw_ctrl_cfg_t, mode));
    }
    precision_cfg();
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
    for (k = 0; k < sizeof not_built; k++) {
        assert_int_equal(egrfw_ctrl_set_mode(&c, not_built[k]), EGRFW_ERR_MODE);
        assert_int_equal(c.mode, EGRFW_MODE_PRECISION);
    }
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_CURRENT), EGRFW_OK);
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_OFF), EGRFW_OK);
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_PRECISION), EGRFW_OK);
}

static void test_precision_runs_without_the_others(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u);
    egrfw_outputs_t out;
    int k;
    (void)state;
    memset(&c, 0x5a, sizeof c);  /* not zeroed storage */
    precision_cfg();
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
    egrfw_ctrl_set_setpoint(&c, 60.0f);
    for (k = 0; k < 100; k++) {
        egrfw_ctrl_step(&c, &in, &out);
    }
    assert_int_equal(out.enable, 1u);
    assert_true(egrfw_ctrl_telemetry(&c)->current_ref_A > 0.0f);
    ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->ki_eff, 0.0f, 0.0f);  /* the proposed block's, not built */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_the_modes_not_built_are_refused),
        cmocka_unit_test(test_precision_runs_without_the_others),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
