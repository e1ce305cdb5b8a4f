/* Software-in-the-loop bench: the firmware identification routines
 * (egrfw/ident.h) against the plant, one call per run.
 *
 * Period k: sample the sensors, one 20 kHz ident tick, hold the voltage over
 * the period. Every decim-th period one log row is written: the bench channels
 * a real test bench would record. current_A is the mean of the measured
 * current over the decim periods of the row (anti-alias), the others are the
 * values at the row's last period. The run stops when the procedure is DONE or
 * ABORTED (after tail periods) or after n_max periods.
 */
#ifndef EGR_SIL_IDENT_H
#define EGR_SIL_IDENT_H

#include <stddef.h>
#include <stdint.h>
#include "egr_plant.h"
#include "egrfw/ident.h"

typedef struct {
    double *time_s;
    double *current_A;       /* measured current (shunt), row mean */
    double *position_pct;    /* position as the firmware reads it from the ADC */
    double *duty;
    double *vbat_V;
    double *speed_rpm;       /* bench speed sensor */
    uint32_t *phase;         /* egrfw_ident_t.code */
    double *position_true_pct; /* plant truth (may be NULL) */
} egr_sil_ident_log_t;

/* Returns the number of log rows written (<= n_rows). */
size_t egr_sil_ident_run(const egr_plant_model_t *m, egr_plant_state_t *s, egrfw_ident_t *id,
                         size_t n_max, uint32_t decim, uint32_t tail, size_t n_rows,
                         const egr_sil_ident_log_t *log);

#endif
