#include "egrfw/prec_adapt.h"
#include "egrfw_check.h"
#include "egrfw_util.h"
#include "prec_math.h"

#define AD_OFF(f) ((uint16_t)offsetof(egrfw_prec_adapt_cfg_t, f))

static const egrfw_range_t adapt_ranges[] = {
    {AD_OFF(rate), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_1},
    {AD_OFF(brk_lo_rel), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_1},
    {AD_OFF(brk_hi_rel), 0u, EGRFW_V_1, EGRFW_V_10},
    {AD_OFF(heal_rel), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_10},
    {AD_OFF(spring_max_A), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {AD_OFF(jump_max_A), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {AD_OFF(sample_min_rel), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {AD_OFF(still_n), EGRFW_U8, 1u, 255u},
    {AD_OFF(lag_n), EGRFW_U8, 0u, 3u},
    {AD_OFF(window_n), EGRFW_U8, 1u, 4u},
};

#define AD_MASK (EGRFW_ADAPT_HIST - 1u)

int32_t egrfw_prec_adapt_init(egrfw_prec_adapt_t *a, const egrfw_prec_adapt_cfg_t *cfg,
                              const egrfw_prec_brk_cfg_t *cal)
{
    const int32_t r = egrfw_check_ranges(cfg, adapt_ranges, EGRFW_NROWS(adapt_ranges));
    if (r != EGRFW_OK) {
        return r;
    }
    if (cfg->heal_rel > cfg->brk_hi_rel) {
        return EGRFW_BAD(egrfw_prec_adapt_cfg_t, heal_rel);
    }
    /* the window and the sample before it within the still spell (no history from before it) */
    if (cfg->still_n < cfg->lag_n + cfg->window_n) {
        return EGRFW_BAD(egrfw_prec_adapt_cfg_t, still_n);
    }
    a->cfg = cfg;
    a->cal_A[EGRFW_DIR_OPEN] = cal->open_A;
    a->cal_A[EGRFW_DIR_CLOSE] = cal->close_A;
    egrfw_prec_adapt_forget(a);
    egrfw_prec_adapt_reset(a);
    return EGRFW_OK;
}

void egrfw_prec_adapt_reset(egrfw_prec_adapt_t *a)
{
    /* hist is not cleared: a window is read only after still_n >= lag_n + window_n samples of
     * the spell were written */
    a->pos_last_pct = 0.0f;
    a->still_pct = 0.0f;
    a->head = 0u;
    a->pending = 0u;
    a->opening = 0u;
    a->still = 0u;
}

/* every learned value, its direction's calibration: k / EGRFW_ADAPT_BANDS */
#define AD_N (2u * EGRFW_ADAPT_BANDS)
#define AD_DIR(k) ((uint8_t)((k) / EGRFW_ADAPT_BANDS))

void egrfw_prec_adapt_forget(egrfw_prec_adapt_t *a)
{
    float *v = &a->learned.brk_A[0][0];
    uint8_t k;
    for (k = 0u; k < AD_N; k++) {
        v[k] = a->cal_A[AD_DIR(k)];
    }
    a->drift = 0u;
}

/* 1: a band with both directions at least rel x their calibration (none for a zero one) */
static uint8_t egrfw_prec_adapt_above(const egrfw_prec_adapt_t *a, float rel)
{
    const float *o = a->learned.brk_A[EGRFW_DIR_OPEN];
    const float *c = a->learned.brk_A[EGRFW_DIR_CLOSE];
    uint8_t b;
    for (b = 0u; b < EGRFW_ADAPT_BANDS; b++) {
        if (o[b] > 0.0f && c[b] > 0.0f && o[b] >= rel * a->cal_A[EGRFW_DIR_OPEN] &&
            c[b] >= rel * a->cal_A[EGRFW_DIR_CLOSE]) {
            return 1u;
        }
    }
    return 0u;
}

/* after the learned values changed: set at the bound, held down to heal_rel */
static void egrfw_prec_adapt_judge(egrfw_prec_adapt_t *a)
{
    a->drift = (uint8_t)(egrfw_prec_adapt_above(a, a->cfg->brk_hi_rel) ||
                         (a->drift && egrfw_prec_adapt_above(a, a->cfg->heal_rel)));
}

int32_t egrfw_prec_adapt_restore(egrfw_prec_adapt_t *a, const egrfw_prec_adapt_learned_t *l)
{
    const float *v = &l->brk_A[0][0];
    uint8_t k;
    for (k = 0u; k < AD_N; k++) {
        const float cal = a->cal_A[AD_DIR(k)];
        if (!egrfw_in_range(v[k], a->cfg->brk_lo_rel * cal, a->cfg->brk_hi_rel * cal)) {
            return (int32_t)(1u + offsetof(egrfw_prec_adapt_learned_t, brk_A) + k * sizeof(float));
        }
    }
    a->learned = *l;
    a->drift = 0u;
    egrfw_prec_adapt_judge(a);
    return EGRFW_OK;
}

static uint8_t egrfw_prec_adapt_band(float x_pct)
{
    const float u = x_pct * (0.01f * (float)EGRFW_ADAPT_BANDS);
    return (u > 0.0f) ? (uint8_t)egrfw_minf(u, (float)(EGRFW_ADAPT_BANDS - 1u)) : 0u;
}

/* The window's largest current in direction s, its one-sample rise in *jump_A. */
static float egrfw_prec_adapt_peak(const egrfw_prec_adapt_t *a, float s, float *jump_A)
{
    const egrfw_prec_adapt_cfg_t *c = a->cfg;
    float peak = -1.0e30f;
    uint8_t k;
    for (k = 0u; k < c->window_n; k++) {
        const uint8_t at = (uint8_t)((uint32_t)a->head + EGRFW_ADAPT_HIST - c->lag_n - k) & AD_MASK;
        const float i = s * a->hist[at];
        if (i > peak) {
            peak = i;
            *jump_A = i - s * a->hist[(uint8_t)(at + AD_MASK) & AD_MASK];
        }
    }
    return peak;
}

/* a motion start: learn the breakaway of its direction in the band the valve stood in */
static void egrfw_prec_adapt_learn(egrfw_prec_adapt_t *a, float elastic_A)
{
    const egrfw_prec_adapt_cfg_t *c = a->cfg;
    const uint8_t dir = a->opening ? EGRFW_DIR_OPEN : EGRFW_DIR_CLOSE;
    const float s = a->opening ? 1.0f : -1.0f;
    const float cal = a->cal_A[dir];
    float *b = &a->learned.brk_A[dir][egrfw_prec_adapt_band(a->still_pct)];
    float jump = 0.0f;
    const float brk = egrfw_prec_adapt_peak(a, s, &jump) - s * elastic_A;
    if (jump <= c->jump_max_A && brk >= c->sample_min_rel * cal) {
        *b = egrfw_clampf(*b + c->rate * (brk - *b), c->brk_lo_rel * cal, c->brk_hi_rel * cal);
        egrfw_prec_adapt_judge(a);
    }
}

uint8_t egrfw_prec_adapt_step(egrfw_prec_adapt_t *a, float pos_pct, float i_A, uint8_t learn)
{
    const uint8_t ok = (uint8_t)(learn && egrfw_isfinite(i_A));
    a->hist[a->head] = ok ? i_A : 0.0f;
    a->pending = 0u;
    if (pos_pct != a->pos_last_pct) {
        a->pending = (uint8_t)(ok && a->still >= a->cfg->still_n);
        a->opening = (uint8_t)(pos_pct > a->pos_last_pct);
        a->still_pct = a->pos_last_pct;
        a->still = 0u;
    } else {
        a->still = (uint8_t)(a->still + (a->still < 255u));
    }
    if (!ok) {
        a->still = 0u;  /* a breakaway needs a still spell seen whole */
    }
    a->pos_last_pct = pos_pct;
    return a->pending;
}

void egrfw_prec_adapt_take(egrfw_prec_adapt_t *a, float elastic_A)
{
    if (a->pending && egrfw_isfinite(elastic_A)) {
        egrfw_prec_adapt_learn(a, elastic_A);
    }
    a->pending = 0u;
    a->head = (uint8_t)((a->head + 1u) & AD_MASK);
}

static float egrfw_prec_adapt_band_spring(const egrfw_prec_adapt_t *a, uint8_t b)
{
    const float d = 0.5f * ((a->learned.brk_A[EGRFW_DIR_OPEN][b] - a->cal_A[EGRFW_DIR_OPEN]) -
                            (a->learned.brk_A[EGRFW_DIR_CLOSE][b] - a->cal_A[EGRFW_DIR_CLOSE]));
    return egrfw_clampf(d, -a->cfg->spring_max_A, a->cfg->spring_max_A);
}

float egrfw_prec_adapt_spring(const egrfw_prec_adapt_t *a, float x_pct)
{
    /* linear between the band centres, constant beyond the outer ones */
    const float u = egrfw_clampf(x_pct * (0.01f * (float)EGRFW_ADAPT_BANDS) - 0.5f, 0.0f,
                                 (float)(EGRFW_ADAPT_BANDS - 1u));
    const uint8_t k = (uint8_t)egrfw_minf(u, (float)(EGRFW_ADAPT_BANDS - 2u));
    const float lo = egrfw_prec_adapt_band_spring(a, k);
    return lo + (egrfw_prec_adapt_band_spring(a, (uint8_t)(k + 1u)) - lo) * (u - (float)k);
}

float egrfw_prec_adapt_brk_A(const egrfw_prec_adapt_t *a, uint8_t dir, float x_pct)
{
    return a->learned.brk_A[dir & 1u][egrfw_prec_adapt_band(x_pct)];
}

float egrfw_prec_adapt_max_A(const egrfw_prec_adapt_t *a, uint8_t dir)
{
    const float *v = a->learned.brk_A[dir & 1u];
    float m = v[0];
    uint8_t b;
    for (b = 1u; b < EGRFW_ADAPT_BANDS; b++) {
        m = egrfw_maxf(m, v[b]);
    }
    return m;
}
