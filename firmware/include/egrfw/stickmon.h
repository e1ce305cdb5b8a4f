/* egrfw/stickmon.h - breakaway learning and the sticking-valve warning, every position sample.
 *
 * When the position starts to change after still_n still samples, the current above the
 * spring (measured minus the calibrated spring current) lag_n samples before (the sensor's
 * lag) is the breakaway of that direction, if the current moved by no more than brk_min_A
 * over the two samples before (a slow ramp, not a controller's step); it is learned with
 * weight `learn`. A learned
 * breakaway above warn_ratio x its nominal value is a sticking valve (FAIL: a warning
 * before the valve fails to move; soot raises the breakaway long before it jams); it
 * heals below heal_ratio x nominal. The learned values are adaptation (kept in NVM).
 */
#ifndef EGRFW_STICKMON_H
#define EGRFW_STICKMON_H

#include <stdint.h>
#include "egrfw/diag_types.h"

#define EGRFW_STICK_HIST 8

typedef struct {
    float brk_nom_A;             /* A: nominal breakaway above the spring, A (> 0) */
    float warn_ratio;            /* 1: learned above warn_ratio x nominal: sticking (> 1, <= 10) */
    float heal_ratio;            /* 1: healed below heal_ratio x nominal ([0, warn_ratio)) */
    float learn;                 /* 1: weight of a new breakaway, (0, 1] */
    float brk_min_A;             /* A: a breakaway sample below this is no sticking evidence (ignored), A (>= 0) */
    uint16_t still_n;            /* samples: still samples before a motion start counts as a breakaway (>= 1; init: >= lag_n + 3) */
    uint8_t lag_n;               /* samples: breakaway current taken this many samples before the count change (< 6: two more samples judge the ramp) */
} egrfw_stickmon_cfg_t;

typedef struct {
    float brk_A[2];              /* learned breakaway above the spring: [0] opening, [1] closing, A */
} egrfw_stickmon_nvm_t;

typedef struct {
    const egrfw_stickmon_cfg_t *cfg;
    egrfw_stickmon_nvm_t learned;    /* adaptation (survives resets, saved in NVM) */
    float hist[EGRFW_STICK_HIST];    /* current above the spring of the last samples, A */
    uint16_t still;              /* still samples before this one */
    uint16_t last_adc;           /* last position reading, counts */
    uint8_t head;                /* next slot of hist */
    uint8_t have_last;           /* 1: last_adc is valid */
    uint8_t result;              /* EGRFW_TEST_FAIL: sticking */
    uint8_t drift;               /* 1: the controller's adaptation has its learned friction at its bound */
} egrfw_stickmon_t;

/* Validates cfg; learned values at nominal. */
int32_t egrfw_stickmon_init(egrfw_stickmon_t *m, const egrfw_stickmon_cfg_t *cfg);
/* Transient state only: the learned breakaways stay. */
void egrfw_stickmon_reset(egrfw_stickmon_t *m);
/* spring_A: NaN if not calibrated (no learning); enable: performance conditions hold. */
void egrfw_stickmon_step(egrfw_stickmon_t *m, uint16_t adc, float i_meas_A, float spring_A, uint8_t enable);
/* The controller's adaptation: drift 1 while its learned friction sits at its bound (a
 * sticking valve, judged with the monitor's own estimate; 0 heals it as that does). */
static inline void egrfw_stickmon_drift(egrfw_stickmon_t *m, uint8_t drift)
{
    m->drift = drift;
}
void egrfw_stickmon_save(const egrfw_stickmon_t *m, egrfw_stickmon_nvm_t *nvm);
/* Returns EGRFW_OK or 1 + the offset in egrfw_stickmon_nvm_t of the bad value (kept out). */
int32_t egrfw_stickmon_restore(egrfw_stickmon_t *m, const egrfw_stickmon_nvm_t *nvm);

#endif /* EGRFW_STICKMON_H */
