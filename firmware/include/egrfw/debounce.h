/* egrfw/debounce.h - debouncing of a monitor's test samples.
 *
 * Counter (persistent faults, like AUTOSAR Dem's counter-based debounce): each failed
 * sample adds inc (from 0 at least: a counter below 0 jumps up to it, so a fault is
 * detected as fast after a long pass as after power-up), each passed one subtracts dec,
 * within [pass_at, fail_at]; the result qualifies as failed at fail_at and as passed
 * (healed) at pass_at, and keeps its last qualification in between. A sample NONE (test
 * not run) leaves the counter.
 *
 * Window (intermittent faults): the failed samples within the last window_n samples (a
 * sliding window, the previous block weighted by the part of it still inside) qualify a
 * failure at fail_n and heal at pass_n or fewer. Time, not edges: a fault that chatters
 * counts the time it is present, not how often it toggles.
 */
#ifndef EGRFW_DEBOUNCE_H
#define EGRFW_DEBOUNCE_H

#include <stdint.h>
#include "egrfw/diag_types.h"

typedef struct {
    int16_t inc;                 /* samples: counter step of a failed sample, >= 1 */
    int16_t dec;                 /* samples: counter step of a passed sample, >= 1 */
    int16_t fail_at;             /* samples: qualified failed at or above, >= 1 */
    int16_t pass_at;             /* samples: qualified passed at or below, <= 0 */
} egrfw_debounce_cfg_t;

typedef struct {
    const egrfw_debounce_cfg_t *cfg;
    int16_t count;               /* debounce counter, pass_at..fail_at */
    uint8_t result;              /* qualified result: EGRFW_TEST_NONE (not yet), PASS or FAIL */
} egrfw_debounce_t;

int32_t egrfw_debounce_init(egrfw_debounce_t *d, const egrfw_debounce_cfg_t *cfg);
void egrfw_debounce_reset(egrfw_debounce_t *d);
/* sample: EGRFW_TEST_*. Returns the qualified result. */
uint8_t egrfw_debounce_step(egrfw_debounce_t *d, uint8_t sample);
/* n (>= 1) steps with the same sample at once: the result of n calls of egrfw_debounce_step. */
uint8_t egrfw_debounce_step_n(egrfw_debounce_t *d, uint8_t sample, uint8_t n);
/* Counter back to 0, the qualified result kept (the condition being judged started over). */
void egrfw_debounce_restart(egrfw_debounce_t *d);
/* 1 if a passed sample would change nothing: the counter at pass_at, the result passed (a
 * healthy monitor's usual tick; perf: the 20 kHz tick tests this inline and calls
 * egrfw_debounce_step only when it is 0). */
static inline uint8_t egrfw_debounce_settled(const egrfw_debounce_t *d)
{
    return (uint8_t)(d->count == d->cfg->pass_at && d->result == EGRFW_TEST_PASS);
}

typedef struct {
    uint16_t window_n;           /* samples: window length, samples, >= 1 */
    uint16_t fail_n;             /* samples: failed samples in the window that qualify a failure, 1..window_n */
    uint16_t pass_n;             /* samples: the failure heals at or below this many, < fail_n */
} egrfw_window_cfg_t;

typedef struct {
    const egrfw_window_cfg_t *cfg;
    uint16_t cur;                /* failed samples in the current block */
    uint16_t prev;               /* failed samples in the previous block */
    uint16_t pos;                /* samples into the current block */
    uint8_t result;              /* qualified result: EGRFW_TEST_* */
} egrfw_window_t;

int32_t egrfw_window_init(egrfw_window_t *w, const egrfw_window_cfg_t *cfg);
void egrfw_window_reset(egrfw_window_t *w);
/* One sample (every sample is time, NONE included). Returns the qualified result. */
uint8_t egrfw_window_step(egrfw_window_t *w, uint8_t sample);
/* Failed samples in the sliding window times window_n (the prev block pro rata). */
uint32_t egrfw_window_count(const egrfw_window_t *w);

#endif /* EGRFW_DEBOUNCE_H */
