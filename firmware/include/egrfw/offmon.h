/* egrfw/offmon.h - current-sensor offset step monitor, at the position task's rate (2 kHz).
 *
 * At a still valve there is no back-EMF and the armature obeys v - L di/dt = R i. The
 * electrical monitor's observed back-EMF c = v - R_nom i_meas - L_nom di_meas/dt (low-passed)
 * is then (R - R_nom) i - R_nom offset: while the valve stays still it changes only by the
 * resistance error times the change of the current, |dc| <= tol_rel R_nom |di|, and by what a valve
 * creeping below one count drives (creep_V). An offset that appears on the sensor moves c by
 * R_nom offset at once, whatever the current: failed, up to R_nom max_A; a larger change is the
 * valve moving with the counts frozen (the position monitor's). (At one operating point an offset and a
 * resistance error look alike; the change tells them apart. The electrical monitor's zero-point
 * tests judge the level.)
 * The change is taken from a reference (c, i) that follows slowly (ref_filt per sample), so
 * the winding's resistance drift over a long hold is none; the reference starts afresh when
 * the counts move, the bridge is off or a sample is not finite, and the debounce counter with it (a valve starting to
 * move shows c before the counts: the debounce outlasts the sensor's lag and one count).
 */
#ifndef EGRFW_OFFMON_H
#define EGRFW_OFFMON_H

#include <stdint.h>
#include "egrfw/diag_types.h"
#include "egrfw/debounce.h"

typedef struct {
    float tol_rel;               /* 1: resistance error |R - R_nom| at most, as a fraction of R_nom (production, temperature), [0, 10] */
    float creep_V;               /* V: change of c a still valve shows without an offset (creep, noise), V (> 0) */
    float max_A;                 /* A: the largest offset judged (a larger change of c than R_nom max_A is motion), A [1e-3, 1e3] */
    float ref_filt;              /* 1: the reference's low-pass coefficient per sample, [1e-6, 1] */
    uint16_t ref_n;              /* samples: counts unchanged this long, the reference is taken (>= 1) */
    uint16_t judge_n;            /* samples: ... and this long, the change is judged (>= ref_n) */
    egrfw_debounce_cfg_t deb;    /* 1: offset step, position-task samples */
} egrfw_offmon_cfg_t;

typedef struct {
    const egrfw_offmon_cfg_t *cfg;
    egrfw_debounce_t deb;        /* offset step */
    float c_ref_V;               /* reference of the observed back-EMF, V */
    float i_ref_A;               /* reference of the current, A */
    float tol_ohm;               /* ohm: tol_rel R_nom, from init */
    float max_V;                 /* V: max_A R_nom, from init */
    uint8_t have_ref;            /* 1: the reference holds a sample of this still period */
} egrfw_offmon_t;

/* r_ohm: the winding's calibrated resistance R_nom (the electrical monitor's), ohm (> 0) */
int32_t egrfw_offmon_init(egrfw_offmon_t *m, const egrfw_offmon_cfg_t *cfg, float r_ohm);
void egrfw_offmon_reset(egrfw_offmon_t *m);
/* One position-task sample. emf_V: the observed back-EMF (low-passed), V; i_A: the low-passed
 * measured current, A; still_n: samples since the counts last changed; on: the bridge drives.
 * Returns the qualified result (EGRFW_TEST_*). */
uint8_t egrfw_offmon_step(egrfw_offmon_t *m, float emf_V, float i_A, uint16_t still_n, uint8_t on);

#endif /* EGRFW_OFFMON_H */
