find_package(GTest REQUIRED)
include(GoogleTest)
# Unit tests are laid out by the library's stages (tests/unit/STAGE/test_*.cpp).
add_executable(gyrocal_tests
  unit/core/test_core.cpp unit/plan/test_series_plan.cpp unit/log/test_log.cpp unit/sim/test_sim.cpp unit/sim/test_thermal_sim.cpp unit/segment/test_segment.cpp
  unit/models/test_linear.cpp unit/models/test_model_io.cpp unit/models/test_nn.cpp unit/models/test_raw_statistics.cpp unit/models/test_vector_kernels.cpp
  unit/models/test_asymmetric_polynomial.cpp unit/evaluate/test_compare.cpp unit/evaluate/test_metrics.cpp
  unit/noise/test_allan.cpp unit/deploy/test_compensate.cpp unit/paper/test_reproduce.cpp unit/core/test_files.cpp
  unit/acquire/test_lines.cpp unit/guide/test_guide.cpp unit/report/test_svg_html.cpp unit/batch/test_batch.cpp
  unit/report/test_gnuplot.cpp unit/deploy/test_export.cpp unit/models/test_handheld.cpp unit/core/test_lm_rotation.cpp unit/plan/test_procedure.cpp
  unit/sim/test_handheld_sim.cpp unit/segment/test_static_detect.cpp unit/sim/test_real_mpu6050.cpp
  unit/log/test_binary_logs.cpp unit/log/test_hostile_logs.cpp unit/evaluate/test_log_stats.cpp unit/evaluate/test_turns.cpp unit/evaluate/test_procedures.cpp
  unit/models/test_thermal.cpp unit/plan/test_thermal_plan.cpp)
target_link_libraries(gyrocal_tests PRIVATE gyrocal GTest::gtest_main fmt::fmt gyrocal_warnings sqlite3 bz2 lz4 zstd)
target_compile_definitions(gyrocal_tests PRIVATE GYROCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# src/ for the private headers a test reaches into (the binary readers' CRC-32)
target_include_directories(gyrocal_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
gtest_discover_tests(gyrocal_tests DISCOVERY_TIMEOUT 60)

if(GYROCAL_BUILD_APPS)
  add_test(NAME cli_end_to_end COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/cli_test.sh $<TARGET_FILE:gyrocal_cli>)
  add_test(NAME reliability COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/reliability_test.sh $<TARGET_FILE:gyrocal_cli>
           ${PROJECT_SOURCE_DIR}/data)
  set_tests_properties(cli_end_to_end PROPERTIES TIMEOUT 600)
  # Calibration without a rate table, on simulated sessions and the real MPU-6050 recordings.
  add_test(NAME handheld_end_to_end COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/handheld_test.sh $<TARGET_FILE:gyrocal_cli>
           ${CMAKE_CURRENT_SOURCE_DIR}/data/mpu6050-hand)
  set_tests_properties(handheld_end_to_end PROPERTIES TIMEOUT 600)
  # The binary log readers through the program, on the real files (../shared/logformats when there).
  add_test(NAME logformats_end_to_end COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/logformats_test.sh $<TARGET_FILE:gyrocal_cli>
           ${CMAKE_CURRENT_SOURCE_DIR}/data/logformats ${PROJECT_SOURCE_DIR}/../shared/logformats)
  set_tests_properties(logformats_end_to_end PROPERTIES TIMEOUT 300)
  # gyrocal record from devices on pseudo-terminals and a FIFO.
  add_test(NAME record_end_to_end COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/record_test.sh $<TARGET_FILE:gyrocal_cli>
           ${CMAKE_CURRENT_SOURCE_DIR}/data/mpu6050-hand)
  set_tests_properties(record_end_to_end PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
  # gyrocal report's pages in Chromium (headless).
  add_test(NAME report_end_to_end COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/report_test.sh $<TARGET_FILE:gyrocal_cli>)
  set_tests_properties(report_end_to_end PROPERTIES TIMEOUT 600)
  # gyrocal guide: simulated sessions on a pty, plain and on a terminal (tmux).
  add_test(NAME guide_end_to_end COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/guide_test.sh $<TARGET_FILE:gyrocal_cli>)
  set_tests_properties(guide_end_to_end PROPERTIES TIMEOUT 600 SKIP_RETURN_CODE 77)
  # Temperature end to end: a simulated chamber cycle, the fit, compensation, the stacks' parameters.
  add_test(NAME thermal_end_to_end COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/thermal_test.sh $<TARGET_FILE:gyrocal_cli>
           ${CMAKE_CURRENT_SOURCE_DIR}/data/mpu6050-hand ${CMAKE_CURRENT_SOURCE_DIR}/data/logformats)
  set_tests_properties(thermal_end_to_end PROPERTIES TIMEOUT 600)
  # gyrocal batch: a simulated line and a real recording, SQLite and a PostgreSQL server of its own.
  # (10 units in a sanitizer build, whose fits are some ten times slower: the same checks)
  if(GYROCAL_SANITIZE)
    set(batch_units 10)
  else()
    set(batch_units 30)
  endif()
  add_test(NAME batch_end_to_end COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/batch_test.sh $<TARGET_FILE:gyrocal_cli>
           ${CMAKE_CURRENT_SOURCE_DIR}/data/mpu6050-hand ${batch_units})
  set_tests_properties(batch_end_to_end PROPERTIES TIMEOUT 900)
  # Every model type as a C header: compiled by gcc, clang, g++ and clang++, self-tested here.
  add_test(NAME export_headers COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/export_test.sh $<TARGET_FILE:gyrocal_cli>
           ${CMAKE_CURRENT_BINARY_DIR}/export_headers)
  set_tests_properties(export_headers PROPERTIES TIMEOUT 600)
endif()

# The installed package, used by a project of its own (not in sanitizer builds, whose library
# needs the sanitizer runtime in every program that links it).
if(NOT GYROCAL_SANITIZE)
  add_test(NAME install_and_find_package
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package/install_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(install_and_find_package PROPERTIES TIMEOUT 300)
endif()

# gyrocal's Arduino sketch (firmware/arduino/gyrocal_stream) built by arduino-mk for an Uno, run on
# simavr's ATmega328P with an MPU-6050 of tests/avr/mpu6050_board.cpp serving the simulator's
# samples over I2C, its UART on a pty read by gyrocal record, and calibrated (tests/avr/stream_test.sh).
if(GYROCAL_BUILD_APPS AND NOT GYROCAL_SANITIZE)
  find_program(GYROCAL_AVR_GCC avr-gcc)
  find_file(GYROCAL_ARDUINO_MK Arduino.mk PATHS /usr/share/arduino NO_DEFAULT_PATH)
  find_path(GYROCAL_SIMAVR_INCLUDE simavr/sim_avr.h)
  find_library(GYROCAL_SIMAVR_LIB simavr)
  if(GYROCAL_AVR_GCC AND GYROCAL_ARDUINO_MK AND GYROCAL_SIMAVR_INCLUDE AND GYROCAL_SIMAVR_LIB)
    set(sketch ${PROJECT_SOURCE_DIR}/firmware/arduino/gyrocal_stream)
    set(sketch_build ${CMAKE_CURRENT_BINARY_DIR}/arduino)
    # Two builds: the sketch as shipped, and one asked for more than its serial link carries.
    add_custom_command(
      OUTPUT ${sketch_build}/default/gyrocal_stream.elf ${sketch_build}/overrun/gyrocal_stream.elf
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/avr/build_sketch.sh ${sketch} ${sketch_build}/default
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/avr/build_sketch.sh ${sketch} ${sketch_build}/overrun GYROCAL_ODR_HZ=1000
              GYROCAL_BAUD=115200
      DEPENDS ${sketch}/gyrocal_stream.ino ${sketch}/Makefile ${CMAKE_CURRENT_SOURCE_DIR}/avr/build_sketch.sh
      COMMENT "Building the Arduino sketch gyrocal_stream (arduino-mk)")
    add_custom_target(gyrocal_stream_sketch ALL DEPENDS ${sketch_build}/default/gyrocal_stream.elf)
    add_executable(mpu6050_board avr/mpu6050_board.cpp)
    target_include_directories(mpu6050_board SYSTEM PRIVATE ${GYROCAL_SIMAVR_INCLUDE})
    target_link_libraries(mpu6050_board PRIVATE ${GYROCAL_SIMAVR_LIB} util gyrocal_warnings)
    add_test(NAME arduino_stream
             COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/avr/stream_test.sh $<TARGET_FILE:gyrocal_cli>
                     $<TARGET_FILE:mpu6050_board> ${sketch_build})
    set_tests_properties(arduino_stream PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)
  else()
    message(WARNING "avr-gcc, arduino-mk or simavr missing (scripts/install-deps installs them): "
                    "the test arduino_stream fails")
    add_test(NAME arduino_stream COMMAND sh -c "echo 'arduino_stream: avr-gcc, arduino-mk and simavr are needed: scripts/install-deps' >&2; exit 1")
  endif()
endif()

# The stages' dependency rule (docs/architecture.md), and the check's own refusals.
add_test(NAME layering COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_layering.sh ${PROJECT_SOURCE_DIR})
add_test(NAME layering_check_refuses COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_layering_test.sh)

# Formatting and clang-tidy over every translation unit (needs the compile database of the
# release preset; not in sanitizer builds, whose flags clang-tidy does not take).
if(CMAKE_EXPORT_COMPILE_COMMANDS AND NOT GYROCAL_SANITIZE)
  add_test(NAME lint COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lint.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
  set_tests_properties(lint PROPERTIES TIMEOUT 1200)
endif()

# The exported C headers on emulated Cortex-M chips (tests/firmware/run.sh): built by
# arm-none-eabi-gcc for a Cortex-M4F and a Cortex-M0, run under qemu-system-arm, checked by
# firmware_check against the library. Not in sanitizer builds (the chips' code is not the host's).
add_executable(firmware_check firmware/firmware_check.cpp)
target_link_libraries(firmware_check PRIVATE gyrocal fmt::fmt gyrocal_warnings)
if(GYROCAL_BUILD_APPS AND NOT GYROCAL_SANITIZE)
  add_test(NAME firmware COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/firmware/run.sh $<TARGET_FILE:gyrocal_cli>
           $<TARGET_FILE:firmware_check> ${CMAKE_CURRENT_BINARY_DIR}/firmware)
  set_tests_properties(firmware PROPERTIES TIMEOUT 1200)
endif()
