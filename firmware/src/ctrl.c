#include "egrfw/ctrl.h"
#include "egrfw_check.h"
#include "egrfw_util.h"
#include <egrfw/dtc_table.h>

/* the position-sensor DTCs (their reaction latches for the operation cycle) */
#define EGRFW_DIAG_POS_BITS                                                                  \
    (((uint32_t)1u << EGRFW_DTC_POS_LOW) | ((uint32_t)1u << EGRFW_DTC_POS_HIGH) |             \
     ((uint32_t)1u << EGRFW_DTC_POS_STUCK) | ((uint32_t)1u << EGRFW_DTC_POS_ERRATIC))

#define CTRL_OFF(f) ((uint16_t)offsetof(egrfw_ctrl_cfg_t, f))

static const egrfw_range_t ctrl_ranges[] = {
    {CTRL_OFF(mode), EGRFW_U8 | EGRFW_HI_OPEN, 0u, EGRFW_MODE_COUNT},
    {CTRL_OFF(pos_divider), EGRFW_U8, 1u, 255u},
    {CTRL_OFF(setpoint_min_pct), 0u, EGRFW_V_NBIG, EGRFW_V_BIG},
    {CTRL_OFF(setpoint_max_pct), 0u, EGRFW_V_NBIG, EGRFW_V_BIG},
    {CTRL_OFF(i_range_A), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_1E3},
    {CTRL_OFF(vbat_range_V), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_100},
    {CTRL_OFF(open_hold_A), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {CTRL_OFF(stop_band_pct), 0u, EGRFW_V_0, EGRFW_V_1},
};

/* |a/b - 1| <= 1e-3 */
static uint8_t egrfw_ts_match(float a, float b)
{
    return (uint8_t)(egrfw_absf(a - b) <= 1.0e-3f * egrfw_absf(b));
}

/* The setpoint range: within the stroke and a margin around it. */
static int32_t egrfw_ctrl_check_setpoint(const egrfw_ctrl_cfg_t *cfg)
{
    if (!(cfg->setpoint_min_pct >= -10.0f)) {
        return EGRFW_BAD(egrfw_ctrl_cfg_t, setpoint_min_pct);
    }
    if (!(cfg->setpoint_min_pct < cfg->setpoint_max_pct && cfg->setpoint_max_pct <= 110.0f)) {
        return EGRFW_BAD(egrfw_ctrl_cfg_t, setpoint_max_pct);
    }
    return EGRFW_OK;
}

/* The fields of the top level alone, and the tables one block reads from another's config. */
static int32_t egrfw_ctrl_check(const egrfw_ctrl_cfg_t *cfg)
{
    int32_t r = egrfw_check_ranges(cfg, ctrl_ranges, EGRFW_NROWS(ctrl_ranges));
    if (r == EGRFW_OK && !EGRFW_ETB_PID && cfg->mode == EGRFW_MODE_ETB_PID) {
        r = EGRFW_BAD(egrfw_ctrl_cfg_t, mode);  /* not in this build */
    }
    if (r == EGRFW_OK && cfg->adc_at_0pct == cfg->adc_at_100pct) {
        r = EGRFW_BAD(egrfw_ctrl_cfg_t, adc_at_100pct);
    }
    if (r == EGRFW_OK) {
        r = egrfw_ctrl_check_setpoint(cfg);
    }
    if (r == EGRFW_OK && (cfg->diag_phase >= cfg->pos_divider || (cfg->diag_phase == 0u && cfg->pos_divider > 1u))) {
        r = EGRFW_BAD(egrfw_ctrl_cfg_t, diag_phase);
    }
    if (r == EGRFW_OK && cfg->cascade.ff_enable) {
        r = EGRFW_IN(egrfw_ctrl_cfg_t, proposed.ff_open, egrfw_table_check(&cfg->proposed.ff_open));
    }
    return r;
}

/* The limits against the current loop's (the one current limit of every mode) and the supply's. */
static int32_t egrfw_ctrl_check_limits(const egrfw_ctrl_cfg_t *cfg)
{
    const float i_max = cfg->current_loop.i_max_A;
    if (!(cfg->i_range_A > i_max)) {
        return EGRFW_BAD(egrfw_ctrl_cfg_t, i_range_A);
    }
    if (!(cfg->open_hold_A <= i_max)) {
        return EGRFW_BAD(egrfw_ctrl_cfg_t, open_hold_A);
    }
    if (!(cfg->vbat_range_V >= cfg->diag.supply.over_V)) {
        return EGRFW_BAD(egrfw_ctrl_cfg_t, vbat_range_V);
    }
    return EGRFW_OK;
}

/* Every controller's period is the position task's, the pulse sequencer's the tick's. */
static int32_t egrfw_ctrl_check_timing(const egrfw_ctrl_cfg_t *cfg)
{
    const float pos_ts = (float)cfg->pos_divider * cfg->current_loop.ts_s;
    if (!egrfw_ts_match(cfg->cascade.ts_s, pos_ts)) {
        return EGRFW_BAD(egrfw_ctrl_cfg_t, cascade.ts_s);
    }
    if (!egrfw_ts_match(cfg->proposed.ts_s, pos_ts)) {
        return EGRFW_BAD(egrfw_ctrl_cfg_t, proposed.ts_s);
    }
    if (!egrfw_ts_match(cfg->precision.hw.ts_s, pos_ts)) {
        return EGRFW_BAD(egrfw_ctrl_cfg_t, precision.hw.ts_s);
    }
    if (!egrfw_ts_match(cfg->precision.hw.fast_ts_s, cfg->current_loop.ts_s)) {
        return EGRFW_BAD(egrfw_ctrl_cfg_t, precision.hw.fast_ts_s);
    }
    if (EGRFW_ETB_PID && !egrfw_ts_match(cfg->etb.ts_s, (float)cfg->etb.divider * pos_ts)) {
        return EGRFW_BAD(egrfw_ctrl_cfg_t, etb.ts_s);
    }
    if (EGRFW_ETB_PID && !egrfw_ts_match(cfg->etb.clamp_ts_s, cfg->current_loop.ts_s)) {
        return EGRFW_BAD(egrfw_ctrl_cfg_t, etb.clamp_ts_s);
    }
    return EGRFW_OK;
}

static int32_t egrfw_ctrl_init_blocks(egrfw_ctrl_t *c, const egrfw_ctrl_cfg_t *cfg)
{
    int32_t r = EGRFW_IN(egrfw_ctrl_cfg_t, current_loop, egrfw_current_loop_init(&c->cl, &cfg->current_loop));
    if (r == EGRFW_OK) {
        r = EGRFW_IN(egrfw_ctrl_cfg_t, cascade, egrfw_cascade_init(&c->cas, &cfg->cascade));
    }
    if (r == EGRFW_OK) {
        r = EGRFW_IN(egrfw_ctrl_cfg_t, proposed, egrfw_proposed_init(&c->prop, &cfg->proposed));
    }
    if (r == EGRFW_OK) {
        r = EGRFW_IN(egrfw_ctrl_cfg_t, precision, egrfw_precision_init(&c->prec, &cfg->precision));
    }
    if (r == EGRFW_OK && EGRFW_ETB_PID) {
        r = EGRFW_IN(egrfw_ctrl_cfg_t, etb, egrfw_etb_pid_init(&c->etb, &cfg->etb));
    }
    if (r == EGRFW_OK) {
        const float ts = cfg->current_loop.ts_s;
        r = EGRFW_IN(egrfw_ctrl_cfg_t, diag,
                     egrfw_diag_init(&c->diag, &cfg->diag, cfg->current_loop.i_max_A, ts, (float)cfg->pos_divider * ts));
    }
    return r;
}

/* The supervisor's frame parts (egrfw_diag_obs_t.parts), one a tick in this order from the
 * frame's diag_phase tick on, wrapping round the frame past the position task's tick: the
 * supply and the thermal models (and the frame's observation, at diag_phase: the supply
 * judged in the tick it always was, so the suspension's timing stays), the position sensor,
 * the end stops, the performance monitors, a free tick, the electrical step, the sticking
 * monitor's spring current (the controller's own part) (the default frame: ticks 5, 6, 7,
 * 8, -, 1, 2; 3 and 4 free). No tick carries two parts, or a part and the position task, or
 * the position task and the reporting of a part's results; all in the diag_phase tick when
 * the frame is too short for that. One more part: one more row. */
#define EGRFW_CTRL_PART_SPRING 0x80u  /* not the supervisor's: the spring current for its sticking monitor */
static const uint8_t egrfw_ctrl_diag_parts[] = {
    EGRFW_DIAG_PART_SUPPLY | EGRFW_DIAG_PART_THERMAL,
    EGRFW_DIAG_PART_SENSORS,
    EGRFW_DIAG_PART_STOPS,
    EGRFW_DIAG_PART_PERF,
    0u,
    EGRFW_DIAG_PART_ELEC,
    EGRFW_CTRL_PART_SPRING,
};
#define EGRFW_CTRL_DIAG_NPARTS ((uint8_t)EGRFW_NROWS(egrfw_ctrl_diag_parts))

/* The supervisor's parts of the frame's tick n. */
static uint8_t egrfw_ctrl_diag_parts_at(const egrfw_ctrl_t *c, uint8_t n)
{
    const uint8_t p = c->cfg->diag_phase;
    const uint8_t div = c->cfg->pos_divider;
    uint8_t i;
    if (div <= EGRFW_CTRL_DIAG_NPARTS) {
        return (n == p) ? (uint8_t)(EGRFW_DIAG_PARTS | EGRFW_CTRL_PART_SPRING) : 0u;
    }
    if (n == 0u) {
        return 0u;  /* the position task's */
    }
    i = (uint8_t)((n >= p) ? (uint32_t)n - p : (uint32_t)n + div - 1u - p);  /* the ticks from diag_phase on, tick 0 left out */
    return (i < EGRFW_CTRL_DIAG_NPARTS) ? egrfw_ctrl_diag_parts[i] : 0u;
}

int32_t egrfw_ctrl_init(egrfw_ctrl_t *c, const egrfw_ctrl_cfg_t *cfg)
{
    int32_t r = egrfw_ctrl_check(cfg);
    uint8_t n;
    if (r == EGRFW_OK) {
        r = egrfw_ctrl_init_blocks(c, cfg);
    }
    if (r == EGRFW_OK) {
        r = egrfw_ctrl_check_timing(cfg);
    }
    if (r == EGRFW_OK) {
        r = egrfw_ctrl_check_limits(cfg);
    }
    if (r != EGRFW_OK) {
        return r;
    }
    c->cfg = cfg;
    for (n = 0u; n < EGRFW_CTRL_FRAME_N; n++) {
        c->diag_parts[n] = egrfw_ctrl_diag_parts_at(c, n);
    }
    c->pct_per_count = egrfw_adc_pct_per_count(cfg->adc_at_0pct, cfg->adc_at_100pct);
    c->pulse_L_per_ts = cfg->precision.hw.L_H / cfg->precision.hw.fast_ts_s;
    egrfw_ctrl_reset(c);
    return EGRFW_OK;
}

/* The position task's telemetry (after the task, and after a reset of the loops). */
static void egrfw_ctrl_publish_task(egrfw_ctrl_t *c, uint8_t all)
{
    c->tlm.i_ref_pos_A = c->i_ref_pos_A;
    c->tlm.ff_A = c->ff_A;
    if (all || c->mode == EGRFW_MODE_PRECISION) {
        egrfw_precision_publish(&c->prec, &c->tlm);
    }
    if (all || c->mode == EGRFW_MODE_ETB_PID) {
        egrfw_etb_pid_publish(EGRFW_ETB_PID ? &c->etb : NULL, &c->tlm);  /* NULL: not built, zeros */
    }
}

/* Every tick's telemetry; the setpoint, the position and the mode are written where they change. */
static void egrfw_ctrl_publish(egrfw_ctrl_t *c, float i_ref_A, const egrfw_outputs_t *out)
{
    const egrfw_diag_t *d = &c->diag;
    c->tlm.current_ref_A = i_ref_A;
    c->tlm.duty = out->duty;
    c->tlm.flags = c->flags;
    c->tlm.enable = out->enable;
    c->tlm.reaction = d->out.reaction;
    c->tlm.i_lim_A = d->out.i_lim_A;
    c->tlm.dtc_failed = d->fail_now;
    c->tlm.t_winding_C = d->winding.t_C;
    c->tlm.t_bridge_C = d->bridge.t_C;
}

/* Transient state of every loop; what precision learned stays. */
static void egrfw_ctrl_reset_loops(egrfw_ctrl_t *c)
{
    egrfw_current_loop_reset(&c->cl);
    egrfw_cascade_reset(&c->cas);
    egrfw_proposed_reset(&c->prop);
    egrfw_precision_reset(&c->prec);
    if (EGRFW_ETB_PID) {
        egrfw_etb_pid_reset(&c->etb);
    }
    c->i_ref_pos_A = 0.0f;
    c->ff_A = 0.0f;
    c->duty = 0.0f;
    c->stop = EGRFW_STOP_NONE;
    egrfw_ctrl_publish_task(c, 1u);
    c->loops_fresh = 1u;
}

void egrfw_ctrl_reset(egrfw_ctrl_t *c)
{
    const egrfw_outputs_t off = {0.0f, 0u};
    egrfw_diag_reset(&c->diag);
    egrfw_ctrl_reset_loops(c);
    c->mode = c->cfg->mode;
    c->pos_pct = 0.0f;
    c->pos_adc = c->cfg->adc_at_0pct;
    c->setpoint_pct = egrfw_clampf(0.0f, c->cfg->setpoint_min_pct, c->cfg->setpoint_max_pct);
    c->i_ref_ext_A = 0.0f;
    c->i_lim_A = c->cfg->current_loop.i_max_A;
    c->flags = 0u;
    c->tick = 0u;
    c->pos_task_count = 0u;
    c->div_count = 0u;
    c->enabled = 0u;
    c->suspended = 0u;
    c->sp_invalid = 0u;
    c->guard_bad = 0u;
    c->spring_A = 0.0f;
    c->tlm.ki_eff = egrfw_proposed_ki_eff(&c->prop);
    c->tlm.in_band = 0u;
    c->tlm.setpoint_fw_pct = c->setpoint_pct;
    c->tlm.pos_fw_pct = c->pos_pct;
    c->tlm.mode = c->mode;
    c->tlm.dtc_confirmed = c->diag.confirmed;
    egrfw_ctrl_publish(c, 0.0f, &off);
}

int egrfw_ctrl_set_mode(egrfw_ctrl_t *c, uint8_t mode)
{
    if (mode >= EGRFW_MODE_COUNT || (!EGRFW_ETB_PID && mode == EGRFW_MODE_ETB_PID)) {
        return EGRFW_ERR_MODE;
    }
    if (mode != c->mode) {
        egrfw_ctrl_reset_loops(c);
        c->mode = mode;
        c->tlm.mode = mode;
    }
    return EGRFW_OK;
}

void egrfw_ctrl_set_setpoint(egrfw_ctrl_t *c, float pct)
{
    const egrfw_ctrl_cfg_t *k = c->cfg;
    if (!egrfw_isfinite(pct)) {
        c->flags |= (uint32_t)EGRFW_FLAG_SETPOINT_INVALID;
        c->sp_invalid = 1u;
        return;
    }
    c->sp_invalid = 0u;
    if (pct < k->setpoint_min_pct || pct > k->setpoint_max_pct) {
        c->flags |= (uint32_t)EGRFW_FLAG_SETPOINT_CLAMPED;
        pct = egrfw_clampf(pct, k->setpoint_min_pct, k->setpoint_max_pct);
    }
    c->setpoint_pct = pct;
    c->tlm.setpoint_fw_pct = pct;
}

void egrfw_ctrl_set_current_ref(egrfw_ctrl_t *c, float amps)
{
    const float imax = c->cfg->current_loop.i_max_A;
    if (!egrfw_isfinite(amps)) {
        c->flags |= (uint32_t)EGRFW_FLAG_CURRENT_REF_INVALID;
        return;
    }
    if (amps < -imax || amps > imax) {
        c->flags |= (uint32_t)EGRFW_FLAG_CURRENT_REF_CLAMPED;
        amps = egrfw_clampf(amps, -imax, imax);
    }
    c->i_ref_ext_A = amps;
}

void egrfw_ctrl_clear_flags(egrfw_ctrl_t *c, uint32_t mask)
{
    c->flags &= ~mask;
}

uint8_t egrfw_ctrl_reads_position(const egrfw_ctrl_t *c)
{
    return (uint8_t)(c->div_count == 0u);
}

/* a quiet NaN (no libm) */
static float egrfw_ctrl_nan(void)
{
    union {
        uint32_t u;
        float f;
    } n;
    n.u = 0x7FC00000u;
    return n.f;
}

/* A measured sample for the monitors, of a tick with an implausible input: within [lo, hi];
 * NaN if not finite. */
static float egrfw_ctrl_sample(float x, float lo, float hi)
{
    return egrfw_isfinite(x) ? egrfw_clampf(x, lo, hi) : egrfw_ctrl_nan();
}

/* lo <= x <= hi; NaN and, as the bounds are finite, +-inf fail */
static uint8_t egrfw_ctrl_within(float x, float lo, float hi)
{
    return (uint8_t)(x >= lo && x <= hi);
}

/* The inputs against their plausible ranges, into the flags. Returns the failing flags (0: usable). */
static uint32_t egrfw_ctrl_check_inputs(egrfw_ctrl_t *c, const egrfw_inputs_t *in)
{
    const egrfw_ctrl_cfg_t *k = c->cfg;
    uint32_t now = 0u;
    if (!egrfw_ctrl_within(in->current_A, -k->i_range_A, k->i_range_A)) {
        now |= (uint32_t)EGRFW_FLAG_CURRENT_INVALID;
    }
    if (!egrfw_ctrl_within(in->vbat_V, 0.0f, k->vbat_range_V)) {
        now |= (uint32_t)EGRFW_FLAG_VBAT_INVALID;
    }
    if (c->mode == EGRFW_MODE_CONVENTIONAL && (!in->speed_valid || !egrfw_isfinite(in->speed_radps))) {
        now |= (uint32_t)EGRFW_FLAG_SPEED_INVALID;
    }
    if (now != 0u) {
        c->flags |= now;
    }
    return now;
}

/* 1 if a state the output depends on is not finite (a NaN that got past the checks; the
 * last duty is finite: the guard passed it, or it is 0) */
static uint8_t egrfw_ctrl_state_bad(const egrfw_ctrl_t *c)
{
    return (uint8_t)(!egrfw_isfinite(c->i_ref_pos_A) || !egrfw_isfinite(egrfw_current_loop_integ(&c->cl)));
}

/* The supervisor's observation of this tick; its frame parts as scheduled. */
static void egrfw_ctrl_diagnose(egrfw_ctrl_t *c, const egrfw_inputs_t *in, uint32_t bad)
{
    const egrfw_ctrl_cfg_t *k = c->cfg;
    egrfw_diag_obs_t o;
    /* perf: the 20 kHz tick looks its parts up (the frame's first EGRFW_CTRL_FRAME_N ticks) */
    const uint8_t parts = (c->div_count < EGRFW_CTRL_FRAME_N) ? c->diag_parts[c->div_count]
                                                              : egrfw_ctrl_diag_parts_at(c, c->div_count);
    o.parts = (uint8_t)(parts & EGRFW_DIAG_PARTS);
    if (bad == 0u) {
        o.i_meas_A = in->current_A;
        o.vbat_V = in->vbat_V;
    } else {
        /* the guard acted on an implausible sample; the monitors see it at the edge of the
         * plausible range (an over-current, an over-voltage), a non-finite one as no sample */
        o.i_meas_A = egrfw_ctrl_sample(in->current_A, -k->i_range_A, k->i_range_A);
        o.vbat_V = egrfw_ctrl_sample(in->vbat_V, 0.0f, k->vbat_range_V);
    }
    o.v_applied_V = c->enabled ? c->duty * o.vbat_V : 0.0f;
    o.i_ref_A = egrfw_current_loop_ref(&c->cl);
    o.setpoint_pct = c->setpoint_pct;
    o.pos_pct = c->pos_pct;
    /* the elastic spring at the frame's position: midway between the opening and closing
     * curves (friction both ways), for the sticking monitor in its part of the frame */
    if ((parts & EGRFW_CTRL_PART_SPRING) != 0u) {
        c->spring_A = 0.5f * (egrfw_table_eval(&k->precision.ff_open, c->pos_pct) +
                              egrfw_table_eval(&k->precision.ff_close, c->pos_pct));
    }
    o.spring_A = c->spring_A;
    o.pos_adc = c->pos_adc;
    o.bridge_on = c->enabled;
    o.active = (uint8_t)(c->mode >= EGRFW_MODE_CONVENTIONAL);
    /* the bench speed sensor missing (conventional mode) is no internal fault: the bridge is
     * off; a non-finite state: the output guard found one in the last tick */
    o.nonfinite = (uint8_t)((bad & ~(uint32_t)EGRFW_FLAG_SPEED_INVALID) != 0u || c->guard_bad);
    o.setpoint_invalid = c->sp_invalid;
    egrfw_diag_step(&c->diag, &o);
    if ((o.parts & EGRFW_DIAG_PART_PERF) != 0u) {
        c->tlm.dtc_confirmed = c->diag.confirmed;  /* as of the frame's position parts */
    }
    if ((c->diag.latched & EGRFW_DIAG_POS_BITS) != 0u) {
        c->flags |= (uint32_t)EGRFW_FLAG_POS_SENSOR_FAULT;
    }
}

/* The setpoint the position controllers follow: the cleaning routine's while it runs. */
static float egrfw_ctrl_setpoint(const egrfw_ctrl_t *c)
{
    return c->diag.out.clean_active ? c->diag.out.setpoint_pct : c->setpoint_pct;
}

/* A stop's reading: the learned one, else the calibration's (adc_cal); *at: the reading of
 * the frame is within the learning's band of it. */
static float egrfw_ctrl_stop_adc(const egrfw_ctrl_t *c, float learned, uint8_t valid, uint16_t adc_cal, uint8_t *at)
{
    const float stop = valid ? learned : (float)adc_cal;
    *at = (uint8_t)(egrfw_absf((float)c->pos_adc - stop) <= (float)c->cfg->diag.stop.band_counts);
    return stop;
}

/* End stops: a setpoint on or beyond a stop (learned, else calibrated) with the valve at
 * it. EGRFW_STOP_*. */
static uint8_t egrfw_ctrl_end_stop(const egrfw_ctrl_t *c, float sp)
{
    const egrfw_ctrl_cfg_t *k = c->cfg;
    const egrfw_endstop_nvm_t *l = &c->diag.stop.learned;
    const float a0 = (float)k->adc_at_0pct;
    uint8_t at;
    float stop = egrfw_ctrl_stop_adc(c, l->closed_adc, l->closed_valid, k->adc_at_0pct, &at);
    if (at && sp <= (stop - a0) * c->pct_per_count + k->stop_band_pct) {
        return EGRFW_STOP_CLOSED;
    }
    stop = egrfw_ctrl_stop_adc(c, l->open_adc, l->open_valid, k->adc_at_100pct, &at);
    if (at && sp >= (stop - a0) * c->pct_per_count - k->stop_band_pct) {
        return EGRFW_STOP_OPEN;
    }
    return EGRFW_STOP_NONE;
}

/* The active position controller's current reference. */
static void egrfw_ctrl_controller(egrfw_ctrl_t *c, const egrfw_inputs_t *in, float sp)
{
    if (c->mode == EGRFW_MODE_CONVENTIONAL) {
        /* the cascade's spring feed-forward is the proposed block's opening table */
        c->ff_A = c->cfg->cascade.ff_enable ? egrfw_table_eval(&c->cfg->proposed.ff_open, sp) : 0.0f;
        c->i_ref_pos_A = egrfw_cascade_step(&c->cas, sp, c->pos_pct, in->speed_radps, c->ff_A);
    } else if (c->mode == EGRFW_MODE_PRECISION) {
        egrfw_precision_sense(&c->prec, in->current_A);
        c->i_ref_pos_A = egrfw_precision_step(&c->prec, sp, c->pos_pct);
        egrfw_diag_drift(&c->diag, egrfw_precision_drift(&c->prec));
        c->ff_A = egrfw_precision_ff(&c->prec);
        c->tlm.in_band = egrfw_precision_holding(&c->prec);
    } else if (EGRFW_ETB_PID && c->mode == EGRFW_MODE_ETB_PID) {
        /* duty, not current: the bridge takes it through egrfw_etb_pid_clamp every tick */
        (void)egrfw_etb_pid_step(&c->etb, sp, c->pos_pct, in->vbat_V);
    } else {
        c->i_ref_pos_A = egrfw_proposed_step(&c->prop, sp, c->pos_pct);
        c->ff_A = egrfw_proposed_ff(&c->prop);
        c->tlm.ki_eff = egrfw_proposed_ki_eff(&c->prop);
        c->tlm.in_band = egrfw_proposed_in_band(&c->prop);
    }
}

/* The position task: the controller, or the end-stop hold (the controllers start afresh after it). */
static void egrfw_ctrl_position_task(egrfw_ctrl_t *c, const egrfw_inputs_t *in)
{
    const float sp = egrfw_ctrl_setpoint(c);
    const uint8_t stop = egrfw_ctrl_end_stop(c, sp);
    if (stop != c->stop) {
        egrfw_cascade_reset(&c->cas);
        egrfw_proposed_reset(&c->prop);
        egrfw_precision_reset(&c->prec);
        c->stop = stop;
    }
    if (stop == EGRFW_STOP_NONE) {
        egrfw_ctrl_controller(c, in, sp);
    } else {
        c->i_ref_pos_A = (stop == EGRFW_STOP_OPEN) ? c->cfg->open_hold_A : 0.0f;
        c->ff_A = 0.0f;
    }
    c->pos_task_count++;
    egrfw_ctrl_publish_task(c, 0u);
}

/* Precision's pulse through the current limit: the duty that brings the current no further
 * than 1.1 i_lim in the next tick (R i + L di/dt, the valve at breakaway: no back-EMF). The
 * invariant's bound (i_max + 10 %) and not i_lim itself: a pulse is a short transient whose
 * peak the calibration sets, and a peak cut at i_lim slows the last fraction of a percent
 * (two variants of the 100-variant sweep miss the settling limit). */
static float egrfw_ctrl_pulse_limit(const egrfw_ctrl_t *c, float duty, float i_meas, float vb)
{
    const egrfw_prec_hw_cfg_t *hw = &c->cfg->precision.hw;
    const float lim = 1.1f * c->i_lim_A;
    const float k = c->pulse_L_per_ts;
    const float d_hi = (hw->R_ohm * i_meas + k * (lim - i_meas)) / vb;
    const float d_lo = (hw->R_ohm * i_meas + k * (-lim - i_meas)) / vb;
    return egrfw_clampf(duty, egrfw_maxf(d_lo, -1.0f), egrfw_minf(d_hi, 1.0f));
}

/* The 20 kHz output: precision's pulse when one runs (within the limit), else the current loop. */
static float egrfw_ctrl_current_task(egrfw_ctrl_t *c, const egrfw_inputs_t *in)
{
    const egrfw_diag_out_t *d = &c->diag.out;
    float i_ref = (c->mode == EGRFW_MODE_CURRENT) ? c->i_ref_ext_A : c->i_ref_pos_A;
    float duty = 0.0f;
    if (EGRFW_ETB_PID && c->mode == EGRFW_MODE_ETB_PID && c->stop == EGRFW_STOP_NONE) {
        /* the peer's duty through its own current clamp (the supervisor's derating does not reach it) */
        duty = egrfw_etb_pid_clamp(&c->etb, in->current_A, in->vbat_V);
        c->tlm.etb_limiting = c->etb.limiting;
        return duty;
    }
    if (d->reaction == EGRFW_REACT_RETRY && c->mode != EGRFW_MODE_CURRENT) {
        i_ref = d->i_override_A;
    }
    i_ref = egrfw_clampf(i_ref, -c->i_lim_A, c->i_lim_A);
    if (c->mode == EGRFW_MODE_PRECISION && c->stop == EGRFW_STOP_NONE) {
        const float vb = egrfw_current_loop_supply(&c->cl, in->vbat_V);
        if (egrfw_precision_emf_running(&c->prec)) {
            /* the observed back-EMF change: a voltage feed-forward into the current PI */
            egrfw_current_loop_feed(&c->cl, egrfw_precision_emf(&c->prec, in->current_A, c->duty * in->vbat_V));
        }
        if (egrfw_precision_fast(&c->prec, vb, &duty)) {
            return egrfw_ctrl_pulse_limit(c, duty, in->current_A, vb);  /* calibrated pulse */
        }
    }
    return egrfw_current_loop_step(&c->cl, i_ref, in->current_A, in->vbat_V);
}

/* Bridge off: OFF mode, the supervisor's OFF, a non-finite state. The loops start afresh
 * (what the controllers learned stays). */
static void egrfw_ctrl_off(egrfw_ctrl_t *c, egrfw_outputs_t *out, uint8_t safe)
{
    if (!c->loops_fresh) {  /* perf: the OFF mode's tick; a second reset changes nothing */
        egrfw_ctrl_reset_loops(c);
    }
    if (safe) {
        c->flags |= (uint32_t)EGRFW_FLAG_SAFE_STATE;
    }
    out->duty = 0.0f;
    out->enable = 0u;
}

/* A tick with an implausible input: bridge off, the loops keep their state (one bad sample
 * does not restart them; the supervisor's internal monitor turns a lasting one into OFF). */
static void egrfw_ctrl_skip(egrfw_ctrl_t *c, egrfw_outputs_t *out)
{
    c->flags |= (uint32_t)EGRFW_FLAG_SAFE_STATE;
    c->duty = 0.0f;
    out->duty = 0.0f;
    out->enable = 0u;
}

/* Supply suspension: bridge off, every loop frozen; on resume the current loop and
 * precision's move start afresh (the valve has moved under the spring meanwhile). */
static void egrfw_ctrl_suspend(egrfw_ctrl_t *c, egrfw_outputs_t *out)
{
    c->suspended = 1u;
    c->duty = 0.0f;
    c->flags |= (uint32_t)EGRFW_FLAG_SUSPENDED;
    out->duty = 0.0f;
    out->enable = 0u;
}

static void egrfw_ctrl_resume(egrfw_ctrl_t *c)
{
    egrfw_current_loop_reset(&c->cl);
    egrfw_precision_reset(&c->prec);
    c->suspended = 0u;
}

/* Runs the position and current tasks; the final guard: a finite duty within [-1, 1]. */
static void egrfw_ctrl_run(egrfw_ctrl_t *c, const egrfw_inputs_t *in, egrfw_outputs_t *out, uint8_t read_pos)
{
    float duty;
    c->loops_fresh = 0u;
    if (c->suspended) {
        egrfw_ctrl_resume(c);
    }
    if (read_pos && c->mode != EGRFW_MODE_CURRENT) {
        egrfw_ctrl_position_task(c, in);
    }
    duty = egrfw_ctrl_current_task(c, in);
    if (!(duty >= -1.0f && duty <= 1.0f) || egrfw_ctrl_state_bad(c)) {
        c->flags |= (uint32_t)EGRFW_FLAG_STATE_INVALID;
        c->guard_bad = 1u;  /* the internal monitor's, in the next tick */
        egrfw_ctrl_off(c, out, 1u);
        return;
    }
    c->duty = duty;
    out->duty = duty;
    out->enable = 1u;
}

/* The position reading of the frame, scaled (telemetry: as read); the controllers take it
 * when within the sensor's range (else the last good one stays, the supervisor judges the sensor). */
static void egrfw_ctrl_read_position(egrfw_ctrl_t *c, uint16_t adc)
{
    const float pct = egrfw_adc_to_pct(adc, c->cfg->adc_at_0pct, c->pct_per_count);
    c->pos_adc = adc;
    c->tlm.pos_fw_pct = pct;
    if (adc >= c->cfg->diag.pos.adc_min && adc <= c->cfg->diag.pos.adc_max) {
        c->pos_pct = pct;
    }
}

void egrfw_ctrl_step(egrfw_ctrl_t *c, const egrfw_inputs_t *in, egrfw_outputs_t *out)
{
    /* the position is read (scaled and range-checked) on the position task's ticks only */
    const uint8_t read_pos = egrfw_ctrl_reads_position(c);
    uint32_t bad;
    uint8_t react;

    c->tick++;
    if (read_pos) {
        egrfw_ctrl_read_position(c, in->pos_adc);
    }
    bad = egrfw_ctrl_check_inputs(c, in);
    egrfw_ctrl_diagnose(c, in, bad);
    c->guard_bad = 0u;
    react = c->diag.out.reaction;
    c->i_lim_A = c->diag.out.i_lim_A;
    c->flags &= ~(uint32_t)(EGRFW_FLAG_SAFE_STATE | EGRFW_FLAG_SUSPENDED);
    if (react == EGRFW_REACT_OFF || c->mode == EGRFW_MODE_OFF) {
        egrfw_ctrl_off(c, out, (uint8_t)(react == EGRFW_REACT_OFF || bad != 0u));
    } else if (bad != 0u) {
        egrfw_ctrl_skip(c, out);
    } else if (react == EGRFW_REACT_SUSPEND) {
        egrfw_ctrl_suspend(c, out);
    } else {
        egrfw_ctrl_run(c, in, out, read_pos);
    }
    c->div_count++;
    if (c->div_count >= c->cfg->pos_divider) {
        c->div_count = 0u;
    }
    c->enabled = out->enable;
    egrfw_ctrl_publish(c, out->enable ? egrfw_current_loop_ref(&c->cl) : 0.0f, out);
}

void egrfw_ctrl_forget(egrfw_ctrl_t *c)
{
    egrfw_precision_forget(&c->prec);
    egrfw_precision_publish(&c->prec, &c->tlm);
}

void egrfw_ctrl_save(const egrfw_ctrl_t *c, egrfw_nvm_t *nvm)
{
    egrfw_precision_save(&c->prec, &nvm->precision);
    egrfw_diag_save(&c->diag, &nvm->diag);
}

int32_t egrfw_ctrl_restore(egrfw_ctrl_t *c, const egrfw_nvm_t *nvm)
{
    int32_t r = EGRFW_IN(egrfw_nvm_t, precision, egrfw_precision_restore(&c->prec, &nvm->precision));
    const int32_t rd = EGRFW_IN(egrfw_nvm_t, diag, egrfw_diag_restore(&c->diag, &nvm->diag));
    egrfw_precision_publish(&c->prec, &c->tlm);
    c->tlm.dtc_confirmed = c->diag.confirmed;
    if (r == EGRFW_OK) {
        r = rd;
    }
    return r;
}

const egrfw_dtc_entry_t *egrfw_ctrl_dtc(const egrfw_ctrl_t *c, uint8_t id)
{
    return (id < EGRFW_DTC_COUNT) ? &c->diag.dtc.mem.entry[id] : NULL;
}

void egrfw_ctrl_clear_dtc(egrfw_ctrl_t *c, uint8_t id)
{
    egrfw_diag_clear(&c->diag, id);
    c->tlm.dtc_confirmed = c->diag.confirmed;
    if ((c->diag.latched & EGRFW_DIAG_POS_BITS) == 0u) {
        c->flags &= ~(uint32_t)EGRFW_FLAG_POS_SENSOR_FAULT;
    }
}

void egrfw_ctrl_new_cycle(egrfw_ctrl_t *c, uint8_t warmup)
{
    egrfw_diag_new_cycle(&c->diag, warmup);
    c->tlm.dtc_confirmed = c->diag.confirmed;
    c->flags &= ~(uint32_t)EGRFW_FLAG_POS_SENSOR_FAULT;
}

const egrfw_telemetry_t *egrfw_ctrl_telemetry(const egrfw_ctrl_t *c)
{
    return &c->tlm;
}
