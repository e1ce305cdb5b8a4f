cmake_minimum_required(VERSION 3.16)
project(egrfw LANGUAGES C)

option(EGRFW_BUILD_TESTS "Build the egrfw cmocka unit tests" OFF)

set(EGRFW_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/src/check.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/adc.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/pi.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/table.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/current_loop.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/cascade.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/proposed.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/prec_speed.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/prec_emf.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/prec_approach.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/prec_brk.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/prec_inertia.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/prec_lag.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/prec_pulse.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/prec_gen.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/prec_hold.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/prec_adapt.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/precision.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/ctrl.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/ctrl_defaults.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/ident.c
  ${CMAKE_CURRENT_SOURCE_DIR}/src/etb_pid.c
)
# The supervisor's blocks (monitors, DTC memory, thermal model, end stops).
foreach(b debounce dtc thermal posmon elecmon offmon supplymon devmon jammon stickmon endstop clean diag diag_defaults)
  list(APPEND EGRFW_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/${b}.c)
endforeach()

# Public headers (e.g. for the cffi cdef build script of the parent project).
set(EGRFW_PUBLIC_HEADERS
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/types.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/adc.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/pi.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/table.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/current_loop.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/cascade.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/proposed.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/prec_hw.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/prec_speed.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/prec_emf.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/prec_approach.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/prec_brk.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/prec_inertia.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/prec_lag.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/prec_pulse.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/prec_gen.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/prec_hold.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/prec_adapt.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/precision.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/diag_types.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/debounce.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/dtc.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/dtc_table.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/thermal.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/posmon.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/elecmon.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/offmon.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/supplymon.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/devmon.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/jammon.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/stickmon.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/endstop.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/clean.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/diag.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/telemetry.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/nvm.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/ctrl.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/ident.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/etb_pid.h
  ${CMAKE_CURRENT_SOURCE_DIR}/include/egrfw/egrfw.h
)
set(EGRFW_PUBLIC_HEADERS ${EGRFW_PUBLIC_HEADERS} CACHE INTERNAL "egrfw public headers")
set(EGRFW_INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/include CACHE INTERNAL "egrfw include dir")

add_library(egrfw STATIC ${EGRFW_SOURCES})
add_library(egrfw::egrfw ALIAS egrfw)
target_include_directories(egrfw
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
set_target_properties(egrfw PROPERTIES
  C_STANDARD 99
  C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF
  POSITION_INDEPENDENT_CODE ON)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(egrfw PRIVATE
    -Wall -Wextra -Werror -Wdouble-promotion -Wconversion -Wshadow -Wstrict-prototypes)
endif()

if(EGRFW_BUILD_TESTS)
  enable_testing()
  find_package(PkgConfig QUIET)
  if(PKG_CONFIG_FOUND)
    pkg_check_modules(CMOCKA QUIET cmocka)
  endif()
  if(CMOCKA_FOUND)
    set(EGRFW_CMOCKA_LIBS ${CMOCKA_LINK_LIBRARIES})
    if(NOT EGRFW_CMOCKA_LIBS)
      set(EGRFW_CMOCKA_LIBS ${CMOCKA_LIBRARIES})
    endif()
    set(EGRFW_CMOCKA_INC ${CMOCKA_INCLUDE_DIRS})
  else()
    find_library(EGRFW_CMOCKA_LIBS NAMES cmocka)
    find_path(EGRFW_CMOCKA_INC NAMES cmocka.h)
    if(NOT EGRFW_CMOCKA_LIBS OR NOT EGRFW_CMOCKA_INC)
      message(FATAL_ERROR "cmocka not found (apt-get install libcmocka-dev)")
    endif()
  endif()

  file(GLOB EGRFW_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.c)
  set(EGRFW_TESTS "")
  foreach(src ${EGRFW_TEST_SOURCES})
    get_filename_component(name ${src} NAME_WE)
    string(REGEX REPLACE "^test_" "" name ${name})
    list(APPEND EGRFW_TESTS ${name})
  endforeach()
  foreach(t ${EGRFW_TESTS})
    add_executable(egrfw_test_${t} ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_${t}.c)
    target_link_libraries(egrfw_test_${t} PRIVATE egrfw ${EGRFW_CMOCKA_LIBS} m)
    target_include_directories(egrfw_test_${t} PRIVATE ${EGRFW_CMOCKA_INC} ${CMAKE_CURRENT_SOURCE_DIR}/src)
    set_target_properties(egrfw_test_${t} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
    if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
      target_compile_options(egrfw_test_${t} PRIVATE -Wall -Wextra -Werror -Wdouble-promotion)
    endif()
    add_test(NAME egrfw_${t} COMMAND egrfw_test_${t})
  endforeach()
endif()
