#include "egrfw/prec_lag.h"
#include "egrfw_check.h"
#include "egrfw_util.h"

#define LAG_OFF(f) ((uint16_t)offsetof(egrfw_prec_lag_cfg_t, f))

static const egrfw_range_t lag_ranges[] = {
    {LAG_OFF(lag_s), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {LAG_OFF(learn), 0u, EGRFW_V_0, EGRFW_V_1},
    {LAG_OFF(off_s), 0u, EGRFW_V_NBIG, EGRFW_V_BIG},
    {LAG_OFF(max_rel), 0u, EGRFW_V_1, EGRFW_V_BIG},
    {LAG_OFF(n_min), EGRFW_U8, 2u, 255u},
    {LAG_OFF(n_max), EGRFW_U8 | EGRFW_LO_FIELD, EGRFW_AT(egrfw_prec_lag_cfg_t, n_min, 1u), 255u},  /* >= n_min (>= 2) */
};

int32_t egrfw_prec_lag_init(egrfw_prec_lag_t *g, const egrfw_prec_lag_cfg_t *cfg, const egrfw_prec_hw_cfg_t *hw)
{
    const int32_t r = egrfw_check_ranges(cfg, lag_ranges, EGRFW_NROWS(lag_ranges));
    if (r != EGRFW_OK) {
        return r;
    }
    g->cfg = cfg;
    g->hw = hw;
    egrfw_prec_lag_forget(g);
    egrfw_prec_lag_reset(g);
    return EGRFW_OK;
}

static void egrfw_prec_lag_clear(egrfw_prec_lag_t *g, float pos_pct)
{
    g->n = 0u;
    g->s_ss = 0.0f;
    g->s_sd = 0.0f;
    g->s_dd = 0.0f;
    g->s_sy = 0.0f;
    g->s_dy = 0.0f;
    g->disp_pct = 0.0f;
    g->y0_pct = pos_pct;
    g->tau_s = 0.0f;
    g->pending = 0u;
}

void egrfw_prec_lag_reset(egrfw_prec_lag_t *g)
{
    egrfw_prec_lag_clear(g, 0.0f);
}

void egrfw_prec_lag_forget(egrfw_prec_lag_t *g)
{
    g->learned.lag_s = g->cfg->lag_s;
}

int32_t egrfw_prec_lag_restore(egrfw_prec_lag_t *g, const egrfw_prec_lag_learned_t *l)
{
    if (!egrfw_in_range(l->lag_s, 0.0f, g->cfg->max_rel * g->cfg->lag_s)) {
        return EGRFW_BAD(egrfw_prec_lag_learned_t, lag_s);
    }
    g->learned = *l;
    return EGRFW_OK;
}

/* The least-squares tau of the window: 1 and *tau if it has n_min samples and a solution. */
static uint8_t egrfw_prec_lag_tau(const egrfw_prec_lag_t *g, float *tau)
{
    float det;
    if (g->n < g->cfg->n_min) {
        return 0u;  /* too short (every stopped tick after a clear): not even the determinant */
    }
    det = g->s_ss * g->s_dd - g->s_sd * g->s_sd;
    if (!(det > 0.0f)) {
        return 0u;
    }
    *tau = (g->s_sd * g->s_sy - g->s_ss * g->s_dy) / det;
    return 1u;
}

void egrfw_prec_lag_close(egrfw_prec_lag_t *g)
{
    g->pending = egrfw_prec_lag_tau(g, &g->tau_s);
}

/* The motion just ended: its tau (computed now or when closed) into the learned lag. */
static void egrfw_prec_lag_fit(egrfw_prec_lag_t *g)
{
    const egrfw_prec_lag_cfg_t *c = g->cfg;
    float *lag = &g->learned.lag_s;
    float tau = g->tau_s;
    if (g->pending || egrfw_prec_lag_tau(g, &tau)) {
        *lag = egrfw_clampf(*lag + c->learn * (tau + c->off_s - *lag), 0.0f, c->max_rel * c->lag_s);
    }
}

void egrfw_prec_lag_step(egrfw_prec_lag_t *g, uint8_t end, float pos_pct, float y_prev_pct, float dy_pct_s,
                         float v_pct_s)
{
    if (end) {
        egrfw_prec_lag_fit(g);
        egrfw_prec_lag_clear(g, pos_pct);
    } else if (g->n < g->cfg->n_max) {
        const float sv = g->disp_pct;
        const float dyv = y_prev_pct - g->y0_pct;
        g->s_ss += sv * sv;
        g->s_sd += sv * dy_pct_s;
        g->s_dd += dy_pct_s * dy_pct_s;
        g->s_sy += sv * dyv;
        g->s_dy += dy_pct_s * dyv;
        g->disp_pct += v_pct_s * g->hw->ts_s;
        g->n++;
        g->pending = 0u;
    } else {
        /* window full */
    }
}
