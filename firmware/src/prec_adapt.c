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
#if EGRFW_ADAPT_BANDS != 4
#error "egrfw_prec_adapt_judge takes the largest of 4 bands"
#endif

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
    a->peak_A = 0.0f;
    a->still = 0u;
}

/* every learned value, its direction's calibration: k / EGRFW_ADAPT_BANDS */
#define AD_N (2u * EGRFW_ADAPT_BANDS)
#define AD_DIR(k) ((uint8_t)((k) / EGRFW_ADAPT_BANDS))

/* every learned value, its direction's calibration: k / EGRFW_ADAPT_BANDS */
#define AD_N (2u * EGRFW_ADAPT_BANDS)
#define AD_DIR(k) ((uint8_t)((k) / EGRFW_ADAPT_BANDS))

/* 1: direction d of band b at least rel x its calibration (never for a zero one) */
static uint8_t egrfw_prec_adapt_at(const egrfw_prec_adapt_t *a, uint8_t d, uint8_t b, float rel)
{
    const float v = a->learned.brk_A[d][b];
    return (uint8_t)(v > 0.0f && v >= rel * a->cal_A[d]);
}

static float egrfw_prec_adapt_rel_of(const egrfw_prec_adapt_t *a, uint8_t d, uint8_t b)
{
    return (a->cal_A[d] > 0.0f) ? a->learned.brk_A[d][b] / a->cal_A[d] - 1.0f : 0.0f;
}

/* band b changed: its spring correction (the antisymmetric part, bounded), its ratios, its
 * drift (set when both directions are at the bound, cleared when one is below heal_rel) */
static void egrfw_prec_adapt_judge(egrfw_prec_adapt_t *a, uint8_t b)
{
    const egrfw_prec_adapt_cfg_t *c = a->cfg;
    const float d = 0.5f * ((a->learned.brk_A[EGRFW_DIR_OPEN][b] - a->cal_A[EGRFW_DIR_OPEN]) -
                            (a->learned.brk_A[EGRFW_DIR_CLOSE][b] - a->cal_A[EGRFW_DIR_CLOSE]));
    const uint8_t bit = (uint8_t)(1u << b);
    uint8_t k;
    a->spring_A[b] = egrfw_clampf(d, -c->spring_max_A, c->spring_max_A);
    for (k = 0u; k < 2u; k++) {
        const float *v = a->learned.brk_A[k];
        a->rel[k][b] = egrfw_prec_adapt_rel_of(a, k, b);
        a->top_A[k] = egrfw_maxf(egrfw_maxf(v[0], v[1]), egrfw_maxf(v[2], v[3]));
    }
    if (egrfw_prec_adapt_at(a, EGRFW_DIR_OPEN, b, c->brk_hi_rel) && egrfw_prec_adapt_at(a, EGRFW_DIR_CLOSE, b, c->brk_hi_rel)) {
        a->high |= bit;
    } else if (!egrfw_prec_adapt_at(a, EGRFW_DIR_OPEN, b, c->heal_rel) ||
               !egrfw_prec_adapt_at(a, EGRFW_DIR_CLOSE, b, c->heal_rel)) {
        a->high &= (uint8_t)~bit;
    } else {
        /* between: as it was */
    }
}

/* all of them afresh (forget, restore) */
static void egrfw_prec_adapt_judge_all(egrfw_prec_adapt_t *a)
{
    uint8_t b;
    a->high = 0u;
    for (b = 0u; b < EGRFW_ADAPT_BANDS; b++) {
        egrfw_prec_adapt_judge(a, b);
    }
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
    const uint8_t band = egrfw_prec_adapt_band(a->still_pct);
    float *b = &a->learned.brk_A[dir][band];
    const float brk = a->peak_A - (a->opening ? elastic_A : -elastic_A);
    if (a->pending && egrfw_isfinite(elastic_A) && brk >= c->sample_min_rel * cal) {
        *b = egrfw_clampf(*b + c->rate * (brk - *b), c->brk_lo_rel * cal, c->brk_hi_rel * cal);
        egrfw_prec_adapt_judge(a, band);
    }
    a->pending = 0u;
}

