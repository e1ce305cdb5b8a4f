#include "egrfw/thermal.h"
#include "egrfw_check.h"
#include "egrfw_util.h"

#define TH_OFF(f) ((uint16_t)offsetof(egrfw_thermal_cfg_t, f))
#define TH_AT(f) EGRFW_AT(egrfw_thermal_cfg_t, f, 4u)

static const egrfw_range_t th_model_ranges[] = {
    {TH_OFF(r_ohm), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {TH_OFF(rth_K_per_W), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
};

static const egrfw_range_t th_temp_ranges[] = {
    {TH_OFF(t_amb_C), 0u, EGRFW_V_N60, EGRFW_V_200},
    {TH_OFF(t_derate_C), EGRFW_LO_FIELD | EGRFW_LO_OPEN, TH_AT(t_amb_C), EGRFW_V_BIG},
    {TH_OFF(t_trip_C), EGRFW_LO_FIELD | EGRFW_LO_OPEN, TH_AT(t_derate_C), EGRFW_V_400},
};

int32_t egrfw_thermal_init(egrfw_thermal_t *t, const egrfw_thermal_cfg_t *cfg, float ts_s)
{
    int32_t r = egrfw_check_ranges(cfg, th_model_ranges, EGRFW_NROWS(th_model_ranges));
    if (r != EGRFW_OK) {
        return r;
    }
    if (!egrfw_is_pos(ts_s) || !egrfw_in_range(cfg->tau_s, ts_s, 1.0e4f)) {
        return EGRFW_BAD(egrfw_thermal_cfg_t, tau_s);
    }
    r = egrfw_check_ranges(cfg, th_temp_ranges, EGRFW_NROWS(th_temp_ranges));
    if (r != EGRFW_OK) {
        return r;
    }
    if (!egrfw_is_pos(cfg->i_floor_A) ||
        !(cfg->i_floor_A * cfg->i_floor_A * cfg->r_ohm * cfg->rth_K_per_W < cfg->t_trip_C - cfg->t_amb_C)) {
        return EGRFW_BAD(egrfw_thermal_cfg_t, i_floor_A);
    }
    t->cfg = cfg;
    t->k = ts_s / cfg->tau_s;
    egrfw_thermal_reset(t);
    return EGRFW_OK;
}

void egrfw_thermal_reset(egrfw_thermal_t *t)
{
    t->t_C = t->cfg->t_amb_C;
    t->t_err = 0.0f;
    t->i_lim_A = 3.4028235e38f;  /* no limit before the first step (the caller clamps to its i_max) */
    t->result = EGRFW_TEST_NONE;
}

static float egrfw_thermal_limit(const egrfw_thermal_cfg_t *c, float t_C, float i_max_A)
{
    float lim = i_max_A;
    if (t_C >= c->t_trip_C) {
        lim = c->i_floor_A;
    } else if (t_C > c->t_derate_C) {
        lim = i_max_A + (c->i_floor_A - i_max_A) * (t_C - c->t_derate_C) / (c->t_trip_C - c->t_derate_C);
    }
    return egrfw_clampf(lim, 0.0f, i_max_A);
}

float egrfw_thermal_step(egrfw_thermal_t *t, float i2_A2, float i_max_A)
{
    const egrfw_thermal_cfg_t *c = t->cfg;
    if (egrfw_isfinite(i2_A2) && i2_A2 >= 0.0f) {
        /* the target is bounded, so a wild current sample cannot make the estimate infinite */
        const float target = egrfw_minf(c->t_amb_C + i2_A2 * c->r_ohm * c->rth_K_per_W, c->t_trip_C + 1000.0f);
        /* compensated sum: k (target - T) is far below an ulp of T near the steady state,
         * and a plain sum would stall there (half a kelvin short at tau = 60 s) */
        const float inc = t->k * (target - t->t_C) - t->t_err;
        const float next = t->t_C + inc;
        t->t_err = (next - t->t_C) - inc;
        t->t_C = next;
    }
    if (t->t_C >= c->t_trip_C) {
        t->result = EGRFW_TEST_FAIL;
    } else if (t->t_C < c->t_derate_C) {
        t->result = EGRFW_TEST_PASS;
    }
    t->i_lim_A = egrfw_isfinite(i_max_A) ? egrfw_thermal_limit(c, t->t_C, i_max_A) : 0.0f;
    return t->i_lim_A;
}
