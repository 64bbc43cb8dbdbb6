# libFuzzer targets, one for every reader of untrusted input (built by the asan preset with clang:
# the library and the tests carry -fsanitize=fuzzer-no-link there, these link libFuzzer's main).
# tests/fuzz/run.sh makes their seed corpora from the project's own files and runs each for a while.
set(GYROCAL_FUZZ_TARGETS fuzz_log_csv fuzz_means_csv fuzz_plan_json fuzz_model_json fuzz_device_json
    fuzz_paper_tables fuzz_export fuzz_procedure_json fuzz_handheld_log fuzz_thermal_model fuzz_capture_csv
    fuzz_serial_lines fuzz_iio_scan fuzz_guide_session fuzz_report_inputs fuzz_batch_spec)
foreach(target IN LISTS GYROCAL_FUZZ_TARGETS)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE gyrocal gyrocal_warnings)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()

# The binary log readers: one target each, from one source.
foreach(format_topic IN ITEMS "ulog|sensor_combined" "dataflash|GYR" "rosbag1|/imu" "rosbag2_sqlite3|/imu" "mcap|/imu")
  string(REPLACE "|" ";" parts "${format_topic}")
  list(GET parts 0 format)
  list(GET parts 1 topic)
  set(target fuzz_${format})
  add_executable(${target} fuzz_binary_log.cpp)
  target_compile_definitions(${target} PRIVATE GYROCAL_FUZZ_FORMAT=${format} GYROCAL_FUZZ_SECOND_TOPIC="${topic}")
  target_link_libraries(${target} PRIVATE gyrocal gyrocal_warnings)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()

# Writes the binary targets' seeds (small files of each format, from tests/support/log_writers.hpp).
add_executable(fuzz_binary_seeds fuzz_binary_seeds.cpp)
target_compile_features(fuzz_binary_seeds PRIVATE cxx_std_20)
target_link_libraries(fuzz_binary_seeds PRIVATE gyrocal_warnings sqlite3 bz2 lz4 zstd)
