#include "egrfw/precision.h"
#include "egrfw_check.h"
#include "egrfw_util.h"
#include "prec_math.h"

#define HW_OFF(f) ((uint16_t)offsetof(egrfw_prec_hw_cfg_t, f))

static const egrfw_range_t hw_ranges[] = {
    {HW_OFF(ts_s), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {HW_OFF(fast_ts_s), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {HW_OFF(i_max_A), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {HW_OFF(L_H), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {HW_OFF(R_ohm), 0u, EGRFW_V_0, EGRFW_V_BIG},
};

#define PREC_IN(member, r) EGRFW_IN(egrfw_precision_cfg_t, member, (r))

static int32_t egrfw_precision_init_tables(egrfw_precision_t *p, const egrfw_precision_cfg_t *cfg)
{
    int32_t r = PREC_IN(ff_open, egrfw_table_init(&p->ff_open, &cfg->ff_open));
    if (r == EGRFW_OK) {
        r = PREC_IN(ff_close, egrfw_table_init(&p->ff_close, &cfg->ff_close));
    }
    if (r == EGRFW_OK) {
        r = PREC_IN(kin, egrfw_table_init(&p->kin, &cfg->kin));
    }
    /* both directions on the same breakpoints (as calibrated): their mean as one table */
    p->elastic_mean = (uint8_t)(r == EGRFW_OK &&
                                egrfw_table_init_mean(&p->elastic, p->elastic_y, &cfg->ff_open, &cfg->ff_close) ==
                                    EGRFW_OK);
    return r;
}

static int32_t egrfw_precision_init_blocks(egrfw_precision_t *p, const egrfw_precision_cfg_t *cfg)
{
    const egrfw_prec_hw_cfg_t *hw = &cfg->hw;
    int32_t r = PREC_IN(hw, egrfw_check_ranges(hw, hw_ranges, EGRFW_NROWS(hw_ranges)));
    if (r == EGRFW_OK) {
        r = PREC_IN(speed, egrfw_prec_speed_init(&p->speed, &cfg->speed, hw));
    }
    if (r == EGRFW_OK) {
        r = PREC_IN(emf, egrfw_prec_emf_init(&p->emf, &cfg->emf, hw));
    }
    if (r == EGRFW_OK) {
        r = PREC_IN(approach, egrfw_prec_approach_init(&p->approach, &cfg->approach, hw));
    }
    if (r == EGRFW_OK) {
        r = PREC_IN(breakaway, egrfw_prec_brk_init(&p->brk, &cfg->breakaway, hw));
    }
    if (r == EGRFW_OK) {
        r = PREC_IN(inertia, egrfw_prec_inertia_init(&p->inertia, &cfg->inertia, hw));
    }
    if (r == EGRFW_OK) {
        r = PREC_IN(lag, egrfw_prec_lag_init(&p->lag, &cfg->lag, hw));
    }
    if (r == EGRFW_OK) {
        r = PREC_IN(pulse, egrfw_prec_pulse_init(&p->pulse, &cfg->pulse));
    }
    if (r == EGRFW_OK) {
        r = PREC_IN(hold, egrfw_prec_hold_init(&p->hold, &cfg->hold));
    }
    if (r == EGRFW_OK) {
        r = PREC_IN(adapt, egrfw_prec_adapt_init(&p->adapt, &cfg->adapt, &cfg->breakaway));
    }
    return r;
}

int32_t egrfw_precision_init(egrfw_precision_t *p, const egrfw_precision_cfg_t *cfg)
{
    int32_t r = egrfw_precision_init_blocks(p, cfg);
    if (r == EGRFW_OK) {
        r = egrfw_precision_init_tables(p, cfg);
    }
    if (r != EGRFW_OK) {
        return r;
    }
    (void)egrfw_prec_gen_init(&p->gen, &cfg->hw);
    p->cfg = cfg;
    egrfw_precision_reset(p);
    return EGRFW_OK;
}

void egrfw_precision_reset(egrfw_precision_t *p)
{
    egrfw_prec_speed_reset(&p->speed);
    egrfw_prec_emf_reset(&p->emf);
    egrfw_prec_approach_reset(&p->approach);
    egrfw_prec_brk_reset(&p->brk);
    egrfw_prec_inertia_reset(&p->inertia);
    egrfw_prec_lag_reset(&p->lag);
    egrfw_prec_pulse_reset(&p->pulse);
    egrfw_prec_gen_reset(&p->gen);
    egrfw_prec_hold_reset(&p->hold);
    egrfw_prec_adapt_reset(&p->adapt);
    p->x_est = 0.0f;
    p->e = 0.0f;
    p->ref_last = 0.0f;
    p->kin_ref = 0.0f;
    p->adapt_ff_A = 0.0f;
    p->adapt_coulomb_A[EGRFW_DIR_OPEN] = 0.0f;
    p->adapt_coulomb_A[EGRFW_DIR_CLOSE] = 0.0f;
    p->ff_A = 0.0f;
    p->i_ref = 0.0f;
    p->i_meas_A = 0.0f;
    p->pulses = 0u;
    p->phase = EGRFW_PREC_SETTLE;
    p->started = 0u;
}

static void egrfw_prec_adapt_refresh(egrfw_precision_t *p);

void egrfw_precision_forget(egrfw_precision_t *p)
{
    egrfw_prec_brk_forget(&p->brk);
    egrfw_prec_pulse_forget(&p->pulse);
    egrfw_prec_inertia_forget(&p->inertia);
    egrfw_prec_lag_forget(&p->lag);
    egrfw_prec_adapt_forget(&p->adapt);
    egrfw_prec_adapt_refresh(p);
}

void egrfw_precision_save(const egrfw_precision_t *p, egrfw_prec_learned_t *out)
{
    out->breakaway = *egrfw_prec_brk_learned(&p->brk);
    out->pulse = *egrfw_prec_pulse_learned(&p->pulse);
    out->inertia = *egrfw_prec_inertia_learned(&p->inertia);
    out->lag = *egrfw_prec_lag_learned(&p->lag);
    out->adapt = *egrfw_prec_adapt_learned(&p->adapt);
}

#define LEARNED_IN(member, r) EGRFW_IN(egrfw_prec_learned_t, member, (r))

int32_t egrfw_precision_restore(egrfw_precision_t *p, const egrfw_prec_learned_t *in)
{
    /* part by part: a refused part keeps its values, the others are taken */
    const int32_t r_brk = LEARNED_IN(breakaway, egrfw_prec_brk_restore(&p->brk, &in->breakaway));
    const int32_t r_pulse = LEARNED_IN(pulse, egrfw_prec_pulse_restore(&p->pulse, &in->pulse));
    const int32_t r_inertia = LEARNED_IN(inertia, egrfw_prec_inertia_restore(&p->inertia, &in->inertia));
    const int32_t r_lag = LEARNED_IN(lag, egrfw_prec_lag_restore(&p->lag, &in->lag));
    const int32_t r_adapt = LEARNED_IN(adapt, egrfw_prec_adapt_restore(&p->adapt, &in->adapt));
    egrfw_prec_adapt_refresh(p);
    if (r_brk != EGRFW_OK) {
        return r_brk;
    }
    if (r_pulse != EGRFW_OK) {
        return r_pulse;
    }
    if (r_inertia != EGRFW_OK) {
        return r_inertia;
    }
    return (r_lag != EGRFW_OK) ? r_lag : r_adapt;
}

/* The calibrated spring current half-way between the two directions. */
static float egrfw_prec_elastic_cal(const egrfw_precision_t *p, float x)
{
    if (p->elastic_mean) {
        return egrfw_table_at(&p->elastic, x);
    }
    return 0.5f * (egrfw_table_at(&p->ff_open, x) + egrfw_table_at(&p->ff_close, x));
}

/* ... with the learned spring correction at the set point (SETTLE, PULSE, HOLD). */
static float egrfw_prec_elastic(const egrfw_precision_t *p, float x)
{
    return egrfw_prec_elastic_cal(p, x) + p->adapt_ff_A;
}

/* The adaptation's corrections at the set point: the spring's, the Coulomb level's per
 * direction (coulomb_A (learned / calibrated - 1)); once per set point and per change. */
static void egrfw_prec_adapt_refresh(egrfw_precision_t *p)
{
    const float c = p->cfg->approach.coulomb_A;
    const uint8_t b = egrfw_prec_adapt_band(p->ref_last);
    p->adapt_ff_A = egrfw_prec_adapt_spring(&p->adapt, b);
    p->adapt_coulomb_A[EGRFW_DIR_OPEN] = c * egrfw_prec_adapt_rel(&p->adapt, EGRFW_DIR_OPEN);
    p->adapt_coulomb_A[EGRFW_DIR_CLOSE] = -c * egrfw_prec_adapt_rel(&p->adapt, EGRFW_DIR_CLOSE);
}

/* The first step after reset: the valve taken as standing, the set point as new. */
static void egrfw_prec_start(egrfw_precision_t *p, float ref_pct, float pos_pct)
{
    egrfw_prec_speed_prime(&p->speed, pos_pct);
    p->ref_last = ref_pct + 1.0f;
    p->started = 1u;
}

static void egrfw_prec_new_setpoint(egrfw_precision_t *p, float ref_pct)
{
    p->ref_last = ref_pct;
    p->kin_ref = egrfw_table_at(&p->kin, ref_pct);  /* the approach law's, per set point */
    egrfw_prec_adapt_refresh(p);
    egrfw_prec_pulse_cancel(&p->pulse);
    egrfw_prec_emf_stop(&p->emf);
    if (!egrfw_prec_gen_running(&p->gen)) {
        p->phase = (egrfw_prec_absf(p->e) > p->cfg->hold.e_move_pct) ? EGRFW_PREC_MOVE : EGRFW_PREC_SETTLE;
    }
}

/* After a stop: learn from the pending pulse, pick the next phase. */
static void egrfw_prec_decide(egrfw_precision_t *p, float e_meas, float pos_pct)
{
    egrfw_prec_pulse_learn(&p->pulse, pos_pct, egrfw_prec_gen_saturated(&p->gen), p->cfg->hold.hold_band_pct);
    p->phase = egrfw_prec_hold_decide(&p->hold, egrfw_prec_absf(e_meas));
}

/* The learners of a MOVE sample: inertia and sensor lag from the EMF speed. */
static void egrfw_prec_learn_move(egrfw_precision_t *p, float s, float ff, float vs, float kx, float pos_pct)
{
    const uint8_t valid = egrfw_prec_emf_valid(&p->emf);
    const float i_net = s * (egrfw_prec_emf_current(&p->emf) - ff) - p->cfg->approach.coulomb_A;
    egrfw_prec_inertia_step(&p->inertia, valid, s, i_net, vs, kx);
    egrfw_prec_lag_step(&p->lag, (uint8_t)(!valid || egrfw_prec_speed_stopped(&p->speed)), pos_pct,
                        egrfw_prec_speed_prev(&p->speed), egrfw_prec_speed_dy(&p->speed), vs);
}

/* MOVE: approach and brake on the directional spring feed-forward, preloaded while stuck;
 * to SETTLE once inside e_move and slow enough to stop within the hold band (checked
 * first: the step that leaves needs no approach law, only the learners and the preload's). */
static float egrfw_prec_move(egrfw_precision_t *p, float pos_pct)
{
    const egrfw_precision_cfg_t *c = p->cfg;
    const float ae = egrfw_prec_absf(p->e);
    const float s = (p->e >= 0.0f) ? 1.0f : -1.0f;
    const uint8_t dir = (uint8_t)(s < 0.0f);
    const float ff = egrfw_table_at((s > 0.0f) ? &p->ff_open : &p->ff_close, p->x_est) + p->adapt_ff_A;
    const float kx = egrfw_prec_approach_kin(&p->approach, egrfw_table_at(&p->kin, p->x_est));
    /* lag-free from the back-EMF observer once it runs, else from the counts */
    const float vs = egrfw_prec_emf_valid(&p->emf) ? egrfw_prec_emf_speed(&p->emf, kx) : egrfw_prec_speed_v(&p->speed);
    const uint8_t leave = (uint8_t)(ae < c->hold.e_move_pct &&
                                    egrfw_prec_absf(egrfw_prec_speed_v(&p->speed)) * c->lag.lag_s < c->hold.hold_band_pct);
    float u = 0.0f;
    float i;
    if (!leave) {
        u = egrfw_prec_approach_step(&p->approach, s, ae, ff, p->kin_ref, kx, vs,
                                     egrfw_prec_inertia_jk(&p->inertia)) +
            p->adapt_coulomb_A[dir];
    }
    egrfw_prec_learn_move(p, s, ff, vs, kx, pos_pct);
    /* leaving, the preload's current is not used: only what it learns on a breakaway */
    u = egrfw_prec_brk_step(&p->brk, dir, s, u, egrfw_prec_speed_stopped(&p->speed));
    if (leave) {
        egrfw_prec_lag_close(&p->lag);
        egrfw_prec_brk_end(&p->brk);
        egrfw_prec_emf_stop(&p->emf);
        p->phase = EGRFW_PREC_SETTLE;  /* still kept: a valve already stopped is judged sooner */
        i = egrfw_prec_elastic(p, pos_pct);
    } else {
        egrfw_prec_emf_run(&p->emf);
        i = ff + u;
    }
    p->ff_A = leave ? i : ff;
    return i;
}

/* PULSE: fire one, sized for the measured remaining error; then SETTLE. */
static float egrfw_prec_pulse(egrfw_precision_t *p, float e_meas, float pos_pct)
{
    const uint8_t dir = (uint8_t)(e_meas < 0.0f);
    uint8_t width;
    const float amp =
        egrfw_prec_pulse_plan(&p->pulse, dir, egrfw_prec_absf(e_meas), pos_pct, egrfw_prec_brk_A(&p->brk, dir), &width);
    const float i = egrfw_prec_elastic(p, pos_pct);
    p->ff_A = i;
    egrfw_prec_gen_fire(&p->gen, amp, width, dir);
    p->pulses++;
    p->phase = EGRFW_PREC_SETTLE;
    egrfw_prec_speed_restart(&p->speed);
    return i;
}

/* HOLD: the spring feed-forward alone, until the valve is pushed out of the band. */
static float egrfw_prec_hold(egrfw_precision_t *p, float e_meas, float pos_pct)
{
    const float i = egrfw_prec_elastic(p, pos_pct);
    p->ff_A = i;
    if (egrfw_prec_hold_step(&p->hold, egrfw_prec_absf(e_meas))) {
        egrfw_prec_decide(p, e_meas, pos_pct);
    }
    return i;
}

/* SETTLE: the spring feed-forward with speed damping (a feed-forward off by more than the
 * friction lets the valve creep out of the band) until it stopped; MOVE if thrown away. */
static float egrfw_prec_settle(egrfw_precision_t *p, float e_meas, float pos_pct)
{
    const egrfw_precision_cfg_t *c = p->cfg;
    const float ae = egrfw_prec_absf(p->e);
    float i = egrfw_prec_elastic(p, pos_pct);
    p->ff_A = i;
    i -= c->hold.damping_rel * c->approach.kv_A_per_pct_s * egrfw_prec_speed_v(&p->speed);
    if (egrfw_prec_gen_running(&p->gen)) {
        return i;
    }
    if (ae > c->hold.e_move_pct) {
        p->phase = EGRFW_PREC_MOVE;
        egrfw_prec_pulse_cancel(&p->pulse);
    } else if (egrfw_prec_hold_settled(&p->hold, egrfw_prec_speed_still(&p->speed), ae)) {
        egrfw_prec_decide(p, e_meas, pos_pct);
    } else {
        /* still settling */
    }
    return i;
}

static float egrfw_prec_phase_step(egrfw_precision_t *p, float ref_pct, float pos_pct)
{
    const float e_meas = ref_pct - pos_pct;
    switch (p->phase) {
    case EGRFW_PREC_MOVE:
        return egrfw_prec_move(p, pos_pct);
    case EGRFW_PREC_PULSE:
        return egrfw_prec_pulse(p, e_meas, pos_pct);
    case EGRFW_PREC_HOLD:
        return egrfw_prec_hold(p, e_meas, pos_pct);
    default:
        return egrfw_prec_settle(p, e_meas, pos_pct);
    }
}

float egrfw_precision_step(egrfw_precision_t *p, float ref_pct, float pos_pct)
{
    const float i_max = p->cfg->hw.i_max_A;
    if (!p->started) {
        egrfw_prec_start(p, ref_pct, pos_pct);
    }
    egrfw_prec_speed_step(&p->speed, pos_pct);
    /* learning out of MOVE only (off its busy samples: MOVE's own starts are steps to the
     * law's current, no breakaway samples anyway) */
    if (egrfw_prec_adapt_step(&p->adapt, pos_pct, p->i_meas_A, (uint8_t)(p->phase != EGRFW_PREC_MOVE))) {
        egrfw_prec_adapt_take(&p->adapt, egrfw_prec_elastic_cal(p, egrfw_prec_adapt_still_pct(&p->adapt)));
        egrfw_prec_adapt_refresh(p);
    }
    p->x_est = pos_pct + egrfw_prec_lag_s(&p->lag) * egrfw_prec_speed_v(&p->speed);
    p->e = ref_pct - p->x_est;
    if (ref_pct != p->ref_last) {
        egrfw_prec_new_setpoint(p, ref_pct);
    }
    p->i_ref = egrfw_clampf(egrfw_prec_phase_step(p, ref_pct, pos_pct), -i_max, i_max);
    return p->i_ref;
}

void egrfw_precision_publish(const egrfw_precision_t *p, egrfw_telemetry_t *t)
{
    const egrfw_prec_brk_learned_t *brk = egrfw_prec_brk_learned(&p->brk);
    const egrfw_prec_pulse_learned_t *pulse = egrfw_prec_pulse_learned(&p->pulse);
    t->prec_phase = p->phase;
    t->prec_v_count_pct_s = egrfw_prec_speed_v(&p->speed);
    t->prec_v_emf_pct_s = egrfw_prec_emf_speed(&p->emf, 1.0f);
    t->prec_v_ref_pct_s = egrfw_prec_approach_v_ref(&p->approach);
    t->prec_brk_open_A = brk->open_A;
    t->prec_brk_close_A = brk->close_A;
    t->prec_pulse_open_A = pulse->open_A;
    t->prec_pulse_close_A = pulse->close_A;
    t->prec_jk_A_per_pct_s2 = egrfw_prec_inertia_jk(&p->inertia);
    t->prec_lag_s = egrfw_prec_lag_s(&p->lag);
    t->prec_pulses = p->pulses;
    t->prec_adapt_open_A = egrfw_prec_adapt_level_A(&p->adapt, EGRFW_DIR_OPEN);
    t->prec_adapt_close_A = egrfw_prec_adapt_level_A(&p->adapt, EGRFW_DIR_CLOSE);
}
