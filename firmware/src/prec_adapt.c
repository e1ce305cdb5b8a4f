#include "egrfw/prec_adapt.h"
#include "egrfw_check.h"
#include "egrfw_util.h"
#include "prec_math.h"

#define AD_OFF(f) ((uint16_t)offsetof(egrfw_prec_adapt_cfg_t, f))

static const egrfw_range_t adapt_ranges[] = {
    {AD_OFF(rate), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_1},
    {AD_OFF(level_rate), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_1},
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
    /* a drift bound above the calibration (at it, a new valve would start drifted), and a
     * heal level the learned values can reach (they stay at or above brk_lo_rel) */
    if (!(cfg->brk_hi_rel > 1.0f)) {
        return EGRFW_BAD(egrfw_prec_adapt_cfg_t, brk_hi_rel);
    }
    if (cfg->heal_rel > cfg->brk_hi_rel || cfg->heal_rel <= cfg->brk_lo_rel) {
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
    a->peak_A = 0.0f;
    a->still = 0u;
}

/* every learned value in order (the bands', then the levels'), its direction */
#define AD_N (2u * EGRFW_ADAPT_BANDS + 2u)
#define AD_DIR(k) ((uint8_t)(((k) < 2u * EGRFW_ADAPT_BANDS) ? (k) / EGRFW_ADAPT_BANDS : (k) - 2u * EGRFW_ADAPT_BANDS))

/* band b changed: its spring correction, the antisymmetric part of its two directions
 * against their calibration, bounded */
static void egrfw_prec_adapt_spring_of(egrfw_prec_adapt_t *a, uint8_t b)
{
    const float m = a->cfg->spring_max_A;
    const float d = 0.5f * ((a->learned.brk_A[EGRFW_DIR_OPEN][b] - a->cal_A[EGRFW_DIR_OPEN]) -
                            (a->learned.brk_A[EGRFW_DIR_CLOSE][b] - a->cal_A[EGRFW_DIR_CLOSE]));
    a->spring_A[b] = egrfw_clampf(d, -m, m);
}

/* the levels changed: their ratios (0 for a zero calibration), the drift: set when both are
 * at the bound, cleared when their mean ratio is below heal_rel */
static void egrfw_prec_adapt_judge(egrfw_prec_adapt_t *a)
{
    const egrfw_prec_adapt_cfg_t *c = a->cfg;
    uint8_t at = 0u;
    uint8_t d;
    for (d = 0u; d < 2u; d++) {
        const float v = a->learned.level_A[d];
        const float cal = a->cal_A[d];
        a->rel[d] = (cal > 0.0f) ? v / cal - 1.0f : 0.0f;
        at = (uint8_t)(at + (uint8_t)(cal > 0.0f && v >= c->brk_hi_rel * cal));
    }
    if (at == 2u) {
        a->drift = 1u;
    } else if (a->rel[EGRFW_DIR_OPEN] + a->rel[EGRFW_DIR_CLOSE] < 2.0f * (c->heal_rel - 1.0f)) {
        a->drift = 0u;  /* the symmetric part below heal_rel */
    } else {
        /* between: as it was */
    }
}

/* all of it afresh (forget, restore) */
static void egrfw_prec_adapt_judge_all(egrfw_prec_adapt_t *a)
{
    uint8_t b;
    for (b = 0u; b < EGRFW_ADAPT_BANDS; b++) {
        egrfw_prec_adapt_spring_of(a, b);
    }
    a->drift = 0u;
    egrfw_prec_adapt_judge(a);
}

void egrfw_prec_adapt_forget(egrfw_prec_adapt_t *a)
{
    float *v = &a->learned.brk_A[0][0];
    uint8_t k;
    for (k = 0u; k < AD_N; k++) {
        v[k] = a->cal_A[AD_DIR(k)];
    }
    egrfw_prec_adapt_judge_all(a);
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
    egrfw_prec_adapt_judge_all(a);
    return EGRFW_OK;
}

/* The window's largest current in direction s (the motion start at head), its one-sample
 * rise in *jump_A. */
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

uint8_t egrfw_prec_adapt_step(egrfw_prec_adapt_t *a, float pos_pct, float i_A, uint8_t learn)
{
    if (!learn || !egrfw_isfinite(i_A)) {
        a->still = 0u;  /* a breakaway needs a still spell seen whole */
        a->pos_last_pct = pos_pct;
        return a->pending;
    }
    a->hist[a->head] = i_A;
    if (pos_pct == a->pos_last_pct) {
        a->still = (uint8_t)(a->still + (a->still < 255u));
    } else {
        if (a->still >= a->cfg->still_n) {
            /* a motion start: its window now (the ring moves on), the rest when taken */
            const float s = (pos_pct > a->pos_last_pct) ? 1.0f : -1.0f;
            float jump = 0.0f;
            a->peak_A = egrfw_prec_adapt_peak(a, s, &jump);
            a->pending = (uint8_t)(jump <= a->cfg->jump_max_A);
            a->opening = (uint8_t)(s > 0.0f);
            a->still_pct = a->pos_last_pct;
        }
        a->still = 0u;
    }
    a->pos_last_pct = pos_pct;
    a->head = (uint8_t)((a->head + 1u) & AD_MASK);
    return a->pending;
}

void egrfw_prec_adapt_take(egrfw_prec_adapt_t *a, float elastic_A)
{
    const egrfw_prec_adapt_cfg_t *c = a->cfg;
    const uint8_t dir = a->opening ? EGRFW_DIR_OPEN : EGRFW_DIR_CLOSE;
    const float cal = a->cal_A[dir];
    const float lo = c->brk_lo_rel * cal;
    const float hi = c->brk_hi_rel * cal;
    const uint8_t band = egrfw_prec_adapt_band(a->still_pct);
    float *b = &a->learned.brk_A[dir][band];
    float *l = &a->learned.level_A[dir];
    const float brk = a->peak_A - (a->opening ? elastic_A : -elastic_A);
    if (a->pending && egrfw_isfinite(elastic_A) && brk >= c->sample_min_rel * cal) {
        *b = egrfw_clampf(*b + c->rate * (brk - *b), lo, hi);
        *l = egrfw_clampf(*l + c->level_rate * (brk - *l), lo, hi);
        egrfw_prec_adapt_spring_of(a, band);
        egrfw_prec_adapt_judge(a);
    }
    a->pending = 0u;
}
