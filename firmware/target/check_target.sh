#!/usr/bin/env bash
# Cortex-M4F link check of the egrfw firmware library.
# Builds all library sources + target/main_target.c + target/calibration.c for Cortex-M4F
# (hard float): the product image (precision, flags.sh TARGET_PRODUCT_DEFS) and the full
# image (every mode), prints both against the budgets, and fails if the calibration is known
# to the compiler (folded), an image outgrows its guard or the RAM budget, or
# double-precision helpers, heap functions, disallowed libm functions or mutable globals in
# the library are found.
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
OBJCOPY=arm-none-eabi-objcopy
FLASH_BUDGET=16384  # the product image (precision): code and its calibration (egrfw_calibration, in flash)
FLASH_GUARD=24576  # 24 KB, the product image: measured 23,124 B (precision only, the calibration read at
                   # run time); the 16 KB budget is an open target, printed as such; growth beyond fails
FULL_GUARD=26624   # 26 KB, the full image (every mode, the lab's): measured 24,328 B; growth beyond fails
RAM_BUDGET=4096     # each image: data, bss and the stack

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
"${CC}" "${CFLAGS[@]}" -c "${HERE}/calibration.c" -o "${OUT}/calibration.o"
"${CC}" "${CFLAGS[@]}" -c "${HERE}/startup_cm4.c" -o "${OUT}/startup_cm4.o"

ELF_PLAIN="${OUT}/egrfw_target_plain.elf"
"${CC}" "${TARGET_LDFLAGS[@]}" -Wl,-T,"${HERE}/cm4.ld" \
    "${OUT}/startup_cm4.o" "${OUT}/main_target.o" "${OUT}/calibration.o" "${LIB_OBJS[@]}" -o "${ELF_PLAIN}"

# The LTO images: the sources -Os with link-time optimisation (the 20 kHz tick inlines
# across blocks; about 600 B smaller than -Os alone). Out of LTO: the start-up code
# (Reset_Handler runs before the FPU is enabled, so main must not be inlined into it) and
# the calibration (calibration.c: the code must not know its values, see below).
#   lto_image DIR NAME DEFS...: DIR/*.o, OUT/NAME.elf (+ .map, DIR/*.su), OUT/NAME_blank.elf
#   (the same code objects with the calibration erased, for the code-independence check)
lto_image() {
    local dir="$1" name="$2"
    shift 2
    local objs=("${OUT}/startup_cm4.o") src obj
    mkdir -p "${dir}"
    for src in "${FW}"/src/*.c "${HERE}/main_target.c"; do
        obj="${dir}/$(basename "${src%.c}").o"
        "${CC}" "${CFLAGS[@]}" "$@" -flto -c "${src}" -o "${obj}"
        objs+=("${obj}")
    done
    "${CC}" "${CFLAGS[@]}" "$@" -c "${HERE}/calibration.c" -o "${dir}/calibration.o.cal"
    "${CC}" "${CFLAGS[@]}" "$@" -DEGRFW_CAL_BLANK -c "${HERE}/calibration.c" -o "${dir}/calibration_blank.o.cal"
    # -fstack-usage: the frames of the link-time code generation, in DIR (bench/pil_cost.py's
    # stack bound); it changes no code.
    "${CC}" "${TARGET_LDFLAGS[@]}" -flto -fstack-usage -dumpdir "${dir}/" -Wl,-T,"${HERE}/cm4.ld" \
        -Wl,-Map,"${OUT}/${name}.map" "${objs[@]}" "${dir}/calibration.o.cal" -o "${OUT}/${name}.elf"
    "${CC}" "${TARGET_LDFLAGS[@]}" -flto -Wl,-T,"${HERE}/cm4.ld" \
        "${objs[@]}" "${dir}/calibration_blank.o.cal" -o "${OUT}/${name}_blank.elf"
}
# The product image: precision (TARGET_PRODUCT_DEFS of flags.sh), what is shipped and budgeted.
lto_image "${OUT}/lto" egrfw_target "${TARGET_PRODUCT_DEFS[@]}"
ELF="${OUT}/egrfw_target.elf"
# The full image: every mode (the lab's, for comparisons on the vehicle), informational.
lto_image "${OUT}/lto_full" egrfw_target_full
ELF_FULL="${OUT}/egrfw_target_full.elf"

# End-of-line image: the full image plus the bench identification routines
# (informational; the flash budget is for the product image).
"${CC}" "${CFLAGS[@]}" -DEGRFW_TARGET_WITH_IDENT -c "${HERE}/main_target.c" -o "${OUT}/main_target_ident.o"
ELF_ID="${OUT}/egrfw_target_ident.elf"
"${CC}" "${TARGET_LDFLAGS[@]}" -Wl,-T,"${HERE}/cm4.ld" \
    "${OUT}/startup_cm4.o" "${OUT}/main_target_ident.o" "${OUT}/calibration.o" "${LIB_OBJS[@]}" -o "${ELF_ID}"

# Processor-in-the-loop image (QEMU MPS2 AN386): the product image's sources, flags and
# start-up with the board glue (the link, stack painting, fault report) instead of main_target.c.
ELF_PIL="$(bash "${HERE}/build_pil.sh" "${OUT}/pil")"

# --- sizes -------------------------------------------------------------------
# image_size ELF DIR: sets flash, ram, cal, code, stack. The stack: the frames of the
# link-time code generation (-fstack-usage, DIR/*.su; every entry static). The image is one
# loop, no interrupts: main's frame and, on top, the deepest call chain below it, bounded by
# the two largest other frames (init -> its checks; the tick's helpers are shallower).
image_size() {
    local text data bss cal_hex stack_main stack_rest
    read -r text data bss < <("${SIZE}" "$1" | awk 'NR==2 {print $1, $2, $3}')
    flash=$((text + data))
    ram=$((data + bss))
    cal_hex=$("${NM}" -S "$1" | awk '$4 == "egrfw_calibration" {print $2}')
    cal=$((16#${cal_hex:-0}))
    code=$((flash - cal))
    stack_main=$(cat "$2"/*.su | awk -F'\t' '$1 ~ /:main$/ {print $2}' | sort -n | tail -1)
    stack_rest=$(cat "$2"/*.su | awk -F'\t' '$1 !~ /:main$/ {print $2}' | sort -n | tail -2 | awk '{s += $1} END {print s + 0}')
    stack=$(( ${stack_main:-0} + stack_rest + 8 ))  # + Reset_Handler's call into main
    stack_note="main ${stack_main:-0} B + deepest chain ${stack_rest} B + start-up 8 B"
}
echo "== arm-none-eabi-size ${ELF_FULL##*/} ${ELF##*/}"
"${SIZE}" "${ELF_FULL}" "${ELF}"
image_size "${ELF_FULL}" "${OUT}/lto_full"
full_flash=${flash}
full_ram_stack=$((ram + stack))
echo "full image flash=${flash} B (code ${code} B + calibration ${cal} B) ram=${ram} B, stack <= ${stack} B (${stack_note}): ram + stack ${full_ram_stack} B (every mode: the lab image; -Os -flto)"
image_size "${ELF}" "${OUT}/lto"
echo "firmware flash=${flash} B (code ${code} B + calibration ${cal} B) ram=${ram} B (product image: precision, current loop, supervisor, NVM; -Os -flto)"
echo "stack <= ${stack} B (${stack_note}); ram + stack = $((ram + stack)) B of ${RAM_BUDGET} B"
echo "budgets: product image flash ${flash} of ${FLASH_BUDGET} B, ram + stack $((ram + stack)) of ${RAM_BUDGET} B; full image flash ${full_flash} B (no budget: the lab's), ram + stack ${full_ram_stack} of ${RAM_BUDGET} B"
read -r ptext pdata pbss < <("${SIZE}" "${ELF_PLAIN}" | awk 'NR==2 {print $1, $2, $3}')
echo "without -flto: flash=$((ptext + pdata)) B ram=$((pdata + pbss)) B"
read -r itext idata ibss < <("${SIZE}" "${ELF_ID}" | awk 'NR==2 {print $1, $2, $3}')
echo "firmware+ident flash=$((itext + idata)) B ram=$((idata + ibss)) B (end-of-line image with the identification routines)"
read -r qtext qdata qbss < <("${SIZE}" "${ELF_PIL}" | awk 'NR==2 {print $1, $2, $3}')
echo "PIL image flash=$((qtext + qdata)) B ram=$((qdata + qbss)) B (the full image's code, every mode, + the MPS2 AN386 board glue: link, calibration download buffer, stack painting)"

echo "== library objects (before --gc-sections)"
"${SIZE}" "${LIB_OBJS[@]}"
lib_flash=$("${SIZE}" "${LIB_OBJS[@]}" | awk 'NR>1 {s += $1 + $2} END {print s}')
lib_ram=$("${SIZE}" "${LIB_OBJS[@]}" | awk 'NR>1 {s += $2 + $3} END {print s}')
echo "library flash=${lib_flash} B ram=${lib_ram} B"

# --- symbol checks -------------------------------------------------------------
syms="$("${NM}" "${ELF}" "${ELF_FULL}" "${ELF_PLAIN}" "${ELF_ID}" "${ELF_PIL}")"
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
callers="$("${OBJDUMP}" -d "${ELF}" "${ELF_FULL}" | awk '/^[0-9a-f]+ <.*>:/ {fn = $2} /bl.*<mem(cpy|set)>/ {print fn}' | sort -u | tr -d '<>:' | tr '\n' ' ')"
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
reset_fp="$(for e in "${ELF}" "${ELF_FULL}" "${ELF_PIL}"; do "${OBJDUMP}" -d "${e}" | awk '/<Reset_Handler>:/,/^$/' | awk -F'\t' 'NF >= 3 && $3 ~ /^v/ {print}'; done)"
if [ -n "${reset_fp}" ]; then
    echo "${reset_fp}"
    fail "floating-point instructions in Reset_Handler (before the FPU is enabled)"
fi

# The calibration is read at run time, not known to the compiler: in the product and the
# full image (1) the code bytes (everything but the .calibration section) are the same with
# the calibration erased (calibration.c EGRFW_CAL_BLANK), so no value of it is folded into the
# code, no init check or precomputation evaluated at build time; (2) the code loads the
# address of egrfw_calibration (the controller's cfg pointer is the calibration in flash, not
# a copy the compiler could see), no egrfw_ctrl_defaults is linked, and the table checker
# (egrfw_check_ranges) is there.
honest_calibration() {
    local elf="$1" blank="$2" cal_addr
    "${OBJCOPY}" -O binary -R .calibration "${elf}" "${elf%.elf}.code.bin"
    "${OBJCOPY}" -O binary -R .calibration "${blank}" "${blank%.elf}.code.bin"
    if ! cmp -s "${elf%.elf}.code.bin" "${blank%.elf}.code.bin"; then
        fail "${elf##*/}: the code changes with the calibration's values (folded at build time: build calibration.c without -flto)"
    fi
    cal_addr=$("${NM}" "${elf}" | awk '$3 == "egrfw_calibration" {print $1}')
    [ -n "${cal_addr}" ] || fail "${elf##*/}: no egrfw_calibration"
    if [ "$("${OBJDUMP}" -d "${elf}" | grep -ciE "\.word[[:space:]]+0x${cal_addr}\b" || true)" -eq 0 ]; then
        fail "${elf##*/}: no code loads the address of egrfw_calibration (0x${cal_addr})"
    fi
    if "${NM}" "${elf}" | awk '$3 == "egrfw_ctrl_defaults" {f = 1} END {exit !f}'; then
        fail "${elf##*/}: egrfw_ctrl_defaults linked (the calibration is egrfw_calibration alone)"
    fi
    "${NM}" "${elf}" | awk '$3 == "egrfw_check_ranges" {f = 1} END {exit !f}' || fail "${elf##*/}: no egrfw_check_ranges (init's range checks not on the target)"
}
honest_calibration "${ELF}" "${OUT}/egrfw_target_blank.elf"
honest_calibration "${ELF_FULL}" "${OUT}/egrfw_target_full_blank.elf"

# The product image is over the 16 KB budget (an open target, printed as such); the guards
# fail the check if an image grows further, the RAM budget holds for both images.
if [ "${flash}" -gt "${FLASH_GUARD}" ]; then
    fail "firmware flash ${flash} B (code ${code} B + calibration ${cal} B) exceeds the ${FLASH_GUARD} B guard"
fi
if [ "${full_flash}" -gt "${FULL_GUARD}" ]; then
    fail "full image flash ${full_flash} B exceeds the ${FULL_GUARD} B guard"
fi
if [ "${flash}" -gt "${FLASH_BUDGET}" ]; then
    echo "check_target: product image flash ${flash} B is over the ${FLASH_BUDGET} B budget by $((flash - FLASH_BUDGET)) B (open target)"
fi
if [ $((ram + stack)) -gt "${RAM_BUDGET}" ]; then
    fail "firmware ram ${ram} B + stack ${stack} B exceeds the ${RAM_BUDGET} B budget"
fi
if [ "${full_ram_stack}" -gt "${RAM_BUDGET}" ]; then
    fail "full image ram + stack ${full_ram_stack} B exceeds the ${RAM_BUDGET} B budget"
fi
echo "check_target: OK (calibration read at run time; no __aeabi_d*, no heap, no disallowed libm, no library globals; product image flash ${flash} B (budget ${FLASH_BUDGET}, guard ${FLASH_GUARD}), ram + stack $((ram + stack)) <= ${RAM_BUDGET} B; full image flash ${full_flash} B (guard ${FULL_GUARD}), ram + stack ${full_ram_stack} <= ${RAM_BUDGET} B)"
