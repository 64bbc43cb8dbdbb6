# A project that uses an installed gyrocal through its package config.
cmake_minimum_required(VERSION 3.21)
project(gyrocal_consumer LANGUAGES CXX)
find_package(gyrocal 0.3 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE gyrocal::gyrocal)
# And one that takes only the header-only runtime: compiled as C++17, linked to nothing of gyrocal's.
add_executable(runtime_consumer runtime_main.cpp)
target_link_libraries(runtime_consumer PRIVATE gyrocal::runtime)
set_target_properties(runtime_consumer PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
