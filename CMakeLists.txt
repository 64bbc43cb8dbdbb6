cmake_minimum_required(VERSION 3.21)
project(gyrocal VERSION 0.3.0 DESCRIPTION "MEMS gyroscope calibration and compensation" LANGUAGES CXX)

option(GYROCAL_WERROR "Treat compiler warnings as errors" OFF)
option(GYROCAL_BUILD_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(GYROCAL_BUILD_BENCH "Build the benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(GYROCAL_BUILD_APPS "Build the gyrocal program" ON)
option(GYROCAL_SANITIZE "A sanitizer build (set by the asan preset): no package or lint tests" OFF)
option(GYROCAL_BUILD_PYTHON "Build the Python module (python/; pybind11-dev and python3-dev)" ON)
option(GYROCAL_FUZZ "Build the libFuzzer targets in tests/fuzz/ (clang with -fsanitize=fuzzer-no-link; the asan preset)" OFF)

if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
find_package(Boost 1.74 REQUIRED)  # header-only: Boost.Math's chi-squared quantiles
# The binary log readers' libraries (Debian's libsqlite3-dev, libbz2-dev, liblz4-dev, libzstd-dev)
# and the results database's PostgreSQL client (libpq-dev),
# linked by name so that the installed package's consumers link them the same way.
find_path(GYROCAL_PQ_INCLUDE libpq-fe.h PATH_SUFFIXES postgresql)
if(NOT GYROCAL_PQ_INCLUDE)
  message(FATAL_ERROR "libpq-fe.h not found: run scripts/install-deps")
endif()
foreach(lib IN ITEMS sqlite3 bz2 lz4 zstd pq)
  find_library(GYROCAL_LIB_${lib} NAMES ${lib})
  if(NOT GYROCAL_LIB_${lib})
    message(FATAL_ERROR "lib${lib} not found: run scripts/install-deps")
  endif()
endforeach()

# Warnings for gyrocal's own targets only; nothing global.
add_library(gyrocal_warnings INTERFACE)
target_compile_options(gyrocal_warnings INTERFACE -Wall -Wextra -Wpedantic -Wmissing-declarations
  $<$<BOOL:${GYROCAL_WERROR}>:-Werror>)

# Built-in data (device profiles, the source paper's tables) is compiled into the library so the
# program works from any folder.
set(GYROCAL_BUILTIN_DATA devices/paper.json devices/mpu6050.json devices/mpu6050-hand.json devices/bmi088.json paper/table1_outer_frame_means.csv
    paper/scale_matrix_published.csv paper/validation.csv firmware_costs.csv)
set(builtin_entries "")
foreach(name IN LISTS GYROCAL_BUILTIN_DATA)
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/${name} text)
  string(APPEND builtin_entries "    {\"${name}\", R\"gyrocal_data(${text})gyrocal_data\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS data/${name})
endforeach()
configure_file(cmake/builtin_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_data.cpp @ONLY)
# The compensation kernels' text, for the C headers that export writes (one definition with the
# runtime, which includes the same file).
# Three files, one text: the floating-point sections, the common one and the fixed-point ones.
set(GYROCAL_KERNELS "")
foreach(part kernels.inc kernels_common.inc kernels_fixed.inc)
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/include/gyrocal/runtime/${part} text)
  string(APPEND GYROCAL_KERNELS "${text}")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS include/gyrocal/runtime/${part})
endforeach()
configure_file(cmake/kernels_text.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/kernels_text.cpp @ONLY)
# The C header's template and the C of its parts that do not depend on the model.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/src/deploy/c_header.h.in GYROCAL_C_HEADER)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/src/deploy/c_header_parts.h.in GYROCAL_C_PARTS)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS src/deploy/c_header.h.in src/deploy/c_header_parts.h.in)
configure_file(cmake/c_header_text.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/c_header_text.cpp @ONLY)
configure_file(cmake/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/include/gyrocal/core/version.hpp @ONLY)

# The library by stage, in pipeline order (docs/architecture.md); each folder of src/ mirrors the
# one of include/gyrocal/ and may include only the stages before it (tests/check_layering.sh).
add_library(gyrocal
  src/core/error.cpp src/core/files.cpp src/core/number_text.cpp src/core/signals.cpp src/core/input_file.cpp src/core/buffer.cpp src/core/json.cpp src/core/random.cpp
  src/core/stats.cpp src/core/lsq.cpp src/core/parallel.cpp src/core/text.cpp src/core/csv_table.cpp src/core/text_table.cpp
  src/core/builtin_data.cpp src/core/sha256.cpp src/core/lm.cpp
  src/plan/series.cpp src/plan/plan.cpp src/plan/procedure.cpp src/plan/thermal_plan.cpp
  src/log/rate_log.cpp src/log/timing.cpp src/log/csv_parse.cpp src/log/csv_stream.cpp src/log/read_log.cpp src/log/write_log.cpp
  src/log/log_format.cpp src/log/byte_file.cpp src/log/sample_sink.cpp src/log/decompress.cpp src/log/chunk_queue.cpp
  src/log/crc32.cpp src/log/ros_imu.cpp src/log/ulog.cpp src/log/dataflash.cpp src/log/rosbag1.cpp src/log/rosbag2.cpp src/log/mcap.cpp
  src/sim/device.cpp src/sim/simulate.cpp src/sim/handheld.cpp
  src/segment/plan_alignment.cpp src/segment/plateau.cpp src/segment/segment.cpp src/segment/static_detect.cpp
  src/models/model.cpp src/models/linear.cpp src/models/asymmetric.cpp src/models/polynomial.cpp
  src/models/table.cpp src/models/network.cpp src/models/train.cpp src/models/vector_kernels.cpp src/models/predict_kernel.cpp src/models/nn.cpp src/models/registry.cpp src/models/handheld.cpp
  src/models/handheld_session.cpp src/models/multi_position.cpp src/models/ferraris.cpp src/models/thermal.cpp src/models/thermal_fit.cpp
  src/evaluate/validate.cpp src/evaluate/compare.cpp src/evaluate/metrics.cpp src/evaluate/turns.cpp src/evaluate/procedures.cpp
  src/evaluate/log_stats.cpp src/evaluate/thermal_check.cpp
  src/deploy/compensate.cpp src/deploy/export.cpp src/deploy/export_types.cpp src/deploy/forms.cpp
  src/deploy/form_linear.cpp src/deploy/form_asym.cpp src/deploy/form_poly.cpp src/deploy/form_table.cpp src/deploy/form_nn.cpp
  src/deploy/golden.cpp src/deploy/c_header.cpp src/deploy/accel_part.cpp src/deploy/chip_costs.cpp src/deploy/flight_params.cpp src/deploy/thermal_params.cpp src/deploy/thermal_part.cpp
  src/noise/allan.cpp src/noise/noise_terms.cpp src/noise/allan_report.cpp src/noise/allan_log.cpp
  src/report/gnuplot.cpp src/report/tables.cpp src/report/nn_plots.cpp src/report/allan_plot.cpp src/report/thermal_plot.cpp
  src/report/svg.cpp src/report/html.cpp src/report/calibration_report.cpp
  src/paper/reproduce.cpp
  src/acquire/lines.cpp src/acquire/record.cpp src/acquire/iio.cpp
  src/guide/guide.cpp
  src/batch/spec.cpp src/batch/unit.cpp src/batch/results_db.cpp src/batch/results_pg.cpp src/batch/batch.cpp src/batch/yield_report.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/generated/builtin_data.cpp ${CMAKE_CURRENT_BINARY_DIR}/generated/kernels_text.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/generated/c_header_text.cpp)
add_library(gyrocal::gyrocal ALIAS gyrocal)
# The vector kernels give the same bits on every instruction set only if no path fuses a multiply
# and an add (src/models/vector_kernels.hpp).
set_source_files_properties(src/models/vector_kernels.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
set_source_files_properties(src/models/predict_kernel.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=fast)
target_compile_features(gyrocal PUBLIC cxx_std_20)
target_include_directories(gyrocal PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(gyrocal PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE fmt::fmt $<BUILD_INTERFACE:Boost::headers> $<BUILD_INTERFACE:gyrocal_warnings> sqlite3 bz2 lz4 zstd pq)
target_include_directories(gyrocal PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${GYROCAL_PQ_INCLUDE})
set_target_properties(gyrocal PROPERTIES EXPORT_NAME gyrocal)
# Position-independent, so that the Python module (a shared object) links the very library the
# program links: one compiled copy of every computation, the same bits from both.
set_target_properties(gyrocal PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The compensation runtime alone (gyrocal/runtime/runtime.hpp): header-only, the standard library
# only, for a program that compensates with an exported model and needs none of the library.
add_library(gyrocal_runtime INTERFACE)
add_library(gyrocal::runtime ALIAS gyrocal_runtime)
target_compile_features(gyrocal_runtime INTERFACE cxx_std_17)
target_include_directories(gyrocal_runtime INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(gyrocal_runtime PROPERTIES EXPORT_NAME runtime)

if(GYROCAL_BUILD_APPS)
  find_package(CLI11 REQUIRED)
  add_executable(gyrocal_cli
    apps/main.cpp apps/common.cpp apps/progress.cpp apps/plan.cpp apps/simulate.cpp apps/segment.cpp apps/fit.cpp
    apps/validate.cpp apps/compensate.cpp apps/demo.cpp apps/reproduce.cpp apps/compare.cpp apps/metrics.cpp apps/allan.cpp
    apps/export.cpp apps/convert.cpp apps/stats.cpp apps/record.cpp apps/guide.cpp apps/report.cpp apps/batch.cpp
    apps/compare_procedures.cpp)
  set_target_properties(gyrocal_cli PROPERTIES OUTPUT_NAME gyrocal)
  target_link_libraries(gyrocal_cli PRIVATE gyrocal fmt::fmt CLI11::CLI11 gyrocal_warnings)
  install(TARGETS gyrocal_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()

install(TARGETS gyrocal gyrocal_runtime EXPORT gyrocalTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/gyrocal ${CMAKE_CURRENT_BINARY_DIR}/generated/include/gyrocal
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT gyrocalTargets NAMESPACE gyrocal:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gyrocal)
configure_package_config_file(cmake/gyrocalConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/gyrocalConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gyrocal)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/gyrocalConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/gyrocalConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/gyrocalConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/gyrocal)

if(GYROCAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# Not in a sanitizer build: the module would need the sanitizer's runtime preloaded into python3.
if(GYROCAL_BUILD_PYTHON AND NOT GYROCAL_SANITIZE)
  add_subdirectory(python)
endif()

if(GYROCAL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(GYROCAL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "GYROCAL_FUZZ needs clang (libFuzzer): use the asan preset")
  endif()
  add_subdirectory(tests/fuzz)
endif()
