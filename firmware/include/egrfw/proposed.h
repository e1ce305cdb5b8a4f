/* egrfw/proposed.h - the paper's proposed position controller (Section 3), 2 kHz.
 *
 * Position PI straight to the current reference (no speed loop, no D):
 *   e = ref - pos,  i_ref = ff + kp*e + I,  I += ki_eff*e*ts,
 * I frozen when ki_eff == 0, conditional integration + clamping so that
 * |i_ref| <= i_max.
 * Variable integral gain: band = max(band_rel*|ref|, band_floor_pct). Each
 * sample with |e| <= band increments the dwell counter; on the sample where the
 * counter reaches round(dwell_s/ts) (i.e. dwell_s of consecutive in-band
 * samples) ki_eff becomes ki_min. As soon as |e| > band, ki_eff = ki and the
 * counter restarts from 0.
 * Spring feed-forward ff_mode: 0 off, 1 opening table, 2 direction-aware
 * (opening table if e > 0, closing table if e < 0, last choice kept if e == 0).
 * Tables are indexed by the reference (%), values in A.
 */
#ifndef EGRFW_PROPOSED_H
#define EGRFW_PROPOSED_H

#include <stdint.h>
#include "egrfw/types.h"
#include "egrfw/pi.h"
#include "egrfw/table.h"

#define EGRFW_FF_OFF 0
#define EGRFW_FF_SINGLE 1
#define EGRFW_FF_DIRECTIONAL 2

typedef struct {
    float kp_A_per_pct;          /* 3 A/% on the default valve */
    float ki_A_per_pct_s;        /* 5 A/(% s) */
    float ki_min_A_per_pct_s;    /* 0 */
    float band_rel;              /* 0.05 (5 % of the reference) */
    float band_floor_pct;        /* minimum band, % */
    float dwell_s;               /* 0.2 s */
    uint8_t ff_mode;             /* EGRFW_FF_* */
    float i_max_A;               /* 20 A */
    float ts_s;                  /* 0.5e-3 s */
    egrfw_table_cfg_t ff_open;   /* spring current vs reference, opening (used by ff_mode 1, 2) */
    egrfw_table_cfg_t ff_close;  /* spring current vs reference, closing (used by ff_mode 2) */
} egrfw_proposed_cfg_t;

typedef struct {
    egrfw_proposed_cfg_t cfg;
    egrfw_pi_t pi;               /* PI core; pi.integ is I */
    uint32_t dwell_ticks;        /* round(dwell_s/ts_s) */
    uint32_t dwell_count;        /* consecutive in-band samples */
    float dwell_timer_s;         /* dwell_count*ts_s */
    float e;                     /* position error of the last step, % */
    float band_pct;              /* band of the last step, % */
    float ki_eff;                /* effective integral gain of the last step */
    float ff_A;                  /* feed-forward of the last step, A */
    float i_ref;                 /* current reference of the last step, A */
    uint8_t in_band;             /* 1 if |e| <= band in the last step */
    uint8_t ff_closing;          /* 1 if the closing table was used last */
} egrfw_proposed_t;

int egrfw_proposed_init(egrfw_proposed_t *p, const egrfw_proposed_cfg_t *cfg);
void egrfw_proposed_reset(egrfw_proposed_t *p);
/* Returns i_ref in A. */
float egrfw_proposed_step(egrfw_proposed_t *p, float ref_pct, float pos_pct);

#endif /* EGRFW_PROPOSED_H */
