/* Supervisor hook. Currently: sensor-range latch + safe-state decision only.
 * A full supervisor (stall, overcurrent, thermal) comes later. */
#include "egrfw/supervisor.h"
#include "egrfw_util.h"

int egrfw_supervisor_init(egrfw_supervisor_t *s, const egrfw_supervisor_cfg_t *cfg)
{
    if (!(cfg->adc_valid_min < cfg->adc_valid_max)) {
        return EGRFW_ERR_PARAM;
    }
    s->cfg = *cfg;
    egrfw_supervisor_reset(s);
    return EGRFW_OK;
}

void egrfw_supervisor_reset(egrfw_supervisor_t *s)
{
    s->flags = 0u;
    s->safe = 0u;
}

uint8_t egrfw_supervisor_step(egrfw_supervisor_t *s, const egrfw_inputs_t *in, uint8_t need_speed)
{
    uint8_t safe = 0u;

    if (in->pos_adc < s->cfg.adc_valid_min || in->pos_adc > s->cfg.adc_valid_max) {
        s->flags |= (uint32_t)EGRFW_FLAG_POS_SENSOR_FAULT;  /* latched */
    }
    if (s->flags & (uint32_t)EGRFW_FLAG_POS_SENSOR_FAULT) {
        safe = 1u;
    }
    if (!egrfw_isfinite(in->current_A)) {
        s->flags |= (uint32_t)EGRFW_FLAG_CURRENT_INVALID;
        safe = 1u;
    }
    if (!egrfw_isfinite(in->vbat_V)) {
        s->flags |= (uint32_t)EGRFW_FLAG_VBAT_INVALID;
        safe = 1u;
    }
    if (need_speed && (!in->speed_valid || !egrfw_isfinite(in->speed_radps))) {
        s->flags |= (uint32_t)EGRFW_FLAG_SPEED_INVALID;
        safe = 1u;
    }
    /* TODO: stall / overcurrent / thermal supervision. */
    s->safe = safe;
    return safe;
}
