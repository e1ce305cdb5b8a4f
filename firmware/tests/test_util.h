/* Shared helpers for the egrfw cmocka tests. */
#ifndef EGRFW_TEST_UTIL_H
#define EGRFW_TEST_UTIL_H

#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include "egrfw/types.h"

static inline float t_absf(float x) { return x < 0.0f ? -x : x; }

/* HAL inputs of a valve standing still at ADC reading adc, 12 V, bench speed sensor present */
static inline egrfw_inputs_t t_still_at(uint16_t adc)
{
    egrfw_inputs_t in;
    in.pos_adc = adc;
    in.current_A = 0.0f;
    in.vbat_V = 12.0f;
    in.speed_radps = 0.0f;
    in.speed_valid = 1u;
    return in;
}

/* float comparison without implicit double promotion */
#define ASSERT_NEAR(a, b, eps)                                                              \
    do {                                                                                    \
        const float a_ = (a);                                                               \
        const float b_ = (b);                                                               \
        if (!(t_absf(a_ - b_) <= (eps))) {                                                  \
            print_error("ASSERT_NEAR failed: %s = %.9g, %s = %.9g\n", #a, (double)a_, #b,  \
                        (double)b_);                                                        \
            fail();                                                                         \
        }                                                                                   \
    } while (0)

#endif
