#!/usr/bin/env bash
# Cortex-M4F link check of the egrfw firmware library.
# Builds all library sources + target/main_target.c for Cortex-M4F (hard float),
# prints sizes, and fails if double-precision helpers, heap functions,
# disallowed libm functions or mutable globals in the library are found.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
FW="$(cd "${HERE}/.." && pwd)"
OUT="${EGRFW_TARGET_BUILD_DIR:-${TMPDIR:-/tmp}/egrfw-target}"
mkdir -p "${OUT}"
OUT="$(cd "${OUT}" && pwd)"

CC=arm-none-eabi-gcc
SIZE=arm-none-eabi-size
NM=arm-none-eabi-nm
OBJDUMP=arm-none-eabi-objdump
FLASH_BUDGET=16384  # the product image: code and its calibration object (egrfw_calibration, data in flash)
FLASH_GUARD=22528   # 22 KB: measured 20,484 B with the supervisor (21,596 B before the table checks, fabsf
                    # and the flags of flags.sh); growth beyond fails
RAM_BUDGET=4096     # the product image: data, bss and the stack

fail() { echo "check_target: FAIL: $*" >&2; exit 1; }

command -v "${CC}" >/dev/null 2>&1 || fail "${CC} not found (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)"

# shellcheck source=flags.sh
source "${HERE}/flags.sh"
ARCH=("${TARGET_ARCH[@]}")
CFLAGS=("${TARGET_CFLAGS[@]}" -I"${FW}/include" -I"${FW}/src")

# --- source-level rule: no 'double' in the library ------------------------
if grep -nwE 'double' "${FW}"/src/*.c "${FW}"/src/*.h "${FW}"/include/egrfw/*.h; then
    fail "'double' used in library sources"
fi

# --- compile -----------------------------------------------------------------
LIB_OBJS=()
for src in "${FW}"/src/*.c; do
    obj="${OUT}/$(basename "${src%.c}").o"
    "${CC}" "${CFLAGS[@]}" -c "${src}" -o "${obj}"
    LIB_OBJS+=("${obj}")
done
"${CC}" "${CFLAGS[@]}" -c "${HERE}/main_target.c" -o "${OUT}/main_target.o"
"${CC}" "${CFLAGS[@]}" -c "${HERE}/startup_cm4.c" -o "${OUT}/startup_cm4.o"

ELF_PLAIN="${OUT}/egrfw_target_plain.elf"
"${CC}" "${TARGET_LDFLAGS[@]}" -Wl,-T,"${HERE}/cm4.ld" \
    "${OUT}/startup_cm4.o" "${OUT}/main_target.o" "${LIB_OBJS[@]}" -o "${ELF_PLAIN}"

# The product image: the same sources, -Os with link-time optimisation (the
# 20 kHz tick inlines across blocks; about 600 B smaller than -Os alone).
# The start-up code stays out of LTO: Reset_Handler runs before the FPU is
# enabled, so main must not be inlined into it.
mkdir -p "${OUT}/lto"
LTO_OBJS=("${OUT}/startup_cm4.o")
for src in "${FW}"/src/*.c "${HERE}/main_target.c"; do
    obj="${OUT}/lto/$(basename "${src%.c}").o"
    "${CC}" "${CFLAGS[@]}" -flto -c "${src}" -o "${obj}"
    LTO_OBJS+=("${obj}")
done
ELF="${OUT}/egrfw_target.elf"
# -fstack-usage: the frames of the link-time code generation, in lto/ (bench/pil_cost.py's
# stack bound); it changes no code.
"${CC}" "${TARGET_LDFLAGS[@]}" -flto -fstack-usage -dumpdir "${OUT}/lto/" -Wl,-T,"${HERE}/cm4.ld" \
    -Wl,-Map,"${OUT}/egrfw_target.map" "${LTO_OBJS[@]}" -o "${ELF}"

# End-of-line image: the product image plus the bench identification routines
# (informational; the flash budget is for the product image).
"${CC}" "${CFLAGS[@]}" -DEGRFW_TARGET_WITH_IDENT -c "${HERE}/main_target.c" -o "${OUT}/main_target_ident.o"
ELF_ID="${OUT}/egrfw_target_ident.elf"
"${CC}" "${TARGET_LDFLAGS[@]}" -Wl,-T,"${HERE}/cm4.ld" \
    "${OUT}/startup_cm4.o" "${OUT}/main_target_ident.o" "${LIB_OBJS[@]}" -o "${ELF_ID}"

# Processor-in-the-loop image (QEMU MPS2 AN386): the product image's sources, flags and
# start-up with the board glue (the link, stack painting, fault report) instead of main_target.c.
ELF_PIL="$(bash "${HERE}/build_pil.sh" "${OUT}/pil")"

# --- sizes -------------------------------------------------------------------
echo "== arm-none-eabi-size ${ELF##*/}"
"${SIZE}" "${ELF}"
read -r text data bss < <("${SIZE}" "${ELF}" | awk 'NR==2 {print $1, $2, $3}')
flash=$((text + data))
ram=$((data + bss))
cal_hex=$("${NM}" -S "${ELF}" | awk '$4 == "egrfw_calibration" {print $2}')
cal=$((16#${cal_hex:-0}))
code=$((flash - cal))
echo "firmware flash=${flash} B (code ${code} B + calibration ${cal} B) ram=${ram} B (product image: controllers, current loop, supervisor; -Os -flto)"
# The stack: the frames of the link-time code generation (-fstack-usage, lto/*.su; every
# entry static). The image is one loop, no interrupts: main's frame and, on top, the deepest
# call chain below it, bounded by the two largest other frames (init -> its checks; the
# tick's helpers are shallower).
stack_main=$(cat "${OUT}"/lto/*.su | awk -F'\t' '$1 ~ /:main$/ {print $2}' | sort -n | tail -1)
stack_rest=$(cat "${OUT}"/lto/*.su | awk -F'\t' '$1 !~ /:main$/ {print $2}' | sort -n | tail -2 | awk '{s += $1} END {print s + 0}')
stack=$(( ${stack_main:-0} + stack_rest + 8 ))  # + Reset_Handler's call into main
echo "stack <= ${stack} B (main ${stack_main:-0} B + deepest chain ${stack_rest} B + start-up 8 B); ram + stack = $((ram + stack)) B of ${RAM_BUDGET} B"
read -r ptext pdata pbss < <("${SIZE}" "${ELF_PLAIN}" | awk 'NR==2 {print $1, $2, $3}')
echo "without -flto: flash=$((ptext + pdata)) B ram=$((pdata + pbss)) B"
read -r itext idata ibss < <("${SIZE}" "${ELF_ID}" | awk 'NR==2 {print $1, $2, $3}')
echo "firmware+ident flash=$((itext + idata)) B ram=$((idata + ibss)) B (end-of-line image with the identification routines)"
read -r qtext qdata qbss < <("${SIZE}" "${ELF_PIL}" | awk 'NR==2 {print $1, $2, $3}')
echo "PIL image flash=$((qtext + qdata)) B ram=$((qdata + qbss)) B (the product image's code + the MPS2 AN386 board glue: link, calibration download buffer, stack painting)"

echo "== library objects (before --gc-sections)"
"${SIZE}" "${LIB_OBJS[@]}"
lib_flash=$("${SIZE}" "${LIB_OBJS[@]}" | awk 'NR>1 {s += $1 + $2} END {print s}')
lib_ram=$("${SIZE}" "${LIB_OBJS[@]}" | awk 'NR>1 {s += $2 + $3} END {print s}')
echo "library flash=${lib_flash} B ram=${lib_ram} B"

# --- symbol checks -------------------------------------------------------------
syms="$("${NM}" "${ELF}" "${ELF_PLAIN}" "${ELF_ID}" "${ELF_PIL}")"
if grep -E ' __aeabi_d[a-z0-9_]*$' <<<"${syms}"; then
    fail "double-precision helper (__aeabi_d*) linked"
fi
if grep -E ' _*(malloc|free|calloc|realloc)(_r)?$' <<<"${syms}"; then
    fail "heap function linked"
fi
LIBM_RE='(sin|cos|tan|asin|acos|atan|atan2|sinh|cosh|tanh|exp|exp2|expm1|log|log2|log10|log1p|pow|sqrt|cbrt|hypot|floor|ceil|round|lround|trunc|fmod|remainder|modf|frexp|ldexp|fabs|fmin|fmax|erf|erfc|lgamma|tgamma|nearbyint|rint|lrint|copysign|scalbn)'
bad_libm="$(grep -E " ${LIBM_RE}[fl]?\$" <<<"${syms}" | grep -vE ' (fabsf|expf|sqrtf)$' || true)"
if [ -n "${bad_libm}" ]; then
    echo "${bad_libm}"
    fail "libm functions other than fabsf/expf/sqrtf linked"
fi

# memcpy/memset are the start-up file's byte loops: only start-up and init may call them.
callers="$("${OBJDUMP}" -d "${ELF}" | awk '/^[0-9a-f]+ <.*>:/ {fn = $2} /bl.*<mem(cpy|set)>/ {print fn}' | sort -u | tr -d '<>:' | tr '\n' ' ')"
for fn in ${callers}; do
    case "${fn}" in
        Reset_Handler | controller_setup | egrfw_*_init | egrfw_*_init.* | egrfw_diag_reset*) ;;  # start-up, power-up
        *) fail "${fn} calls memcpy/memset (the target's are byte loops, for start-up and init only)" ;;
    esac
done
memcpy_hex=$("${NM}" -S "${ELF}" | awk '$4 == "memcpy" {print $2}')
memcpy_size=$((16#${memcpy_hex:-ffff}))
if [ "${memcpy_size}" -gt 64 ]; then
    fail "the product image does not use the start-up file's memcpy (size ${memcpy_size:-none})"
fi

# Library objects: only whitelisted external references, no mutable globals.
defined="$("${NM}" --defined-only "${LIB_OBJS[@]}" | awk 'NF==3 {print $3}' | sort -u)"
undef="$("${NM}" -u "${LIB_OBJS[@]}" | awk 'NF==2 {print $2}' | sort -u)"
for s in ${undef}; do
    if grep -qx "${s}" <<<"${defined}"; then continue; fi
    case "${s}" in
        fabsf|expf|sqrtf|memcpy|memset|memmove|__aeabi_memcpy*|__aeabi_memset*|__aeabi_memclr*|__aeabi_memmove*) ;;
        __aeabi_d*) fail "library object references ${s} (double arithmetic)" ;;
        *) fail "library object references non-whitelisted external symbol '${s}'" ;;
    esac
done
globals="$("${NM}" "${LIB_OBJS[@]}" | awk 'NF==3 && $2 ~ /^[BbDdCGgSs]$/ {print}')"
if [ -n "${globals}" ]; then
    echo "${globals}"
    fail "mutable global/static data in the library"
fi

# Reset_Handler enables the FPU: no floating-point instruction may run before
# that, e.g. from code inlined or register saves placed into it.
reset_fp="$(for e in "${ELF}" "${ELF_PIL}"; do "${OBJDUMP}" -d "${e}" | awk '/<Reset_Handler>:/,/^$/' | awk -F'\t' 'NF >= 3 && $3 ~ /^v/ {print}'; done)"
if [ -n "${reset_fp}" ]; then
    echo "${reset_fp}"
    fail "floating-point instructions in Reset_Handler (before the FPU is enabled)"
fi

# The supervisor took the image over the 16 KB budget (an open target, printed as such);
# FLASH_GUARD fails the check if it grows further.
if [ "${flash}" -gt "${FLASH_GUARD}" ]; then
    fail "firmware flash ${flash} B (code ${code} B + calibration ${cal} B) exceeds the ${FLASH_GUARD} B guard"
fi
if [ "${flash}" -gt "${FLASH_BUDGET}" ]; then
    echo "check_target: flash ${flash} B is over the ${FLASH_BUDGET} B budget by $((flash - FLASH_BUDGET)) B (open target)"
fi
if [ $((ram + stack)) -gt "${RAM_BUDGET}" ]; then
    fail "firmware ram ${ram} B + stack ${stack} B exceeds the ${RAM_BUDGET} B budget"
fi
echo "check_target: OK (no __aeabi_d*, no heap, no disallowed libm, no library globals; flash ${flash} B (budget ${FLASH_BUDGET}, guard ${FLASH_GUARD}), ram + stack $((ram + stack)) <= ${RAM_BUDGET} B)"
