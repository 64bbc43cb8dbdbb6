# gyrocal's Python module (docs/python.md): pybind11 over the library's public API, built when
# Debian's pybind11-dev and python3-dev are present (scripts/install-deps installs them).
#
# The package goes to BUILD/python/gyrocal/ (PYTHONPATH=BUILD/python imports it) and is installed
# where Debian's python3 finds it: PREFIX/lib/python3/dist-packages for /usr, else
# PREFIX/lib/python3.X/dist-packages (/usr/local: Debian's python3 looks there too).

# Debian's python3 (its numpy and pytest), not another one first on PATH.
if(NOT Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3.9 COMPONENTS Interpreter Development.Module)
if(Python_FOUND)
  find_package(pybind11 2.6 CONFIG)
endif()
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(WARNING "gyrocal's Python module is not built: pybind11-dev and python3-dev are missing "
                  "(scripts/install-deps installs them)")
  return()
endif()

pybind11_add_module(gyrocal_python MODULE NO_EXTRAS
  src/module.cpp src/log.cpp src/models.cpp src/export.cpp src/analysis.cpp)
set_target_properties(gyrocal_python PROPERTIES OUTPUT_NAME _gyrocal
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/gyrocal)
target_link_libraries(gyrocal_python PRIVATE gyrocal gyrocal_warnings)
foreach(file __init__.py __init__.pyi py.typed)
  configure_file(gyrocal/${file} ${CMAKE_BINARY_DIR}/python/gyrocal/${file} COPYONLY)
endforeach()

if(NOT GYROCAL_PYTHON_INSTALL_DIR)
  if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
    set(GYROCAL_PYTHON_INSTALL_DIR lib/python3/dist-packages)
  else()
    set(GYROCAL_PYTHON_INSTALL_DIR lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages)
  endif()
endif()
install(TARGETS gyrocal_python LIBRARY DESTINATION ${GYROCAL_PYTHON_INSTALL_DIR}/gyrocal)
install(FILES gyrocal/__init__.py gyrocal/__init__.pyi gyrocal/py.typed
  DESTINATION ${GYROCAL_PYTHON_INSTALL_DIR}/gyrocal)

if(GYROCAL_BUILD_TESTS AND GYROCAL_BUILD_APPS)
  add_test(NAME python_tests
    COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_tests PROPERTIES
    ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=${CMAKE_BINARY_DIR}/python;GYROCAL=$<TARGET_FILE:gyrocal_cli>;GYROCAL_SOURCE=${PROJECT_SOURCE_DIR}"
    TIMEOUT 1200)
endif()
