# libFuzzer targets, one for every reader of untrusted input (built by the asan preset with clang:
# the library and the tests carry -fsanitize=fuzzer-no-link there, these link libFuzzer's main).
# tests/fuzz/run.sh makes their seed corpora from the project's own files and runs each for a while.
set(GYROCAL_FUZZ_TARGETS fuzz_log_csv fuzz_means_csv fuzz_plan_json fuzz_model_json fuzz_device_json
    fuzz_paper_tables fuzz_export fuzz_procedure_json fuzz_handheld_log)
foreach(target IN LISTS GYROCAL_FUZZ_TARGETS)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE gyrocal gyrocal_warnings)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
