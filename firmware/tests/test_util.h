/* Shared helpers for the egrfw cmocka tests. */
#ifndef EGRFW_TEST_UTIL_H
#define EGRFW_TEST_UTIL_H

#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

static inline float t_absf(float x) { return x < 0.0f ? -x : x; }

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
