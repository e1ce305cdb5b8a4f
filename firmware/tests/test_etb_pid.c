#include "test_util.h"
#include "egrfw/etb_pid.h"

#define BAD(field) EGRFW_BAD(egrfw_etb_pid_cfg_t, field)
#define BAD_AT(field, k) ((int32_t)(BAD(field) + (int32_t)((k) * sizeof(float))))

/* a pure P controller at 12 V with a zero bias, called once per PID period */
static egrfw_etb_pid_cfg_t cfg_p_only(void)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_cfg_default(&c);
    c.ki_pct_per_pct_s = 0.0f;
    c.kd_pct_s_per_pct = 0.0f;
    c.divider = 1u;
    return c;
}

static void test_defaults_are_rusefis(void **state)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);
    ASSERT_NEAR(c.kp_pct_per_pct, 1.0f, 0.0f);
    ASSERT_NEAR(c.ki_pct_per_pct_s, 10.0f, 0.0f);
    ASSERT_NEAR(c.kd_pct_s_per_pct, 0.05f, 0.0f);
    ASSERT_NEAR(c.offset_pct, 0.0f, 0.0f);
    ASSERT_NEAR(c.out_min_pct, -100.0f, 0.0f);
    ASSERT_NEAR(c.out_max_pct, 100.0f, 0.0f);
    ASSERT_NEAR(c.iterm_min_pct, -30.0f, 0.0f);
    ASSERT_NEAR(c.iterm_max_pct, 30.0f, 0.0f);
    ASSERT_NEAR(c.duty_max, 0.9f, 0.0f);
    ASSERT_NEAR(c.ts_s, 2.0e-3f, 0.0f);   /* 500 Hz */
    assert_int_equal(c.divider, 4);       /* from the 2 kHz position task */
    assert_int_equal(c.vbat_comp, 1);
    ASSERT_NEAR(c.vbat_ref_V, 12.0f, 0.0f);
    ASSERT_NEAR(c.vbat_min_V, 6.0f, 0.0f);
    ASSERT_NEAR(c.vbat_max_V, 20.0f, 0.0f);
    assert_int_equal(c.autotune, 0);
    ASSERT_NEAR(c.tune_target_pct, 50.0f, 0.0f);
    ASSERT_NEAR(c.tune_amp_pct, 20.0f, 0.0f);
    ASSERT_NEAR(c.tune_alpha, 0.05f, 0.0f);
    ASSERT_NEAR(c.tune_kp_per_ku, 0.35f, 0.0f);
    ASSERT_NEAR(c.tune_ki_per_ku_hz, 0.25f, 0.0f);
    ASSERT_NEAR(c.tune_kd_per_ku_s, 0.08f, 0.0f);
    ASSERT_NEAR(c.bias_x_pct[0], 0.0f, 0.0f);
    ASSERT_NEAR(c.bias_x_pct[EGRFW_ETB_BIAS_N - 1], 100.0f, 1e-5f);
    ASSERT_NEAR(egrfw_etb_pid_bias(&c, 37.0f), 0.0f, 0.0f);
    /* the clamp for the default valve: 20 A, 0.1 ohm, 0.1 mH, 20 kHz, half the dead-beat step */
    ASSERT_NEAR(c.i_max_A, 20.0f, 0.0f);
    ASSERT_NEAR(c.R_ohm, 0.1f, 0.0f);
    ASSERT_NEAR(c.L_H, 1.0e-4f, 0.0f);
    ASSERT_NEAR(c.clamp_ts_s, 50.0e-6f, 0.0f);
    ASSERT_NEAR(c.clamp_gain, 0.5f, 0.0f);
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    assert_ptr_equal(p.cfg, &c);  /* by reference */
}

/* one rejected value per field, and the offset init names */
typedef struct {
    void (*set)(egrfw_etb_pid_cfg_t *c);
    int32_t expect;
} bad_case_t;

static void b_ts0(egrfw_etb_pid_cfg_t *c) { c->ts_s = 0.0f; }
static void b_ts_big(egrfw_etb_pid_cfg_t *c) { c->ts_s = 1.001f; }
static void b_div(egrfw_etb_pid_cfg_t *c) { c->divider = 0u; }
static void b_kp(egrfw_etb_pid_cfg_t *c) { c->kp_pct_per_pct = -0.001f; }
static void b_kp_big(egrfw_etb_pid_cfg_t *c) { c->kp_pct_per_pct = 1.01e4f; }
static void b_ki(egrfw_etb_pid_cfg_t *c) { c->ki_pct_per_pct_s = -1.0f; }
static void b_ki_big(egrfw_etb_pid_cfg_t *c) { c->ki_pct_per_pct_s = 1.01e6f; }
static void b_kd_nan(egrfw_etb_pid_cfg_t *c) { c->kd_pct_s_per_pct = 0.0f / 0.0f; }
static void b_off(egrfw_etb_pid_cfg_t *c) { c->offset_pct = 1001.0f; }
static void b_omin(egrfw_etb_pid_cfg_t *c) { c->out_min_pct = -1001.0f; }
static void b_omax_eq(egrfw_etb_pid_cfg_t *c) { c->out_max_pct = c->out_min_pct; }
static void b_omax_big(egrfw_etb_pid_cfg_t *c) { c->out_max_pct = 1001.0f; }
static void b_imin(egrfw_etb_pid_cfg_t *c) { c->iterm_min_pct = 1.0f / 0.0f; }
static void b_imax_eq(egrfw_etb_pid_cfg_t *c) { c->iterm_max_pct = c->iterm_min_pct; }
static void b_imax_big(egrfw_etb_pid_cfg_t *c) { c->iterm_max_pct = 1001.0f; }
static void b_duty0(egrfw_etb_pid_cfg_t *c) { c->duty_max = 0.0f; }
static void b_duty_big(egrfw_etb_pid_cfg_t *c) { c->duty_max = 1.001f; }
static void b_comp(egrfw_etb_pid_cfg_t *c) { c->vbat_comp = 2u; }
static void b_vref0(egrfw_etb_pid_cfg_t *c) { c->vbat_ref_V = 0.0f; }
static void b_vref_big(egrfw_etb_pid_cfg_t *c) { c->vbat_ref_V = 100.1f; }
static void b_vmin0(egrfw_etb_pid_cfg_t *c) { c->vbat_min_V = 0.0f; }
static void b_vmin_big(egrfw_etb_pid_cfg_t *c) { c->vbat_min_V = 100.1f; }
static void b_vmax_eq(egrfw_etb_pid_cfg_t *c) { c->vbat_max_V = c->vbat_min_V; }
static void b_vmax_big(egrfw_etb_pid_cfg_t *c) { c->vbat_max_V = 100.1f; }
static void b_bx3(egrfw_etb_pid_cfg_t *c) { c->bias_x_pct[3] = c->bias_x_pct[2]; }
static void b_bx0(egrfw_etb_pid_cfg_t *c) { c->bias_x_pct[0] = -1001.0f; }
static void b_bx1(egrfw_etb_pid_cfg_t *c) { c->bias_x_pct[1] = c->bias_x_pct[0]; }
static void b_by5(egrfw_etb_pid_cfg_t *c) { c->bias_duty_pct[5] = 0.0f / 0.0f; }
static void b_at(egrfw_etb_pid_cfg_t *c) { c->autotune = 2u; }
static void b_tt(egrfw_etb_pid_cfg_t *c) { c->tune_target_pct = 100.01f; }
static void b_ta0(egrfw_etb_pid_cfg_t *c) { c->tune_amp_pct = 0.0f; }
static void b_ta_big(egrfw_etb_pid_cfg_t *c) { c->tune_amp_pct = 100.01f; }
static void b_alpha0(egrfw_etb_pid_cfg_t *c) { c->tune_alpha = 0.0f; }
static void b_alpha_big(egrfw_etb_pid_cfg_t *c) { c->tune_alpha = 1.001f; }
static void b_rp(egrfw_etb_pid_cfg_t *c) { c->tune_kp_per_ku = -0.01f; }
static void b_ri(egrfw_etb_pid_cfg_t *c) { c->tune_ki_per_ku_hz = 10.01f; }
static void b_rd(egrfw_etb_pid_cfg_t *c) { c->tune_kd_per_ku_s = -0.01f; }
static void b_imax0(egrfw_etb_pid_cfg_t *c) { c->i_max_A = 0.0f; }
static void b_imax_huge(egrfw_etb_pid_cfg_t *c) { c->i_max_A = 1.01e4f; }
static void b_r0(egrfw_etb_pid_cfg_t *c) { c->R_ohm = 0.0f; }
static void b_r_big(egrfw_etb_pid_cfg_t *c) { c->R_ohm = 1001.0f; }
static void b_l_nan(egrfw_etb_pid_cfg_t *c) { c->L_H = 0.0f / 0.0f; }
static void b_l_big(egrfw_etb_pid_cfg_t *c) { c->L_H = 1001.0f; }
static void b_cts0(egrfw_etb_pid_cfg_t *c) { c->clamp_ts_s = 0.0f; }
static void b_cts_slow(egrfw_etb_pid_cfg_t *c) { c->clamp_ts_s = 2.1e-3f; }  /* slower than the PID */
static void b_cg0(egrfw_etb_pid_cfg_t *c) { c->clamp_gain = 0.0f; }
static void b_cg_big(egrfw_etb_pid_cfg_t *c) { c->clamp_gain = 1.001f; }

static void test_init_names_the_rejected_field(void **state)
{
    const bad_case_t cases[] = {
        {b_ts0, BAD(ts_s)},
        {b_ts_big, BAD(ts_s)},
        {b_div, BAD(divider)},
        {b_kp, BAD(kp_pct_per_pct)},
        {b_kp_big, BAD(kp_pct_per_pct)},
        {b_ki, BAD(ki_pct_per_pct_s)},
        {b_ki_big, BAD(ki_pct_per_pct_s)},
        {b_kd_nan, BAD(kd_pct_s_per_pct)},
        {b_off, BAD(offset_pct)},
        {b_omin, BAD(out_min_pct)},
        {b_omax_eq, BAD(out_max_pct)},
        {b_omax_big, BAD(out_max_pct)},
        {b_imin, BAD(iterm_min_pct)},
        {b_imax_eq, BAD(iterm_max_pct)},
        {b_imax_big, BAD(iterm_max_pct)},
        {b_duty0, BAD(duty_max)},
        {b_duty_big, BAD(duty_max)},
        {b_comp, BAD(vbat_comp)},
        {b_vref0, BAD(vbat_ref_V)},
        {b_vref_big, BAD(vbat_ref_V)},
        {b_vmin0, BAD(vbat_min_V)},
        {b_vmin_big, BAD(vbat_min_V)},
        {b_vmax_eq, BAD(vbat_max_V)},
        {b_vmax_big, BAD(vbat_max_V)},
        {b_bx3, BAD_AT(bias_x_pct, 3)},
        {b_bx0, BAD_AT(bias_x_pct, 0)},
        {b_bx1, BAD_AT(bias_x_pct, 1)},
        {b_by5, BAD_AT(bias_duty_pct, 5)},
        {b_at, BAD(autotune)},
        {b_tt, BAD(tune_target_pct)},
        {b_ta0, BAD(tune_amp_pct)},
        {b_ta_big, BAD(tune_amp_pct)},
        {b_alpha0, BAD(tune_alpha)},
        {b_alpha_big, BAD(tune_alpha)},
        {b_rp, BAD(tune_kp_per_ku)},
        {b_ri, BAD(tune_ki_per_ku_hz)},
        {b_rd, BAD(tune_kd_per_ku_s)},
        {b_imax0, BAD(i_max_A)},
        {b_imax_huge, BAD(i_max_A)},
        {b_r0, BAD(R_ohm)},
        {b_r_big, BAD(R_ohm)},
        {b_l_nan, BAD(L_H)},
        {b_l_big, BAD(L_H)},
        {b_cts0, BAD(clamp_ts_s)},
        {b_cts_slow, BAD(clamp_ts_s)},
        {b_cg0, BAD(clamp_gain)},
        {b_cg_big, BAD(clamp_gain)},
    };
    size_t k;
    (void)state;
    for (k = 0; k < sizeof(cases) / sizeof(cases[0]); k++) {
        egrfw_etb_pid_cfg_t c;
        egrfw_etb_pid_t p;
        egrfw_etb_pid_cfg_default(&c);
        cases[k].set(&c);
        if (egrfw_etb_pid_init(&p, &c) != cases[k].expect) {
            print_error("case %u: init returned %d, expected %d\n", (unsigned)k,
                        (int)egrfw_etb_pid_init(&p, &c), (int)cases[k].expect);
            fail();
        }
    }
}

/* the edges of the ranges init accepts */
static void test_init_accepts_the_range_edges(void **state)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);
    c.ts_s = 1.0f;
    c.kp_pct_per_pct = 1.0e4f;
    c.kd_pct_s_per_pct = 0.0f;
    c.ki_pct_per_pct_s = 1.0e6f;
    c.offset_pct = -1000.0f;
    c.out_min_pct = -1000.0f;
    c.out_max_pct = 1000.0f;
    c.duty_max = 1.0f;
    c.vbat_comp = 0u;
    c.vbat_ref_V = 100.0f;
    c.vbat_min_V = 0.001f;
    c.vbat_max_V = 100.0f;
    c.autotune = 1u;
    c.tune_target_pct = 100.0f;
    c.tune_amp_pct = 100.0f;
    c.tune_alpha = 1.0f;
    c.tune_kp_per_ku = 10.0f;
    c.tune_ki_per_ku_hz = 0.0f;
    c.tune_kd_per_ku_s = 10.0f;
    c.bias_x_pct[0] = -1000.0f;
    c.bias_duty_pct[7] = 1000.0f;
    c.i_max_A = 1.0e4f;
    c.R_ohm = 1000.0f;
    c.L_H = 1000.0f;
    c.clamp_ts_s = c.ts_s;
    c.clamp_gain = 1.0f;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    /* the lower edges of the relay's target and rules */
    c.tune_target_pct = 0.0f;
    c.tune_kp_per_ku = 0.0f;
    c.tune_kd_per_ku_s = 0.0f;
    c.tune_ki_per_ku_hz = 10.0f;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
}

static void test_proportional_at_the_reference_supply(void **state)
{
    egrfw_etb_pid_cfg_t c = cfg_p_only();
    egrfw_etb_pid_t p;
    (void)state;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    /* 1 %-duty per % of error: 20 % error -> duty 0.2 */
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 50.0f, 30.0f, 12.0f), 0.2f, 1e-6f);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 30.0f, 50.0f, 12.0f), -0.2f, 1e-6f);
    assert_int_equal(p.fault, 0);
}

static void test_integrator_and_its_clamp(void **state)
{
    egrfw_etb_pid_cfg_t c = cfg_p_only();
    egrfw_etb_pid_t p;
    int k;
    (void)state;
    c.kp_pct_per_pct = 0.0f;
    c.ki_pct_per_pct_s = 10.0f;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    /* ki ts e = 10 * 2e-3 * 5 = 0.1 %-duty per tick */
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 55.0f, 50.0f, 12.0f), 0.001f, 1e-7f);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 55.0f, 50.0f, 12.0f), 0.002f, 1e-7f);
    for (k = 0; k < 1000; k++) {
        (void)egrfw_etb_pid_step(&p, 55.0f, 50.0f, 12.0f);
    }
    ASSERT_NEAR(p.iterm_pct, 30.0f, 0.0f);  /* iterm_max */
    ASSERT_NEAR(p.duty, 0.3f, 1e-6f);
    for (k = 0; k < 2000; k++) {
        (void)egrfw_etb_pid_step(&p, 45.0f, 50.0f, 12.0f);
    }
    ASSERT_NEAR(p.iterm_pct, -30.0f, 0.0f);
}

static void test_derivative_on_the_error_kicks_on_the_first_tick(void **state)
{
    egrfw_etb_pid_cfg_t c = cfg_p_only();
    egrfw_etb_pid_t p;
    (void)state;
    c.kp_pct_per_pct = 0.0f;
    c.kd_pct_s_per_pct = 0.05f;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    /* kd / ts = 25 %-duty per % change of the error; the first tick sees all of e = 1 % */
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 51.0f, 50.0f, 12.0f), 0.25f, 1e-6f);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 51.0f, 50.0f, 12.0f), 0.0f, 1e-7f);
    /* the valve moved 0.2 % towards the target: e fell by 0.2 */
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 51.0f, 50.2f, 12.0f), -0.05f, 1e-5f);
    ASSERT_NEAR(p.d_pct, -5.0f, 1e-3f);
}

static void test_output_and_duty_clamps(void **state)
{
    egrfw_etb_pid_cfg_t c = cfg_p_only();
    egrfw_etb_pid_t p;
    (void)state;
    c.kp_pct_per_pct = 10.0f;
    c.out_max_pct = 50.0f;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    /* PID output 10 * 20 = 200 % -> out_max 50 % */
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 70.0f, 50.0f, 12.0f), 0.5f, 1e-6f);
    /* the bridge clamp: -100 % asks for -1, the duty stops at -0.9 */
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 30.0f, 50.0f, 12.0f), -0.9f, 1e-6f);
    ASSERT_NEAR(p.out_pct, -100.0f, 1e-4f);
}

static void test_bias_table_interpolates_by_the_set_point(void **state)
{
    egrfw_etb_pid_cfg_t c = cfg_p_only();
    egrfw_etb_pid_t p;
    const float x[EGRFW_ETB_BIAS_N] = {0.0f, 5.0f, 10.0f, 20.0f, 40.0f, 60.0f, 80.0f, 100.0f};
    const float y[EGRFW_ETB_BIAS_N] = {1.0f, 2.0f, 2.5f, 3.0f, 4.0f, 5.0f, 6.0f, 5.5f};
    uint8_t k;
    (void)state;
    for (k = 0u; k < EGRFW_ETB_BIAS_N; k++) {
        c.bias_x_pct[k] = x[k];
        c.bias_duty_pct[k] = y[k];
    }
    c.kp_pct_per_pct = 0.0f;
    ASSERT_NEAR(egrfw_etb_pid_bias(&c, -5.0f), 1.0f, 0.0f);
    ASSERT_NEAR(egrfw_etb_pid_bias(&c, 0.0f / 0.0f), 1.0f, 0.0f);
    ASSERT_NEAR(egrfw_etb_pid_bias(&c, 2.5f), 1.5f, 1e-6f);
    ASSERT_NEAR(egrfw_etb_pid_bias(&c, 10.0f), 2.5f, 1e-6f);
    ASSERT_NEAR(egrfw_etb_pid_bias(&c, 50.0f), 4.5f, 1e-6f);
    ASSERT_NEAR(egrfw_etb_pid_bias(&c, 90.0f), 5.75f, 1e-6f);
    ASSERT_NEAR(egrfw_etb_pid_bias(&c, 100.0f), 5.5f, 0.0f);
    ASSERT_NEAR(egrfw_etb_pid_bias(&c, 130.0f), 5.5f, 0.0f);
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    /* the bias follows the set point, not the position */
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 50.0f, 10.0f, 12.0f), 0.045f, 1e-6f);
    ASSERT_NEAR(p.ff_pct, 4.5f, 1e-6f);
}

static void test_battery_compensation(void **state)
{
    egrfw_etb_pid_cfg_t c = cfg_p_only();
    egrfw_etb_pid_t p;
    (void)state;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    /* 10 % of 12 V: 1.2 V, at 6 V a duty of 0.2, at 16 V 0.075 */
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 60.0f, 50.0f, 6.0f), 0.2f, 1e-6f);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 60.0f, 50.0f, 16.0f), 0.075f, 1e-6f);
    c.vbat_comp = 0u;  /* rusEFI before 2022: % of whatever the supply is */
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 60.0f, 50.0f, 6.0f), 0.1f, 1e-6f);
}

static void test_runs_every_divider_th_call_and_holds(void **state)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    float d0;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);  /* divider 4 */
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    d0 = egrfw_etb_pid_step(&p, 60.0f, 50.0f, 12.0f);
    ASSERT_NEAR(p.iterm_pct, 0.2f, 1e-6f);
    /* three held calls: neither the duty nor the integrator moves, whatever the inputs */
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 90.0f, 10.0f, 12.0f), d0, 0.0f);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 90.0f, 10.0f, 12.0f), d0, 0.0f);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 90.0f, 10.0f, 12.0f), d0, 0.0f);
    ASSERT_NEAR(p.iterm_pct, 0.2f, 1e-6f);
    (void)egrfw_etb_pid_step(&p, 60.0f, 50.0f, 12.0f);
    ASSERT_NEAR(p.iterm_pct, 0.4f, 1e-6f);
}

static void test_invalid_inputs_turn_the_bridge_off_and_spare_the_state(void **state)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    const float nan = 0.0f / 0.0f;
    const float inf = 1.0f / 0.0f;
    float held;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    (void)egrfw_etb_pid_step(&p, 60.0f, 50.0f, 12.0f);
    held = p.iterm_pct;
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 60.0f, nan, 12.0f), 0.0f, 0.0f);
    assert_int_equal(p.fault, EGRFW_ETB_FAULT_INPUT);
    ASSERT_NEAR(p.duty, 0.0f, 0.0f);  /* the held duty too */
    ASSERT_NEAR(egrfw_etb_pid_step(&p, inf, 50.0f, 12.0f), 0.0f, 0.0f);
    assert_int_equal(p.fault, EGRFW_ETB_FAULT_INPUT);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 60.0f, 1000.5f, 12.0f), 0.0f, 0.0f);
    assert_int_equal(p.fault, EGRFW_ETB_FAULT_INPUT);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 60.0f, 50.0f, 5.99f), 0.0f, 0.0f);  /* dead supply */
    assert_int_equal(p.fault, EGRFW_ETB_FAULT_SUPPLY);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 60.0f, 50.0f, 20.01f), 0.0f, 0.0f);
    assert_int_equal(p.fault, EGRFW_ETB_FAULT_SUPPLY);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, nan, 50.0f, nan), 0.0f, 0.0f);
    assert_int_equal(p.fault, EGRFW_ETB_FAULT_INPUT | EGRFW_ETB_FAULT_SUPPLY);
    ASSERT_NEAR(p.iterm_pct, held, 0.0f);
    ASSERT_NEAR(p.e_prev_pct, 10.0f, 0.0f);
    /* the edges are valid, and the PID runs at once on the first valid call */
    assert_true(egrfw_etb_pid_step(&p, 60.0f, 50.0f, 6.0f) > 0.0f);
    assert_int_equal(p.fault, 0);
    ASSERT_NEAR(p.iterm_pct, held + 0.2f, 1e-6f);
    egrfw_etb_pid_reset(&p);
    assert_true(egrfw_etb_pid_step(&p, -1000.0f, 1000.0f, 20.0f) < 0.0f);
    assert_int_equal(p.fault, 0);
}

/* any input, finite or not: the duty is finite and inside the clamp, the state finite */
static void test_duty_always_finite_and_bounded(void **state)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    const float pick[] = {0.0f, 50.0f, -3.0f, 1.0e3f, -1.0e3f, 1.0e30f, 0.0f / 0.0f, 1.0f / 0.0f, 12.0f, 6.0f, 0.1f};
    uint32_t rng = 12345u;
    int k;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);
    c.kp_pct_per_pct = 1.0e4f;
    c.kd_pct_s_per_pct = 1.0e4f;
    c.divider = 1u;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    for (k = 0; k < 20000; k++) {
        float in[3];
        float d;
        int j;
        for (j = 0; j < 3; j++) {
            rng = rng * 1664525u + 1013904223u;
            in[j] = pick[(rng >> 16) % (sizeof(pick) / sizeof(pick[0]))];
        }
        c.autotune = (uint8_t)((k / 5000) % 2);
        d = egrfw_etb_pid_step(&p, in[0], in[1], in[2]);
        assert_true(d >= -0.9f && d <= 0.9f);
        assert_true(p.iterm_pct >= -30.0f && p.iterm_pct <= 30.0f);
        assert_true(p.e_prev_pct == p.e_prev_pct && p.out_pct == p.out_pct);
    }
}

/* the relay against a position that oscillates as a triangle of known size and period */
static void test_relay_autotune_measures_amplitude_and_period(void **state)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    int k;
    float ku;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);
    c.autotune = 1u;
    c.divider = 1u;
    c.bias_duty_pct[3] = 4.0f;  /* bias at 50 %: 4 %-duty, between 42.9 and 57.1 % */
    c.bias_duty_pct[4] = 4.0f;
    c.tune_alpha = 0.5f;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    /* below the target the relay pushes (4 + 20 %), above it pulls (4 - 20 %) */
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 0.0f, 40.0f, 12.0f), 0.24f, 1e-6f);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 0.0f, 51.0f, 12.0f), -0.16f, 1e-6f);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 0.0f, 50.0f, 12.0f), 0.24f, 1e-6f);  /* at the target: not above */
    egrfw_etb_pid_reset(&p);
    /* 40 ticks a period (80 ms): 45 -> 55 in 20 ticks, back in 20 */
    for (k = 0; k < 400; k++) {
        const int ph = k % 40;
        const float x = (ph < 20) ? 45.0f + 0.5f * (float)ph : 55.0f - 0.5f * (float)(ph - 20);
        (void)egrfw_etb_pid_step(&p, 0.0f, x, 12.0f);
    }
    assert_int_equal(p.at_primed, 1);
    assert_true(p.tune.cycles >= 8u);
    ASSERT_NEAR(p.tune.tu_s, 0.08f, 1e-5f);
    ASSERT_NEAR(p.tune.a_pct, 10.0f, 0.51f);  /* the samples straddle the extremes within one step */
    ku = 4.0f * 40.0f / (3.14159265f * p.tune.a_pct);
    ASSERT_NEAR(p.tune.ku_pct_per_pct, ku, 1e-4f);
    ASSERT_NEAR(p.tune.kp_pct_per_pct, 0.35f * ku, 1e-4f);
    ASSERT_NEAR(p.tune.ki_pct_per_pct_s, 0.25f * ku / 0.08f, 2e-2f);
    ASSERT_NEAR(p.tune.kd_pct_s_per_pct, 0.08f * ku * 0.08f, 1e-5f);
    /* a reset (a safe-state tick) keeps the result; tune_clear forgets it */
    egrfw_etb_pid_reset(&p);
    assert_true(p.tune.cycles >= 8u);
    egrfw_etb_pid_tune_clear(&p);
    assert_int_equal(p.tune.cycles, 0);
    ASSERT_NEAR(p.tune.kp_pct_per_pct, 0.0f, 0.0f);
}

/* the filter: the first whole cycle seeds it, the next ones move it by alpha */
static void test_relay_filter_drops_the_first_cycle_and_seeds_with_the_second(void **state)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    /* rise from 0 (the partial first cycle), then two square cycles of amplitude 4 and 8 */
    const float x[] = {0.0f, 30.0f, 60.0f, 40.0f, /* first crossing down: dropped */
                       52.0f, 52.0f, 48.0f,       /* cycle 1: 48..52 (4 %), 3 ticks */
                       56.0f, 56.0f, 56.0f, 48.0f /* cycle 2: 48..56 (8 %), 4 ticks */};
    size_t k;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);
    c.autotune = 1u;
    c.divider = 1u;
    c.tune_alpha = 0.25f;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    for (k = 0; k < 4; k++) {
        (void)egrfw_etb_pid_step(&p, 0.0f, x[k], 12.0f);
    }
    assert_int_equal(p.at_primed, 1);
    assert_int_equal(p.tune.cycles, 0);
    for (k = 4; k < 7; k++) {
        (void)egrfw_etb_pid_step(&p, 0.0f, x[k], 12.0f);
    }
    assert_int_equal(p.tune.cycles, 1);
    ASSERT_NEAR(p.tune.a_pct, 12.0f, 1e-5f);  /* 40 (where the cycle began) .. 52 */
    ASSERT_NEAR(p.tune.tu_s, 3.0f * 2.0e-3f, 1e-7f);
    for (k = 7; k < 11; k++) {
        (void)egrfw_etb_pid_step(&p, 0.0f, x[k], 12.0f);
    }
    assert_int_equal(p.tune.cycles, 2);
    ASSERT_NEAR(p.tune.a_pct, 12.0f + 0.25f * (8.0f - 12.0f), 1e-5f);
    ASSERT_NEAR(p.tune.tu_s, 6.0e-3f + 0.25f * (8.0e-3f - 6.0e-3f), 1e-7f);
}

/* closed loop on a toy valve (speed = g * (duty - what the spring needs)): the integrator
 * removes the offset a P controller leaves */
static void test_closed_loop_on_a_toy_valve(void **state)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    float x = 20.0f;
    int k;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);
    c.divider = 1u;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    for (k = 0; k < 2500; k++) {  /* 5 s */
        const float d = egrfw_etb_pid_step(&p, 60.0f, x, 12.0f);
        x += 2.0e-3f * 5.0f * (100.0f * d - 8.0f);  /* 8 %-duty holds the spring */
    }
    ASSERT_NEAR(x, 60.0f, 0.05f);
    ASSERT_NEAR(p.iterm_pct, 8.0f, 0.1f);
}

/* an RL motor with a back-EMF (V) at 20 kHz, 10 sub-steps: the true current, exactly */
static float rl_step(float i, float v, float emf, float r_true)
{
    int k;
    for (k = 0; k < 10; k++) {
        i += 5.0e-6f * (v - r_true * i - emf) / 1.0e-4f;
    }
    return i;
}

/* the PID asks for +-90 % duty against a stalled motor (108 A if it had its way): the
 * clamp holds the true current within i_max + 10 % at every instant, in both directions,
 * also when the winding's R is 50 % above what the clamp assumes (hot) or 20 % below */
static void test_current_clamp_holds_i_max_on_a_stalled_motor(void **state)
{
    const float r_true[] = {0.1f, 0.15f, 0.08f};
    const float sp[] = {100.0f, 0.0f};
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    size_t r, s;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);
    c.kp_pct_per_pct = 100.0f;
    for (r = 0; r < 3; r++) {
        for (s = 0; s < 2; s++) {
            float i = 0.0f, peak = 0.0f, v = 0.0f;
            int k, limited = 0;
            assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
            for (k = 0; k < 4000; k++) {  /* 0.2 s */
                float d;
                if (k % 10 == 0) {
                    (void)egrfw_etb_pid_step(&p, sp[s], 50.0f, 12.0f);
                }
                d = egrfw_etb_pid_clamp(&p, i, 12.0f);
                limited += p.limiting;
                v = d * 12.0f;
                i = rl_step(i, v, 0.0f, r_true[r]);
                peak = fmaxf(peak, fabsf(i));
            }
            ASSERT_NEAR(fabsf(p.duty), 0.9f, 1e-6f);  /* the PID's wish, unchanged */
            assert_true(peak <= 1.1f * c.i_max_A);
            ASSERT_NEAR(fabsf(i), c.i_max_A, 0.3f);  /* it holds the limit, not below */
            assert_true(limited > 3000);
            assert_true(fabsf(v) < 0.9f * 12.0f);
        }
    }
}

/* a turning motor's back-EMF takes most of the voltage: the clamp lets the PID's duty
 * through while the current is below i_max, and cuts it when reversing into the EMF */
static void test_current_clamp_with_back_emf(void **state)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    float i = 0.0f, peak = 0.0f, d = 0.0f;
    int k;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);
    c.kp_pct_per_pct = 100.0f;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    for (k = 0; k < 2000; k++) {  /* opening at 10 V of EMF: 0.9 * 12 - 10 = 0.8 V, 8 A */
        if (k % 10 == 0) {
            (void)egrfw_etb_pid_step(&p, 100.0f, 50.0f, 12.0f);
        }
        d = egrfw_etb_pid_clamp(&p, i, 12.0f);
        i = rl_step(i, d * 12.0f, 10.0f, 0.1f);
    }
    ASSERT_NEAR(d, 0.9f, 1e-6f);
    assert_int_equal(p.limiting, 0);
    ASSERT_NEAR(i, 8.0f, 0.05f);
    for (k = 0; k < 2000; k++) {  /* reversing at full EMF: -10.8 - 10 V would drive -208 A */
        if (k % 10 == 0) {
            (void)egrfw_etb_pid_step(&p, 0.0f, 50.0f, 12.0f);
        }
        d = egrfw_etb_pid_clamp(&p, i, 12.0f);
        i = rl_step(i, d * 12.0f, 10.0f, 0.1f);
        peak = fmaxf(peak, fabsf(i));
    }
    assert_true(peak <= 1.1f * c.i_max_A);
    ASSERT_NEAR(i, -c.i_max_A, 0.3f);
    assert_true(d > -0.9f);  /* cut */
    ASSERT_NEAR(d * 12.0f, -0.1f * 20.0f + 10.0f, 0.2f);  /* R i + EMF */
}

/* non-finite or implausible current, a dead supply, a fault of the PID: duty 0, the state finite */
static void test_current_clamp_faults(void **state)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    (void)egrfw_etb_pid_step(&p, 80.0f, 50.0f, 12.0f);
    assert_true(egrfw_etb_pid_clamp(&p, 0.0f, 12.0f) > 0.0f);
    ASSERT_NEAR(egrfw_etb_pid_clamp(&p, 0.0f / 0.0f, 12.0f), 0.0f, 0.0f);
    assert_int_equal(p.fault & EGRFW_ETB_FAULT_INPUT, EGRFW_ETB_FAULT_INPUT);
    assert_int_equal(p.limiting, 0);
    ASSERT_NEAR(p.v_prev_V, 0.0f, 0.0f);
    (void)egrfw_etb_pid_step(&p, 80.0f, 50.0f, 12.0f);  /* the next PID call clears its fault */
    ASSERT_NEAR(egrfw_etb_pid_clamp(&p, 2.0e4f, 12.0f), 0.0f, 0.0f);
    (void)egrfw_etb_pid_step(&p, 80.0f, 50.0f, 12.0f);
    ASSERT_NEAR(egrfw_etb_pid_clamp(&p, 1.0f, 3.0f), 0.0f, 0.0f);
    assert_int_equal(p.fault & EGRFW_ETB_FAULT_SUPPLY, EGRFW_ETB_FAULT_SUPPLY);
    ASSERT_NEAR(p.i_prev_A, 1.0f, 0.0f);
    (void)egrfw_etb_pid_step(&p, 80.0f, 50.0f, 0.0f / 0.0f);  /* the PID's own fault */
    ASSERT_NEAR(egrfw_etb_pid_clamp(&p, 1.0f, 12.0f), 0.0f, 0.0f);
    (void)egrfw_etb_pid_step(&p, 80.0f, 50.0f, 12.0f);
    assert_true(egrfw_etb_pid_clamp(&p, 1.0f, 12.0f) > 0.0f);
    egrfw_etb_pid_reset(&p);
    ASSERT_NEAR(p.duty_out, 0.0f, 0.0f);
    ASSERT_NEAR(p.i_prev_A, 0.0f, 0.0f);
}

static void test_publish(void **state)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    egrfw_telemetry_t t;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);
    c.bias_duty_pct[3] = 7.0f;
    c.bias_duty_pct[4] = 7.0f;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    (void)egrfw_etb_pid_step(&p, 50.0f, 40.0f, 12.0f);
    p.tune.kp_pct_per_pct = 3.0f;
    p.tune.ki_pct_per_pct_s = 4.0f;
    p.tune.kd_pct_s_per_pct = 5.0f;
    p.tune.cycles = 6u;
    p.limiting = 1u;
    egrfw_etb_pid_publish(&p, &t);
    ASSERT_NEAR(t.etb_bias_pct, 7.0f, 1e-6f);
    ASSERT_NEAR(t.etb_iterm_pct, 10.0f * 2.0e-3f * 10.0f, 1e-6f);
    ASSERT_NEAR(t.etb_tune_kp, 3.0f, 0.0f);
    ASSERT_NEAR(t.etb_tune_ki, 4.0f, 0.0f);
    ASSERT_NEAR(t.etb_tune_kd, 5.0f, 0.0f);
    assert_int_equal(t.etb_tune_cycles, 6);
    assert_int_equal(t.etb_limiting, 1);
    egrfw_etb_pid_publish(NULL, &t);
    ASSERT_NEAR(t.etb_bias_pct, 0.0f, 0.0f);
    ASSERT_NEAR(t.etb_iterm_pct, 0.0f, 0.0f);
    ASSERT_NEAR(t.etb_tune_kp + t.etb_tune_ki + t.etb_tune_kd, 0.0f, 0.0f);
    assert_int_equal(t.etb_tune_cycles, 0);
    assert_int_equal(t.etb_limiting, 0);
}

/* the PID output carries offset_pct */
static void test_offset_adds_to_the_pid_output(void **state)
{
    egrfw_etb_pid_cfg_t c = cfg_p_only();
    egrfw_etb_pid_t p;
    (void)state;
    c.offset_pct = 5.0f;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 50.0f, 50.0f, 12.0f), 0.05f, 1e-6f);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 50.0f, 40.0f, 12.0f), 0.15f, 1e-6f);
}

/* at a breakpoint the table gives that breakpoint's duty exactly (numbers where the
 * interpolation from the left would round away from it) */
static void test_bias_is_exact_at_the_breakpoints(void **state)
{
    egrfw_etb_pid_cfg_t c = cfg_p_only();
    const float x[EGRFW_ETB_BIAS_N] = {0.0f, 5.0f, 10.0f, 22.666666f, 36.3333321f, 60.0f, 80.0f, 100.0f};
    const float y[EGRFW_ETB_BIAS_N] = {0.0f, 1.0f, 2.0f, -36.2857132f, 140.714279f, 5.0f, 6.0f, 7.0f};
    uint8_t k;
    (void)state;
    for (k = 0u; k < EGRFW_ETB_BIAS_N; k++) {
        c.bias_x_pct[k] = x[k];
        c.bias_duty_pct[k] = y[k];
    }
    for (k = 0u; k < EGRFW_ETB_BIAS_N; k++) {
        assert_true(egrfw_etb_pid_bias(&c, x[k]) == y[k]);
    }
}

/* reset: the transient state as after init, from a dirty one (explicit values: init runs
 * the same reset); the autotune result stays */
static void dirty(egrfw_etb_pid_t *p)
{
    float i = 0.0f;
    int k;
    for (k = 0; k < 400; k++) {  /* a stalled motor driven at the limit: the clamp cuts */
        if (k % 10 == 0) {
            (void)egrfw_etb_pid_step(p, 100.0f, ((k / 40) % 2 == 0) ? 50.0f : 52.0f, 12.0f);  /* PID every 4th */
        }
        i = rl_step(i, egrfw_etb_pid_clamp(p, i, 12.0f) * 12.0f, 0.0f, 0.1f);
    }
    assert_int_equal(p->limiting, 1);
    assert_true(p->duty != 0.0f && p->d_pct != 0.0f && p->ff_pct != 0.0f && p->v_prev_V != 0.0f);
}

static void test_reset_from_a_dirty_state(void **state)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    egrfw_telemetry_t t;
    uint8_t k;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);
    c.kp_pct_per_pct = 100.0f;
    c.kd_pct_s_per_pct = 0.01f;
    for (k = 0u; k < EGRFW_ETB_BIAS_N; k++) {
        c.bias_duty_pct[k] = 7.0f;
    }
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    dirty(&p);
    p.tune.cycles = 3u;
    egrfw_etb_pid_reset(&p);
    ASSERT_NEAR(p.duty, 0.0f, 0.0f);
    ASSERT_NEAR(p.out_pct, 0.0f, 0.0f);
    ASSERT_NEAR(p.p_pct, 0.0f, 0.0f);
    ASSERT_NEAR(p.d_pct, 0.0f, 0.0f);
    ASSERT_NEAR(p.ff_pct, 0.0f, 0.0f);
    ASSERT_NEAR(p.iterm_pct, 0.0f, 0.0f);
    ASSERT_NEAR(p.v_prev_V, 0.0f, 0.0f);
    assert_int_equal(p.tune.cycles, 3);
    egrfw_etb_pid_publish(&p, &t);
    ASSERT_NEAR(t.etb_bias_pct, 0.0f, 0.0f);
    assert_int_equal(t.etb_limiting, 0);
    /* until the PID runs, the clamp passes no duty */
    ASSERT_NEAR(egrfw_etb_pid_clamp(&p, 0.0f, 12.0f), 0.0f, 0.0f);
    /* a fault is forgotten too */
    dirty(&p);
    (void)egrfw_etb_pid_clamp(&p, 0.0f / 0.0f, 12.0f);
    assert_int_not_equal(p.fault, 0);
    egrfw_etb_pid_reset(&p);
    assert_int_equal(p.fault, 0);
}

/* the window of the clamp, from rest (no voltage, no current before): v within
 * +-(R i_max + g L / ts i_max); a duty exactly at its edge passes and is not cut. Numbers
 * exact in float: R 0.5, L / ts = 2 ohm, g 0.5, i_max 4 A: +-6 V, a duty of 0.5 at 12 V */
static void test_current_clamp_window_from_rest(void **state)
{
    egrfw_etb_pid_cfg_t c = cfg_p_only();
    egrfw_etb_pid_t p;
    (void)state;
    c.R_ohm = 0.5f;
    c.L_H = 1.0f / 1024.0f;
    c.clamp_ts_s = 1.0f / 2048.0f;
    c.clamp_gain = 0.5f;
    c.i_max_A = 4.0f;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 75.0f, 25.0f, 12.0f), 0.5f, 0.0f);
    ASSERT_NEAR(egrfw_etb_pid_clamp(&p, 0.0f, 12.0f), 0.5f, 0.0f);
    assert_int_equal(p.limiting, 0);
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    ASSERT_NEAR(egrfw_etb_pid_step(&p, 25.0f, 75.0f, 12.0f), -0.5f, 0.0f);
    ASSERT_NEAR(egrfw_etb_pid_clamp(&p, 0.0f, 12.0f), -0.5f, 0.0f);
    assert_int_equal(p.limiting, 0);
    /* beyond the edge: cut to it */
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    (void)egrfw_etb_pid_step(&p, 85.0f, 25.0f, 12.0f);
    ASSERT_NEAR(egrfw_etb_pid_clamp(&p, 0.0f, 12.0f), 0.5f, 1e-7f);
    assert_int_equal(p.limiting, 1);
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    (void)egrfw_etb_pid_step(&p, 15.0f, 75.0f, 12.0f);
    ASSERT_NEAR(egrfw_etb_pid_clamp(&p, 0.0f, 12.0f), -0.5f, 1e-7f);
    assert_int_equal(p.limiting, 1);
    /* a fault while cutting: not limiting any more, no duty, only its own fault bit */
    ASSERT_NEAR(egrfw_etb_pid_clamp(&p, 0.0f / 0.0f, 12.0f), 0.0f, 0.0f);
    assert_int_equal(p.limiting, 0);
    ASSERT_NEAR(p.duty_out, 0.0f, 0.0f);
    (void)egrfw_etb_pid_step(&p, 15.0f, 75.0f, 3.0f);  /* the PID's supply fault */
    assert_int_equal(p.fault, EGRFW_ETB_FAULT_SUPPLY);
    ASSERT_NEAR(egrfw_etb_pid_clamp(&p, 0.0f, 12.0f), 0.0f, 0.0f);
    assert_int_equal(p.fault, EGRFW_ETB_FAULT_SUPPLY);
}

/* tune_clear forgets every proposed gain (what the host would copy) */
static void test_tune_clear_forgets_the_gains(void **state)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    egrfw_telemetry_t t;
    int k;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);
    c.autotune = 1u;
    c.divider = 1u;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    for (k = 0; k < 400; k++) {
        (void)egrfw_etb_pid_step(&p, 0.0f, (k % 40 < 20) ? 45.0f : 55.0f, 12.0f);
    }
    egrfw_etb_pid_publish(&p, &t);
    assert_true(t.etb_tune_kp > 0.0f && t.etb_tune_ki > 0.0f && t.etb_tune_kd > 0.0f);
    egrfw_etb_pid_tune_clear(&p);
    egrfw_etb_pid_publish(&p, &t);
    ASSERT_NEAR(t.etb_tune_kp, 0.0f, 0.0f);
    ASSERT_NEAR(t.etb_tune_ki, 0.0f, 0.0f);
    ASSERT_NEAR(t.etb_tune_kd, 0.0f, 0.0f);
    assert_int_equal(t.etb_tune_cycles, 0);
}

/* the cycle count saturates (a relay left running for hours) */
static void test_tune_cycles_saturate(void **state)
{
    egrfw_etb_pid_cfg_t c;
    egrfw_etb_pid_t p;
    int k;
    (void)state;
    egrfw_etb_pid_cfg_default(&c);
    c.autotune = 1u;
    c.divider = 1u;
    assert_int_equal(egrfw_etb_pid_init(&p, &c), EGRFW_OK);
    for (k = 0; k < 2 * 65540; k++) {
        (void)egrfw_etb_pid_step(&p, 0.0f, (k & 1) ? 40.0f : 60.0f, 12.0f);
    }
    assert_int_equal(p.tune.cycles, 0xFFFF);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults_are_rusefis),
        cmocka_unit_test(test_init_names_the_rejected_field),
        cmocka_unit_test(test_init_accepts_the_range_edges),
        cmocka_unit_test(test_proportional_at_the_reference_supply),
        cmocka_unit_test(test_integrator_and_its_clamp),
        cmocka_unit_test(test_derivative_on_the_error_kicks_on_the_first_tick),
        cmocka_unit_test(test_output_and_duty_clamps),
        cmocka_unit_test(test_bias_table_interpolates_by_the_set_point),
        cmocka_unit_test(test_battery_compensation),
        cmocka_unit_test(test_runs_every_divider_th_call_and_holds),
        cmocka_unit_test(test_invalid_inputs_turn_the_bridge_off_and_spare_the_state),
        cmocka_unit_test(test_duty_always_finite_and_bounded),
        cmocka_unit_test(test_relay_autotune_measures_amplitude_and_period),
        cmocka_unit_test(test_relay_filter_drops_the_first_cycle_and_seeds_with_the_second),
        cmocka_unit_test(test_closed_loop_on_a_toy_valve),
        cmocka_unit_test(test_current_clamp_holds_i_max_on_a_stalled_motor),
        cmocka_unit_test(test_current_clamp_with_back_emf),
        cmocka_unit_test(test_current_clamp_faults),
        cmocka_unit_test(test_publish),
        cmocka_unit_test(test_offset_adds_to_the_pid_output),
        cmocka_unit_test(test_bias_is_exact_at_the_breakpoints),
        cmocka_unit_test(test_reset_from_a_dirty_state),
        cmocka_unit_test(test_current_clamp_window_from_rest),
        cmocka_unit_test(test_tune_clear_forgets_the_gains),
        cmocka_unit_test(test_tune_cycles_saturate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
