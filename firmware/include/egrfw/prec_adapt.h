/* egrfw/prec_adapt.h - precision's online adaptation of the friction and the spring, every
 * position sample.
 *
 * When the counts change after still_n still samples, the largest current above the
 * calibrated elastic spring over the window_n samples that end lag_n samples before the
 * change (the counts show motion late) is a breakaway of that direction at that position,
 * unless it was reached by a step of more than jump_max_A (a controller's step: the valve
 * went at some unknown current below it). Each such sample moves the learned breakaway of
 * its direction and position band by `rate`, and its direction's level (every band's
 * samples: a few dozen over a drive) by `level_rate`, towards it, within [brk_lo_rel,
 * brk_hi_rel] x the end-of-line calibration of that direction. What it gives the controller:
 *   - the spring correction of a band, the antisymmetric part of the two directions'
 *     breakaways against their calibration ((d_open - d_close) / 2, within +-spring_max_A):
 *     added to both spring feed-forward tables;
 *   - the level of a direction over its calibration: scales the Coulomb compensation of the
 *     approach law;
 *   - drift: both levels at brk_hi_rel (the symmetric part, soot and varnish, at its bound),
 *     held until their mean is below heal_rel: the sticking-valve DTC's input. The learned
 *     values stay at the bound.
 * What the learned values give is worked out when they change.
 */
#ifndef EGRFW_PREC_ADAPT_H
#define EGRFW_PREC_ADAPT_H

#include <stdint.h>
#include "egrfw/prec_hw.h"
#include "egrfw/prec_brk.h"

#define EGRFW_ADAPT_BANDS 4   /* position bands of 25 % */
#define EGRFW_ADAPT_HIST 8    /* position samples of current kept (a power of two) */


typedef struct {
    float rate;            /* 1: weight of one breakaway sample in its band (0.2), (0, 1] */
    float level_rate;      /* 1: ... in its direction's level (0.15), (0, 1] */
    float brk_lo_rel;      /* 1: learned breakaway at least this x calibration (0.6), (0, 1] */
    float brk_hi_rel;      /* 1: ... at most this x calibration, the drift bound (1.12), (1, 10] */
    float heal_rel;        /* 1: the drift heals once the two levels' mean is below this x calibration (1.05), (brk_lo_rel, brk_hi_rel] */
    float spring_max_A;    /* A: bound of the spring correction of a band (0.5), >= 0 */
    float jump_max_A;      /* A: a window maximum reached by a larger one-sample step is no sample (8), > 0 */
    float sample_min_rel;  /* 1: a sample below this x calibration is no breakaway (0.3), >= 0 */
    uint8_t still_n;       /* samples: still samples before a count change that counts (20), >= lag_n + window_n, >= 1 */
    uint8_t lag_n;         /* samples: the window ends this many before the count change (3), 0..3 */
    uint8_t window_n;      /* samples: the window's length (4), 1..4 */
} egrfw_prec_adapt_cfg_t;

/* Learned (kept across resets, saved in NVM); each value in [brk_lo_rel, brk_hi_rel] x the
 * calibration of its direction (breakaway open_A, close_A). */
typedef struct {
    float brk_A[2][EGRFW_ADAPT_BANDS];  /* A: breakaway above the elastic spring per direction (EGRFW_DIR_*) and band */
    float level_A[2];                   /* A: ... per direction, every band's samples (the breakaway level) */
} egrfw_prec_adapt_learned_t;

typedef struct {
    const egrfw_prec_adapt_cfg_t *cfg;
    egrfw_prec_adapt_learned_t learned;
    float cal_A[2];                    /* A: the calibrated breakaways per direction (breakaway open_A, close_A) */
    /* what the learned values give, worked out when they change (not every sample) */
    float spring_A[EGRFW_ADAPT_BANDS]; /* A: the spring correction of each band */
    float rel[2];                      /* 1: level / calibration - 1 per direction (0 for a zero calibration) */
    float hist[EGRFW_ADAPT_HIST];      /* A: measured current of the last learning samples (not cleared by reset) */
    float pos_last_pct;                /* %: measured position of the last sample */
    float still_pct;                   /* %: where the valve stood at the pending motion start */
    float peak_A;                      /* A: the pending motion start's window maximum, in its direction */
    uint8_t head;                      /* the slot of the next sample */
    uint8_t pending;                   /* 1: a motion start to learn from (egrfw_prec_adapt_take) */
    uint8_t opening;                   /* 1: the pending motion start opened */
    uint8_t still;                     /* still samples before this one (saturates) */
    uint8_t drift;                     /* 1: drifted (set at brk_hi_rel, kept down to heal_rel) */
} egrfw_prec_adapt_t;

/* EGRFW_OK or 1 + offsetof(egrfw_prec_adapt_cfg_t, failing field). Starts from the calibration. */
int32_t egrfw_prec_adapt_init(egrfw_prec_adapt_t *a, const egrfw_prec_adapt_cfg_t *cfg,
                              const egrfw_prec_brk_cfg_t *cal);
void egrfw_prec_adapt_reset(egrfw_prec_adapt_t *a);   /* transient state only */
void egrfw_prec_adapt_forget(egrfw_prec_adapt_t *a);  /* learned values back to the calibration */
/* EGRFW_OK (taken) or 1 + offsetof(egrfw_prec_adapt_learned_t, first value outside its
 * bounds or not finite) (refused, nothing taken). */
int32_t egrfw_prec_adapt_restore(egrfw_prec_adapt_t *a, const egrfw_prec_adapt_learned_t *l);
/* One position sample: pos_pct measured, i_A the measured current, learn (0, or a
 * non-finite current: nothing kept, the still spell starts over). A motion start after a
 * still spell whose window
 * maximum came by no step above jump_max_A becomes pending (a later one replaces it); the
 * return value is the pending flag. take learns from it (at a time of the caller's choice:
 * its cost is off the busy samples) with elastic_A the calibrated elastic spring at
 * egrfw_prec_adapt_still_pct, and clears it. */
uint8_t egrfw_prec_adapt_step(egrfw_prec_adapt_t *a, float pos_pct, float i_A, uint8_t learn);
void egrfw_prec_adapt_take(egrfw_prec_adapt_t *a, float elastic_A);
static inline float egrfw_prec_adapt_still_pct(const egrfw_prec_adapt_t *a)
{
    return a->still_pct;
}
/* the band of x_pct, 0..EGRFW_ADAPT_BANDS - 1 */
static inline uint8_t egrfw_prec_adapt_band(float x_pct)
{
    const float u = x_pct * (0.01f * (float)EGRFW_ADAPT_BANDS);
    return (u > 0.0f) ? (uint8_t)((u < (float)(EGRFW_ADAPT_BANDS - 1u)) ? u : (float)(EGRFW_ADAPT_BANDS - 1u)) : 0u;
}
/* 1: the breakaway level of direction dir over its calibration, - 1 */
static inline float egrfw_prec_adapt_rel(const egrfw_prec_adapt_t *a, uint8_t dir)
{
    return a->rel[dir & 1u];
}
/* A: the spring correction of band b (both directions) */
static inline float egrfw_prec_adapt_spring(const egrfw_prec_adapt_t *a, uint8_t b)
{
    return a->spring_A[b];
}
/* A: the breakaway level of direction dir */
static inline float egrfw_prec_adapt_level_A(const egrfw_prec_adapt_t *a, uint8_t dir)
{
    return a->learned.level_A[dir & 1u];
}
/* 1: drifted: both directions' levels reached brk_hi_rel (the symmetric drift at its
 * bound), and their mean stayed at heal_rel or above since */
static inline uint8_t egrfw_prec_adapt_drift(const egrfw_prec_adapt_t *a)
{
    return a->drift;
}
static inline const egrfw_prec_adapt_learned_t *egrfw_prec_adapt_learned(const egrfw_prec_adapt_t *a)
{
    return &a->learned;
}

#endif /* EGRFW_PREC_ADAPT_H */
