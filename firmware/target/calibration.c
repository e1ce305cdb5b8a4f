/* The calibration of the target images: one const object in flash, in its own section at a
 * fixed address (cm4.ld: right after the vector table), what an A2L points into and what a
 * calibration tool writes. Its own translation unit, compiled WITHOUT link-time optimisation
 * (check_target.sh, egrctl a2l): the code is built not knowing the values, so every init check
 * and every precomputation of init runs on the target, on the calibration in flash (a
 * calibration changed there is checked and used, not skipped or left stale). check_target.sh
 * links the product image a second time with EGRFW_CAL_BLANK (erased flash) and requires
 * the same code bytes.
 * The values: the library's defaults (ctrl_defaults.inc; the mode the build's default,
 * EGRFW_MODE_DEFAULT), or erased flash for the code-independence check. */
#include "egrfw/egrfw.h"

const egrfw_ctrl_cfg_t egrfw_calibration __attribute__((section(".calibration"))) =
#ifdef EGRFW_CAL_BLANK
    {0};
#else
#include "ctrl_defaults.inc"
;
#endif
