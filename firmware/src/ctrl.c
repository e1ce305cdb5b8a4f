#include "egrfw/ctrl.h"
#include "egrfw_util.h"

/* |a/b - 1| <= 1e-3 */
static uint8_t egrfw_ts_match(float a, float b)
{
    return (uint8_t)(egrfw_absf(a - b) <= 1.0e-3f * egrfw_absf(b));
}

int egrfw_ctrl_init(egrfw_ctrl_t *c, const egrfw_ctrl_cfg_t *cfg)
{
    egrfw_supervisor_cfg_t sc;
    float pos_ts;

    if (cfg->mode >= EGRFW_MODE_COUNT) {
        return EGRFW_ERR_MODE;
    }
    if (cfg->adc_at_0pct == cfg->adc_at_100pct || cfg->pos_divider < 1u ||
        !egrfw_isfinite(cfg->setpoint_min_pct) || !egrfw_isfinite(cfg->setpoint_max_pct) ||
        !(cfg->setpoint_min_pct < cfg->setpoint_max_pct)) {
        return EGRFW_ERR_PARAM;
    }
    sc.adc_valid_min = cfg->adc_valid_min;
    sc.adc_valid_max = cfg->adc_valid_max;
    if (egrfw_supervisor_init(&c->sup, &sc) != EGRFW_OK) {
        return EGRFW_ERR_PARAM;
    }
    if (egrfw_current_loop_init(&c->cl, &cfg->current_loop) != EGRFW_OK) {
        return EGRFW_ERR_CURRENT_LOOP;
    }
    if (egrfw_cascade_init(&c->cas, &cfg->cascade) != EGRFW_OK) {
        return EGRFW_ERR_CASCADE;
    }
    if (egrfw_proposed_init(&c->prop, &cfg->proposed) != EGRFW_OK) {
        return EGRFW_ERR_PROPOSED;
    }
    if (egrfw_precision_init(&c->prec, &cfg->precision) != EGRFW_OK) {
        return EGRFW_ERR_PRECISION;
    }
    pos_ts = (float)cfg->pos_divider * cfg->current_loop.ts_s;
    if (!egrfw_ts_match(cfg->cascade.ts_s, pos_ts) || !egrfw_ts_match(cfg->proposed.ts_s, pos_ts) ||
        !egrfw_ts_match(cfg->precision.ts_s, pos_ts) ||
        !egrfw_ts_match(cfg->precision.fast_ts_s, cfg->current_loop.ts_s)) {
        return EGRFW_ERR_TIMING;
    }
    c->cfg = *cfg;
    c->pct_per_count = 100.0f / (float)((int32_t)cfg->adc_at_100pct - (int32_t)cfg->adc_at_0pct);
    egrfw_ctrl_reset(c);
    return EGRFW_OK;
}

static void egrfw_ctrl_reset_loops(egrfw_ctrl_t *c)
{
    egrfw_current_loop_reset(&c->cl);
    egrfw_cascade_reset(&c->cas);
    egrfw_proposed_reset(&c->prop);
    egrfw_precision_reset(&c->prec);
    c->i_ref_pos_A = 0.0f;
    c->i_ref_A = 0.0f;
    c->duty = 0.0f;
    c->div_count = 0u;  /* position task runs on the next active tick */
}

void egrfw_ctrl_reset(egrfw_ctrl_t *c)
{
    egrfw_supervisor_reset(&c->sup);
    egrfw_ctrl_reset_loops(c);
    c->mode = c->cfg.mode;
    c->pos_pct = 0.0f;
    c->setpoint_pct = egrfw_clampf(0.0f, c->cfg.setpoint_min_pct, c->cfg.setpoint_max_pct);
    c->i_ref_ext_A = 0.0f;
    c->ki_eff = c->prop.ki_eff;
    c->flags = 0u;
    c->tick = 0u;
    c->pos_task_count = 0u;
    c->enable = 0u;
    c->in_band = 0u;
}

int egrfw_ctrl_set_mode(egrfw_ctrl_t *c, uint8_t mode)
{
    if (mode >= EGRFW_MODE_COUNT) {
        return EGRFW_ERR_MODE;
    }
    if (mode != c->mode) {
        egrfw_ctrl_reset_loops(c);
        c->mode = mode;
    }
    return EGRFW_OK;
}

void egrfw_ctrl_set_setpoint(egrfw_ctrl_t *c, float pct)
{
    if (!egrfw_isfinite(pct)) {
        c->flags |= (uint32_t)EGRFW_FLAG_SETPOINT_INVALID;
        return;
    }
    if (pct < c->cfg.setpoint_min_pct || pct > c->cfg.setpoint_max_pct) {
        c->flags |= (uint32_t)EGRFW_FLAG_SETPOINT_CLAMPED;
        pct = egrfw_clampf(pct, c->cfg.setpoint_min_pct, c->cfg.setpoint_max_pct);
    }
    c->setpoint_pct = pct;
}

void egrfw_ctrl_set_current_ref(egrfw_ctrl_t *c, float amps)
{
    const float imax = c->cfg.current_loop.i_max_A;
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
    mask &= ~(uint32_t)EGRFW_FLAG_POS_SENSOR_FAULT;
    c->sup.flags &= ~mask;
    c->flags &= ~mask;
}

uint8_t egrfw_ctrl_reads_position(const egrfw_ctrl_t *c)
{
    return (uint8_t)(c->div_count == 0u);
}

void egrfw_ctrl_step(egrfw_ctrl_t *c, const egrfw_inputs_t *in, egrfw_outputs_t *out)
{
    uint8_t safe;
    /* the position is read (scaled and range-checked) on the position task's ticks only */
    const uint8_t read_pos = egrfw_ctrl_reads_position(c);

    c->tick++;
    if (read_pos) {
        c->pos_pct = (float)((int32_t)in->pos_adc - (int32_t)c->cfg.adc_at_0pct) * c->pct_per_count;
    }

    /* ---- supervisor hook ---- */
    safe = egrfw_supervisor_step(&c->sup, in, (uint8_t)(c->mode == EGRFW_MODE_CONVENTIONAL), read_pos);
    c->flags |= c->sup.flags;
    if (safe) {
        c->flags |= (uint32_t)EGRFW_FLAG_SAFE_STATE;
    } else {
        c->flags &= ~(uint32_t)EGRFW_FLAG_SAFE_STATE;
    }

    if (safe || c->mode == EGRFW_MODE_OFF) {
        egrfw_ctrl_reset_loops(c);
        c->enable = 0u;
        out->duty = 0.0f;
        out->enable = 0u;
        return;
    }

    /* ---- position task (every pos_divider-th tick, first active tick included) ---- */
    if (read_pos && c->mode != EGRFW_MODE_CURRENT) {
        if (c->mode == EGRFW_MODE_CONVENTIONAL) {
            float ff = 0.0f;
            if (c->cfg.cascade.ff_enable) {  /* an empty table gives 0 */
                ff = egrfw_table_eval((const egrfw_table_t *)(const void *)&c->cfg.proposed.ff_open,
                                      c->setpoint_pct);
            }
            c->i_ref_pos_A = egrfw_cascade_step(&c->cas, c->setpoint_pct, c->pos_pct,
                                                in->speed_radps, ff);
        } else if (c->mode == EGRFW_MODE_PRECISION) {
            c->i_ref_pos_A = egrfw_precision_step(&c->prec, c->setpoint_pct, c->pos_pct);
            c->in_band = (uint8_t)(c->prec.phase == EGRFW_PREC_HOLD);
        } else {
            c->i_ref_pos_A = egrfw_proposed_step(&c->prop, c->setpoint_pct, c->pos_pct);
            c->ki_eff = c->prop.ki_eff;
            c->in_band = c->prop.in_band;
        }
        c->pos_task_count++;
    }
    c->div_count++;
    if (c->div_count >= c->cfg.pos_divider) {
        c->div_count = 0u;
    }

    /* ---- current loop ---- */
    {
        const float i_ref = (c->mode == EGRFW_MODE_CURRENT) ? c->i_ref_ext_A : c->i_ref_pos_A;
        float pulse_duty = 0.0f;
        if (c->mode == EGRFW_MODE_PRECISION && c->prec.emf_on) {
            egrfw_current_loop_feed(&c->cl, egrfw_precision_emf(&c->prec, in->current_A, c->duty * in->vbat_V));
        }
        if (c->mode == EGRFW_MODE_PRECISION && egrfw_precision_fast(&c->prec, in->vbat_V, &pulse_duty)) {
            c->duty = pulse_duty;  /* calibrated pulse: the current loop is bypassed */
        } else {
            c->duty = egrfw_current_loop_step(&c->cl, i_ref, in->current_A, in->vbat_V);
        }
        c->i_ref_A = c->cl.i_ref_A;
    }
    c->enable = 1u;
    out->duty = c->duty;
    out->enable = 1u;
}
