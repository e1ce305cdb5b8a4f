#include "egrfw/ident.h"
#include "egrfw_check.h"
#include "egrfw_util.h"

#define IDENT_RPM_TO_RADPS 0.104719755f

static const float ident_default_speeds[] = {10.0f, 12.0f, 14.0f, 15.0f, 16.0f, 17.0f, 18.0f, 19.0f,
                                             20.0f, 21.0f, 22.0f, 24.0f, 27.0f, 30.0f, 40.0f, 60.0f,
                                             100.0f, 200.0f, 300.0f};
static const float ident_default_static[] = {10.0f, 20.0f, 30.0f, 40.0f, 50.0f, 60.0f, 70.0f, 80.0f, 90.0f};

void egrfw_ident_cfg_default(egrfw_ident_cfg_t *cfg)
{
    uint8_t k;
    const float wc = 2.0f * 3.14159265f * 500.0f;
    const float wr = 2.0f * 3.14159265f * 50.0f;
    cfg->current_loop.kp_V_per_A = 1.0e-4f * wc;
    cfg->current_loop.ki_V_per_As = 0.10f * wc;
    cfg->current_loop.ts_s = 50.0e-6f;
    cfg->current_loop.i_max_A = 20.0f;
    cfg->current_loop.vbat_min_V = 6.0f;
    cfg->current_loop.over_A = 2.0f;
    cfg->current_loop.over_unwind = 0.25f;
    cfg->ramp_loop = cfg->current_loop;
    cfg->ramp_loop.kp_V_per_A = 1.0e-4f * wr;
    cfg->ramp_loop.ki_V_per_As = 0.10f * wr;
    cfg->kp_spd_A_per_radps = 1.0f;
    cfg->ki_spd_A_per_rad = 60.0f;
    cfg->adc_at_0pct = 12u;
    cfg->adc_at_100pct = 1012u;
    cfg->adc_valid_min = 2u;
    cfg->adc_valid_max = 1022u;
    cfg->procedures = EGRFW_IDENT_DO_ALL;
    cfg->n_speeds = (uint8_t)(sizeof ident_default_speeds / sizeof ident_default_speeds[0]);
    for (k = 0u; k < EGRFW_IDENT_SPEEDS_MAX; k++) {
        cfg->speeds_rpm[k] = (k < cfg->n_speeds) ? ident_default_speeds[k] : 0.0f;
    }
    cfg->sweep_lo_pct = 30.0f;
    cfg->sweep_hi_pct = 70.0f;
    cfg->avg_lo_pct = 40.0f;
    cfg->avg_hi_pct = 60.0f;
    cfg->spring_rpm = 0.0f;
    cfg->spring_lo_pct = 2.0f;
    cfg->spring_hi_pct = 98.0f;
    cfg->viscous_lo_rpm = 100.0f;
    cfg->viscous_hi_rpm = 300.0f;
    cfg->viscous_repeats = 3u;
    cfg->viscous_lo_pct = 5.0f;
    cfg->viscous_hi_pct = 95.0f;
    cfg->n_static = (uint8_t)(sizeof ident_default_static / sizeof ident_default_static[0]);
    for (k = 0u; k < EGRFW_IDENT_POS_MAX; k++) {
        cfg->static_pct[k] = (k < cfg->n_static) ? ident_default_static[k] : 0.0f;
    }
    cfg->transit_rpm = 40.0f;
    cfg->settle_s = 0.05f;
    cfg->ramp_A_per_s = 20.0f;
    cfg->break_pct = 0.5f;
    cfg->brake_s = 0.05f;
    cfg->motion_timeout_s = 1.0f;
    cfg->motion_min_pct = 0.3f;
    cfg->pos_min_pct = 1.0f;
    cfg->pos_max_pct = 99.0f;
    cfg->stop_margin_pct = 0.5f;
}

#define ID_OFF(f) ((uint16_t)offsetof(egrfw_ident_cfg_t, f))
/* the ranged fields lie in 56..311: the rows count from the first (a row's offset is a byte) */
#define ID_BASE ID_OFF(kp_spd_A_per_radps)
#define ID_ROW(f) (ID_OFF(f) - ID_BASE)

static const egrfw_range_t ident_ranges[] = {
    {ID_ROW(kp_spd_A_per_radps), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {ID_ROW(ki_spd_A_per_rad), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {ID_ROW(n_speeds), EGRFW_U8, 1u, EGRFW_IDENT_SPEEDS_MAX},
    {ID_ROW(n_static), EGRFW_U8, 1u, EGRFW_IDENT_POS_MAX},
    {ID_ROW(pos_min_pct), 0u, EGRFW_V_0, EGRFW_V_100},
    {ID_ROW(pos_max_pct), 0u, EGRFW_V_0, EGRFW_V_100},
    {ID_ROW(sweep_lo_pct), 0u, EGRFW_V_0, EGRFW_V_100},
    {ID_ROW(sweep_hi_pct), 0u, EGRFW_V_0, EGRFW_V_100},
    {ID_ROW(spring_lo_pct), 0u, EGRFW_V_0, EGRFW_V_100},
    {ID_ROW(spring_hi_pct), 0u, EGRFW_V_0, EGRFW_V_100},
    {ID_ROW(viscous_lo_pct), 0u, EGRFW_V_0, EGRFW_V_100},
    {ID_ROW(viscous_hi_pct), 0u, EGRFW_V_0, EGRFW_V_100},
    {ID_ROW(avg_lo_pct), 0u, EGRFW_V_0, EGRFW_V_100},
    {ID_ROW(avg_hi_pct), 0u, EGRFW_V_0, EGRFW_V_100},
    {ID_ROW(spring_rpm), 0u, EGRFW_V_0, EGRFW_V_1E4},
    {ID_ROW(viscous_lo_rpm), 0u, EGRFW_V_0_01, EGRFW_V_1E4},
    {ID_ROW(viscous_hi_rpm), 0u, EGRFW_V_0_01, EGRFW_V_1E4},
    {ID_ROW(transit_rpm), 0u, EGRFW_V_0_01, EGRFW_V_1E4},
    {ID_ROW(settle_s), 0u, EGRFW_V_0, EGRFW_V_100},
    {ID_ROW(ramp_A_per_s), 0u, EGRFW_V_1E_3, EGRFW_V_1E4},
    {ID_ROW(break_pct), 0u, EGRFW_V_1E_3, EGRFW_V_50},
    {ID_ROW(brake_s), 0u, EGRFW_V_0, EGRFW_V_100},
    {ID_ROW(motion_timeout_s), 0u, EGRFW_V_1E_3, EGRFW_V_1E3},
    {ID_ROW(motion_min_pct), 0u, EGRFW_V_0, EGRFW_V_50},
    {ID_ROW(stop_margin_pct), 0u, EGRFW_V_0, EGRFW_V_50},
};

/* Positions that must come in order (each at or above the one before): the passes lie
 * inside [pos_min_pct, pos_max_pct], their ends in order. */
static const uint16_t ident_order[][4] = {
    {ID_OFF(pos_min_pct), ID_OFF(sweep_lo_pct), ID_OFF(sweep_hi_pct), ID_OFF(pos_max_pct)},
    {ID_OFF(pos_min_pct), ID_OFF(spring_lo_pct), ID_OFF(spring_hi_pct), ID_OFF(pos_max_pct)},
    {ID_OFF(pos_min_pct), ID_OFF(viscous_lo_pct), ID_OFF(viscous_hi_pct), ID_OFF(pos_max_pct)},
    {ID_OFF(avg_lo_pct), ID_OFF(avg_hi_pct), ID_OFF(avg_hi_pct), ID_OFF(avg_hi_pct)},
};

static float ident_field(const egrfw_ident_cfg_t *cfg, uint16_t off)
{
    return *(const float *)(const void *)((const uint8_t *)cfg + off);
}

/* EGRFW_OK, or the field of the first pair out of order (the second of the pair). */
static int32_t ident_check_order(const egrfw_ident_cfg_t *cfg)
{
    uint8_t r;
    uint8_t k;
    for (r = 0u; r < (uint8_t)(sizeof ident_order / sizeof ident_order[0]); r++) {
        for (k = 1u; k < 4u; k++) {
            if (!(ident_field(cfg, ident_order[r][k - 1u]) <= ident_field(cfg, ident_order[r][k]))) {
                return (int32_t)(1 + (int32_t)ident_order[r][k]);
            }
        }
    }
    return EGRFW_OK;
}

/* The lists: every speed in 0.01..1e4 rpm, every static position inside the targets' range. */
static int32_t ident_check_lists(const egrfw_ident_cfg_t *cfg)
{
    uint8_t k;
    for (k = 0u; k < cfg->n_speeds; k++) {
        if (!egrfw_in_range(cfg->speeds_rpm[k], 0.01f, 1.0e4f)) {
            return (int32_t)(EGRFW_BAD(egrfw_ident_cfg_t, speeds_rpm) + (int32_t)(k * sizeof(float)));
        }
    }
    for (k = 0u; k < cfg->n_static; k++) {
        if (!egrfw_in_range(cfg->static_pct[k], cfg->pos_min_pct, cfg->pos_max_pct)) {
            return (int32_t)(EGRFW_BAD(egrfw_ident_cfg_t, static_pct) + (int32_t)(k * sizeof(float)));
        }
    }
    return EGRFW_OK;
}

static int32_t ident_check(const egrfw_ident_cfg_t *cfg)
{
    int32_t r = egrfw_check_ranges((const uint8_t *)cfg + ID_BASE, ident_ranges, EGRFW_NROWS(ident_ranges));
    if (r != EGRFW_OK) {
        r += (int32_t)ID_BASE;
    }
    if (r == EGRFW_OK && cfg->adc_at_0pct == cfg->adc_at_100pct) {
        r = EGRFW_BAD(egrfw_ident_cfg_t, adc_at_100pct);
    }
    if (r == EGRFW_OK && !(cfg->adc_valid_min < cfg->adc_valid_max)) {
        r = EGRFW_BAD(egrfw_ident_cfg_t, adc_valid_max);
    }
    if (r == EGRFW_OK) {
        r = ident_check_order(cfg);
    }
    if (r == EGRFW_OK) {
        r = ident_check_lists(cfg);
    }
    return r;
}

int32_t egrfw_ident_init(egrfw_ident_t *id, const egrfw_ident_cfg_t *cfg)
{
    int32_t r = ident_check(cfg);
    if (r == EGRFW_OK) {
        r = EGRFW_IN(egrfw_ident_cfg_t, current_loop, egrfw_current_loop_init(&id->cl, &cfg->current_loop));
    }
    if (r == EGRFW_OK) {
        r = EGRFW_IN(egrfw_ident_cfg_t, ramp_loop, egrfw_current_loop_init(&id->cl_ramp, &cfg->ramp_loop));
    }
    if (r != EGRFW_OK) {
        return r;
    }
    id->cfg = cfg;
    id->pct_per_count = egrfw_adc_pct_per_count(cfg->adc_at_0pct, cfg->adc_at_100pct);
    egrfw_ident_reset(id);
    return EGRFW_OK;
}

static void set_code(egrfw_ident_t *id)
{
    id->code = (uint32_t)id->phase * 10000u + (uint32_t)id->step * 10u + (uint32_t)id->sub;
}

void egrfw_ident_reset(egrfw_ident_t *id)
{
    uint8_t k;
    egrfw_current_loop_reset(&id->cl);
    egrfw_current_loop_reset(&id->cl_ramp);
    egrfw_pi_reset(&id->spd);
    id->phase = EGRFW_IDENT_PH_IDLE;
    id->step = 0u;
    id->sub = EGRFW_IDENT_SUB_TRANSIT;
    id->abort_reason = EGRFW_IDENT_ABORT_NONE;
    id->ramp_active = 0u;
    id->next_close = 0u;
    id->move_up = 1u;
    id->tick = 0u;
    id->sub_ticks = 0u;
    id->pos_pct = 0.0f;
    id->speed_ref_radps = 0.0f;
    id->pass_radps = 0.0f;
    id->target_pct = 0.0f;
    id->i_ref_A = 0.0f;
    id->duty = 0.0f;
    id->watch_pos_pct = 0.0f;
    id->watch_ticks = 0u;
    id->ramp_start_pct = 0.0f;
    id->acc_sum_A = 0.0f;
    id->acc_n = 0u;
    id->open_mean_A = 0.0f;
    for (k = 0u; k < EGRFW_IDENT_SPEEDS_MAX; k++) {
        id->fric_A[k] = 0.0f;
    }
    id->spring_radps = 0.0f;
    set_code(id);
}

static uint32_t ticks_of(const egrfw_ident_t *id, float s)
{
    return (uint32_t)(s / id->cfg->current_loop.ts_s + 0.5f);
}

static void enter(egrfw_ident_t *id, uint8_t sub)
{
    id->sub = sub;
    id->sub_ticks = 0u;
    id->watch_ticks = 0u;
    id->watch_pos_pct = id->pos_pct;
    id->acc_sum_A = 0.0f;
    id->acc_n = 0u;
    set_code(id);
}

/* Speed-controlled move towards target at |w| = radps. */
static void begin_move(egrfw_ident_t *id, uint8_t sub, float target, float radps)
{
    id->target_pct = target;
    id->pass_radps = radps;
    if (sub == EGRFW_IDENT_SUB_PASS_OPEN) {
        id->move_up = 1u;
    } else if (sub == EGRFW_IDENT_SUB_PASS_CLOSE) {
        id->move_up = 0u;
    } else {
        id->move_up = (uint8_t)(target >= id->pos_pct);
    }
    enter(id, sub);
}

static void abort_with(egrfw_ident_t *id, uint8_t reason)
{
    id->phase = EGRFW_IDENT_PH_ABORTED;
    id->abort_reason = reason;
    id->ramp_active = 0u;
    id->speed_ref_radps = 0.0f;
    id->i_ref_A = 0.0f;
    id->sub_ticks = 0u;
    set_code(id);
}

static void finish(egrfw_ident_t *id)
{
    id->phase = EGRFW_IDENT_PH_DONE;
    id->ramp_active = 0u;
    id->speed_ref_radps = 0.0f;
    id->i_ref_A = 0.0f;
    id->sub = EGRFW_IDENT_SUB_TRANSIT;
    id->step = 0u;
    set_code(id);
}

static float radps(float rpm)
{
    return rpm * IDENT_RPM_TO_RADPS;
}

static float viscous_radps(const egrfw_ident_t *id)
{
    return radps(((id->step & 1u) == 0u) ? id->cfg->viscous_lo_rpm : id->cfg->viscous_hi_rpm);
}

static void start_static_step(egrfw_ident_t *id)
{
    id->next_close = 0u;
    begin_move(id, EGRFW_IDENT_SUB_TRANSIT, id->cfg->static_pct[id->step], radps(id->cfg->transit_rpm));
}

/* The spring map's speed: spring_rpm, or the sweep speed with the lowest friction. */
static float spring_speed(const egrfw_ident_t *id)
{
    const egrfw_ident_cfg_t *c = id->cfg;
    uint8_t k;
    uint8_t best = 0u;
    if (c->spring_rpm > 0.0f) {
        return radps(c->spring_rpm);
    }
    if ((c->procedures & EGRFW_IDENT_DO_STRIBECK) != 0u) {
        for (k = 1u; k < c->n_speeds; k++) {
            if (id->fric_A[k] < id->fric_A[best]) {
                best = k;
            }
        }
    }
    return radps(c->speeds_rpm[best]);
}

/* Enters procedure ph if it is enabled: 1, else 0. */
static uint8_t enter_phase(egrfw_ident_t *id, uint8_t ph)
{
    const egrfw_ident_cfg_t *c = id->cfg;
    const uint8_t on = (uint8_t)((c->procedures & (1u << (ph - EGRFW_IDENT_PH_STRIBECK))) != 0u);
    if (!on || (ph == EGRFW_IDENT_PH_VISCOUS && c->viscous_repeats == 0u)) {
        return 0u;
    }
    id->phase = ph;
    if (ph == EGRFW_IDENT_PH_STRIBECK) {
        begin_move(id, EGRFW_IDENT_SUB_PASS_OPEN, c->sweep_hi_pct, radps(c->speeds_rpm[0]));
    } else if (ph == EGRFW_IDENT_PH_SPRING) {
        id->spring_radps = spring_speed(id);
        begin_move(id, EGRFW_IDENT_SUB_TRANSIT, c->spring_lo_pct, id->spring_radps);
    } else if (ph == EGRFW_IDENT_PH_VISCOUS) {
        begin_move(id, EGRFW_IDENT_SUB_PASS_OPEN, c->viscous_hi_pct, viscous_radps(id));
    } else {
        start_static_step(id);
    }
    return 1u;
}

/* Enters the first enabled procedure at or after ph; DONE after the last. */
static void start_phase(egrfw_ident_t *id, uint8_t ph)
{
    id->step = 0u;
    for (; ph <= EGRFW_IDENT_PH_STATIC; ph++) {
        if (enter_phase(id, ph)) {
            return;
        }
    }
    finish(id);
}

void egrfw_ident_start(egrfw_ident_t *id)
{
    egrfw_ident_reset(id);
    start_phase(id, EGRFW_IDENT_PH_STRIBECK);
}

void egrfw_ident_abort(egrfw_ident_t *id)
{
    if (!egrfw_ident_finished(id)) {
        abort_with(id, EGRFW_IDENT_ABORT_USER);
    }
}

uint8_t egrfw_ident_finished(const egrfw_ident_t *id)
{
    return (uint8_t)(id->phase == EGRFW_IDENT_PH_DONE || id->phase == EGRFW_IDENT_PH_ABORTED);
}

static uint8_t running(const egrfw_ident_t *id)
{
    return (uint8_t)(!egrfw_ident_finished(id) && id->phase != EGRFW_IDENT_PH_IDLE);
}

static float pass_mean(const egrfw_ident_t *id)
{
    return (id->acc_n > 0u) ? id->acc_sum_A / (float)id->acc_n : 0.0f;
}

/* STRIBECK: an opening then a closing pass per speed; the friction estimate from the pair. */
static void stribeck_done(egrfw_ident_t *id)
{
    const egrfw_ident_cfg_t *c = id->cfg;
    if (id->sub == EGRFW_IDENT_SUB_PASS_OPEN) {
        id->open_mean_A = pass_mean(id);
        begin_move(id, EGRFW_IDENT_SUB_PASS_CLOSE, c->sweep_lo_pct, id->pass_radps);
        return;
    }
    id->fric_A[id->step] = 0.5f * (id->open_mean_A - pass_mean(id));
    if ((uint16_t)(id->step + 1u) < c->n_speeds) {
        id->step++;
        begin_move(id, EGRFW_IDENT_SUB_PASS_OPEN, c->sweep_hi_pct, radps(c->speeds_rpm[id->step]));
    } else {
        start_phase(id, EGRFW_IDENT_PH_SPRING);
    }
}

/* SPRING: transit to the low end, one opening and one closing pass. */
static void spring_done(egrfw_ident_t *id)
{
    const egrfw_ident_cfg_t *c = id->cfg;
    if (id->sub == EGRFW_IDENT_SUB_TRANSIT) {
        begin_move(id, EGRFW_IDENT_SUB_PASS_OPEN, c->spring_hi_pct, id->spring_radps);
    } else if (id->sub == EGRFW_IDENT_SUB_PASS_OPEN) {
        begin_move(id, EGRFW_IDENT_SUB_PASS_CLOSE, c->spring_lo_pct, id->spring_radps);
    } else {
        start_phase(id, EGRFW_IDENT_PH_VISCOUS);
    }
}

/* VISCOUS: viscous_repeats pass pairs, alternating between the two speeds. */
static void viscous_done(egrfw_ident_t *id)
{
    const egrfw_ident_cfg_t *c = id->cfg;
    if (id->sub == EGRFW_IDENT_SUB_PASS_OPEN) {
        begin_move(id, EGRFW_IDENT_SUB_PASS_CLOSE, c->viscous_lo_pct, id->pass_radps);
    } else if ((uint16_t)(id->step + 1u) < (uint16_t)(2u * c->viscous_repeats)) {
        id->step++;
        begin_move(id, EGRFW_IDENT_SUB_PASS_OPEN, c->viscous_hi_pct, viscous_radps(id));
    } else {
        start_phase(id, EGRFW_IDENT_PH_STATIC);
    }
}

/* A pass / transit has reached its target: what comes next. */
static void move_done(egrfw_ident_t *id)
{
    switch (id->phase) {
    case EGRFW_IDENT_PH_STRIBECK:
        stribeck_done(id);
        break;
    case EGRFW_IDENT_PH_SPRING:
        spring_done(id);
        break;
    case EGRFW_IDENT_PH_VISCOUS:
        viscous_done(id);
        break;
    default: /* STATIC transit */
        enter(id, EGRFW_IDENT_SUB_SETTLE);
        break;
    }
}

static float speed_pi(egrfw_ident_t *id, float w_meas)
{
    const egrfw_ident_cfg_t *c = id->cfg;
    return egrfw_pi_step(&id->spd, id->speed_ref_radps - w_meas, c->kp_spd_A_per_radps, c->ki_spd_A_per_rad,
                         c->current_loop.ts_s, -c->current_loop.i_max_A, c->current_loop.i_max_A);
}

/* Switch from the ramp loop back to speed control without a bump. */
static void to_speed_control(egrfw_ident_t *id)
{
    const float i_max = id->cfg->current_loop.i_max_A;
    if (id->ramp_active) {
        id->ramp_active = 0u;
        egrfw_pi_set_integ(&id->spd, egrfw_clampf(id->i_ref_A, -i_max, i_max));
        egrfw_current_loop_preset(&id->cl, egrfw_current_loop_integ(&id->cl_ramp));
    }
}

static void begin_ramp(egrfw_ident_t *id, uint8_t sub)
{
    id->ramp_active = 1u;
    id->ramp_start_pct = id->pos_pct;
    egrfw_current_loop_preset(&id->cl_ramp, egrfw_current_loop_voltage(&id->cl));
    enter(id, sub);
}

static uint8_t sensor_fault(const egrfw_ident_t *id, const egrfw_inputs_t *in)
{
    const egrfw_ident_cfg_t *c = id->cfg;
    return (uint8_t)(in->pos_adc < c->adc_valid_min || in->pos_adc > c->adc_valid_max || !in->speed_valid ||
                     !egrfw_isfinite(in->speed_radps) || !egrfw_isfinite(in->current_A) ||
                     !egrfw_isfinite(in->vbat_V));
}

/* Beyond the targets' range by more than the margin, and not on the way back. */
static uint8_t past_stop(const egrfw_ident_t *id)
{
    const egrfw_ident_cfg_t *c = id->cfg;
    const uint8_t high = (uint8_t)(id->pos_pct > c->pos_max_pct + c->stop_margin_pct);
    const uint8_t low = (uint8_t)(id->pos_pct < c->pos_min_pct - c->stop_margin_pct);
    const uint8_t moving = (uint8_t)(id->sub == EGRFW_IDENT_SUB_PASS_OPEN || id->sub == EGRFW_IDENT_SUB_PASS_CLOSE ||
                                     id->sub == EGRFW_IDENT_SUB_TRANSIT);
    if (!high && !low) {
        return 0u;
    }
    /* a move may overshoot a reversal by the margin; it aborts only when it heads on out */
    return (uint8_t)(!moving || (high && id->target_pct > id->pos_pct) || (low && id->target_pct < id->pos_pct));
}

static void guard(egrfw_ident_t *id, const egrfw_inputs_t *in)
{
    if (sensor_fault(id, in)) {
        abort_with(id, EGRFW_IDENT_ABORT_SENSOR);
    } else if (past_stop(id)) {
        abort_with(id, EGRFW_IDENT_ABORT_END_STOP);
    } else {
        /* in range */
    }
}

/* A pass that does not move motion_min_pct within motion_timeout_s: 1 (aborted). */
static uint8_t watch_motion(egrfw_ident_t *id)
{
    const egrfw_ident_cfg_t *c = id->cfg;
    if (++id->watch_ticks >= ticks_of(id, c->motion_timeout_s)) {
        if (egrfw_absf(id->pos_pct - id->watch_pos_pct) < c->motion_min_pct) {
            abort_with(id, EGRFW_IDENT_ABORT_NO_MOTION);
            return 1u;
        }
        id->watch_ticks = 0u;
        id->watch_pos_pct = id->pos_pct;
    }
    return 0u;
}

/* TRANSIT, PASS_OPEN, PASS_CLOSE: speed control towards the target, the current averaged
 * over [avg_lo_pct, avg_hi_pct]. */
static float pass_step(egrfw_ident_t *id, const egrfw_inputs_t *in)
{
    const egrfw_ident_cfg_t *c = id->cfg;
    const uint8_t up = id->move_up;
    float i_ref;
    uint8_t reached;
    id->speed_ref_radps = up ? id->pass_radps : -id->pass_radps;
    i_ref = speed_pi(id, in->speed_radps);
    if (id->pos_pct >= c->avg_lo_pct && id->pos_pct <= c->avg_hi_pct) {
        id->acc_sum_A += in->current_A;
        id->acc_n++;
    }
    reached = up ? (uint8_t)(id->pos_pct >= id->target_pct) : (uint8_t)(id->pos_pct <= id->target_pct);
    if (!watch_motion(id) && reached) {
        move_done(id);
    }
    return i_ref;
}

/* SETTLE: zero speed for settle_s, then the ramp from the holding current. */
static float settle_step(egrfw_ident_t *id, const egrfw_inputs_t *in)
{
    float i_ref;
    id->speed_ref_radps = 0.0f;
    i_ref = speed_pi(id, in->speed_radps);
    if (id->sub_ticks >= ticks_of(id, id->cfg->settle_s)) {
        i_ref = egrfw_pi_out(&id->spd);
        id->i_ref_A = i_ref;
        begin_ramp(id, id->next_close ? EGRFW_IDENT_SUB_RAMP_CLOSE : EGRFW_IDENT_SUB_RAMP_OPEN);
    }
    return i_ref;
}

/* RAMP_OPEN, RAMP_CLOSE: the current ramp until the valve moved break_pct, then BRAKE. */
static float ramp_step(egrfw_ident_t *id, const egrfw_inputs_t *in)
{
    const egrfw_ident_cfg_t *c = id->cfg;
    const float d = c->ramp_A_per_s * c->current_loop.ts_s;
    float i_ref = id->i_ref_A + ((id->sub == EGRFW_IDENT_SUB_RAMP_OPEN) ? d : -d);
    if (egrfw_absf(id->pos_pct - id->ramp_start_pct) >= c->break_pct) {
        id->next_close = (uint8_t)(id->sub == EGRFW_IDENT_SUB_RAMP_OPEN);
        id->i_ref_A = i_ref;
        to_speed_control(id);
        id->speed_ref_radps = 0.0f;
        enter(id, EGRFW_IDENT_SUB_BRAKE);
        i_ref = speed_pi(id, in->speed_radps);
    } else if (egrfw_absf(i_ref) >= c->current_loop.i_max_A) {
        abort_with(id, EGRFW_IDENT_ABORT_NO_BREAKAWAY);
    } else {
        /* ramping */
    }
    return i_ref;
}

/* BRAKE: zero speed for brake_s; then the closing ramp, the next position, or DONE. */
static float brake_step(egrfw_ident_t *id, const egrfw_inputs_t *in)
{
    float i_ref;
    id->speed_ref_radps = 0.0f;
    i_ref = speed_pi(id, in->speed_radps);
    if (id->sub_ticks >= ticks_of(id, id->cfg->brake_s)) {
        if (id->next_close) {
            enter(id, EGRFW_IDENT_SUB_SETTLE);
        } else if ((uint16_t)(id->step + 1u) < id->cfg->n_static) {
            id->step++;
            start_static_step(id);
        } else {
            finish(id);
        }
    }
    return i_ref;
}

static float sub_step(egrfw_ident_t *id, const egrfw_inputs_t *in)
{
    id->sub_ticks++;
    switch (id->sub) {
    case EGRFW_IDENT_SUB_TRANSIT:
    case EGRFW_IDENT_SUB_PASS_OPEN:
    case EGRFW_IDENT_SUB_PASS_CLOSE:
        return pass_step(id, in);
    case EGRFW_IDENT_SUB_SETTLE:
        return settle_step(id, in);
    case EGRFW_IDENT_SUB_RAMP_OPEN:
    case EGRFW_IDENT_SUB_RAMP_CLOSE:
        return ramp_step(id, in);
    default: /* BRAKE */
        return brake_step(id, in);
    }
}

void egrfw_ident_step(egrfw_ident_t *id, const egrfw_inputs_t *in, egrfw_outputs_t *out)
{
    const egrfw_ident_cfg_t *c = id->cfg;
    float i_ref = 0.0f;
    id->tick++;
    id->pos_pct = egrfw_adc_to_pct(in->pos_adc, c->adc_at_0pct, id->pct_per_count);
    if (running(id)) {
        guard(id, in);
    }
    if (running(id)) {
        i_ref = sub_step(id, in);
    }
    if (!running(id)) {
        egrfw_current_loop_reset(&id->cl);
        egrfw_current_loop_reset(&id->cl_ramp);
        egrfw_pi_reset(&id->spd);
        id->i_ref_A = 0.0f;
        id->duty = 0.0f;
        out->duty = 0.0f;
        out->enable = 0u;
        return;
    }
    id->i_ref_A = egrfw_clampf(i_ref, -c->current_loop.i_max_A, c->current_loop.i_max_A);
    id->duty = egrfw_current_loop_step(id->ramp_active ? &id->cl_ramp : &id->cl, id->i_ref_A, in->current_A,
                                       in->vbat_V);
    out->duty = id->duty;
    out->enable = 1u;
}
