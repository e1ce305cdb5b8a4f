# Compile flags of every Cortex-M4F image (sourced by check_target.sh and build_pil.sh):
# the product image and the PIL image are built from the same sources with these.
# shellcheck shell=bash
TARGET_ARCH=(-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard)
# -ffp-contract=off: nothing fused into VFMA, as in the host build (ISO C mode implies it
# already; said here so that a change of -std cannot change a rounding). -fno-math-errno:
# sqrtf is the VSQRT.F32 alone (the callers pass x > 0 only; no errno to set).
# -fno-inline-small-functions: a static function is inlined where it is called once, or
# where it is declared inline (the tick's helpers, egrfw_util.h), not everywhere it is
# small: 324 B less flash, the tick's instructions no more (bench/pil_cost.py).
# -fno-reorder-blocks: the blocks in source order, 216 B less flash for about 2 % more
# modelled cycles per tick (more taken branches; no more instructions). The one
# size-for-time trade of these flags: drop it first if the tick needs the cycles.
TARGET_CFLAGS=("${TARGET_ARCH[@]}" -std=c99 -Os -fno-inline-small-functions -fno-reorder-blocks -ffp-contract=off -fno-math-errno -ffunction-sections -fdata-sections
               -Wall -Wextra -Werror -Wdouble-promotion -Wconversion -Wshadow
               -DEGRFW_ETB_PID=0)  # the etb_pid peer is for the host's comparisons, not in the images
# Linker: no C start files (startup_cm4.c is the start-up), newlib-nano, unused sections dropped.
TARGET_LDFLAGS=("${TARGET_ARCH[@]}" -Os -nostartfiles --specs=nano.specs --specs=nosys.specs -Wl,--gc-sections)
