find_package(benchmark REQUIRED)
add_executable(gyrocal_bench bench_gyrocal.cpp)
target_link_libraries(gyrocal_bench PRIVATE gyrocal benchmark::benchmark fmt::fmt gyrocal_warnings)
add_executable(gyrocal_read_bench read_log_bench.cpp)
target_link_libraries(gyrocal_read_bench PRIVATE gyrocal fmt::fmt gyrocal_warnings)
# The binary log readers against the CSV reader on the same samples (bench/compare_binary_read.sh).
add_executable(gyrocal_binlog_bench binary_log_bench.cpp)
target_include_directories(gyrocal_binlog_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(gyrocal_binlog_bench PRIVATE gyrocal fmt::fmt gyrocal_warnings sqlite3 bz2 lz4 zstd)
