find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(gyrocal_tests
  test_series_plan.cpp test_log.cpp test_sim.cpp test_segment.cpp test_linear.cpp test_model_io.cpp test_nn.cpp test_reproduce.cpp test_linear_variants.cpp test_compare.cpp test_metrics.cpp test_allan.cpp)
target_link_libraries(gyrocal_tests PRIVATE gyrocal GTest::gtest_main fmt::fmt gyrocal_warnings)
target_compile_definitions(gyrocal_tests PRIVATE GYROCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(gyrocal_tests DISCOVERY_TIMEOUT 60)

if(GYROCAL_BUILD_APPS)
  add_test(NAME cli_end_to_end COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:gyrocal_cli>)
  set_tests_properties(cli_end_to_end PROPERTIES TIMEOUT 600)
endif()

# The installed package, used by a project of its own (not in sanitizer builds, whose library
# needs the sanitizer runtime in every program that links it).
if(NOT CMAKE_CXX_FLAGS MATCHES "sanitize")
  add_test(NAME install_and_find_package
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(install_and_find_package PROPERTIES TIMEOUT 300)
endif()
