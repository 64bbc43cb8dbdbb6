# A project that uses an installed gyrocal through its package config.
cmake_minimum_required(VERSION 3.21)
project(gyrocal_consumer LANGUAGES CXX)
find_package(gyrocal 0.3 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE gyrocal::gyrocal)
