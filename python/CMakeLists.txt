# SPDX-License-Identifier: Apache-2.0
# The Python package `takens` (python/): this file builds its extension, takens._takens
# (src/module.cpp over Takens::app and Takens::sim), for TAKENS_PYTHON. It is the one build of
# the extension, reached two ways:
# - the project's own build: the module lands in <build>/python/takens beside copies of
#   python/takens/*, so PYTHONPATH=<build>/python imports the package; the CTest tests below use it.
# - pip or `python -m build` on python/ (setup.py): setuptools configures this project with only
#   the libraries and this target, builds target takens_python_module with TAKENS_PYTHON set to
#   the Python it runs and TAKENS_PYTHON_MODULE_DIR to its build folder, and packs the file.
set(TAKENS_PYTHON /usr/bin/python3 CACHE FILEPATH "Python the module is built for and tested with")
set(TAKENS_PYTHON_MODULE_DIR ${CMAKE_CURRENT_BINARY_DIR}/takens CACHE PATH
    "Where the extension module is written")
set(Python_EXECUTABLE ${TAKENS_PYTHON})
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG)
if(NOT pybind11_FOUND)
  message(FATAL_ERROR "pybind11 (Debian: pybind11-dev, python3-dev) not found: run "
                      "scripts/setup.sh, or configure with -DTAKENS_BUILD_PYTHON=OFF")
endif()

# NO_EXTRAS: no link-time optimisation (it doubles the link time for nothing measurable here).
pybind11_add_module(takens_python_module MODULE NO_EXTRAS src/module.cpp)
set_target_properties(takens_python_module PROPERTIES OUTPUT_NAME _takens
  LIBRARY_OUTPUT_DIRECTORY ${TAKENS_PYTHON_MODULE_DIR})
# takens.__version__ is the project's version (as the wheel's, which setup.py reads from the
# project() line of the top CMakeLists.txt).
target_link_libraries(takens_python_module PRIVATE Takens::app Takens::sim
  $<BUILD_INTERFACE:takens_warnings>)

# The pure-Python files beside the module (copied again when one changes).
foreach(f __init__.py _takens.pyi py.typed)
  configure_file(takens/${f} ${CMAKE_CURRENT_BINARY_DIR}/takens/${f} COPYONLY)
endforeach()
add_custom_target(takens_python ALL DEPENDS takens_python_module)

if(TAKENS_BUILD_TESTS)
  set(py_env "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};TAKENS_BIN=$<TARGET_FILE:takens_cli>"
             "TAKENS_SHARED_DATA=${TAKENS_SHARED_DATA};TAKENS_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
  set(pytest ${TAKENS_PYTHON} -m pytest -q -rs -p no:cacheprovider)
  # The Human3.6M tests skip, saying so, when TAKENS_SHARED_DATA/h36m is absent.
  add_test(NAME python.pytest COMMAND ${pytest} ${CMAKE_CURRENT_SOURCE_DIR}/tests
           --ignore=${CMAKE_CURRENT_SOURCE_DIR}/tests/test_gil.py)
  # Two threads' throughput against one: alone on the machine, so that both cores are free.
  add_test(NAME python.gil COMMAND ${pytest} ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_gil.py)
  set_tests_properties(python.gil PROPERTIES RUN_SERIAL TRUE)
  # python/README.md's examples, as doctests, from the repository's root (their paths).
  add_test(NAME python.readme COMMAND ${TAKENS_PYTHON} -m doctest -o ELLIPSIS
           -o NORMALIZE_WHITESPACE ${CMAKE_CURRENT_SOURCE_DIR}/README.md
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  # The top README's Python example, the same way.
  add_test(NAME python.front_readme COMMAND ${TAKENS_PYTHON} -m doctest -o ELLIPSIS
           -o NORMALIZE_WHITESPACE ${PROJECT_SOURCE_DIR}/README.md
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  # The documented installs, run as a user would: a copy of the sources with no build folder,
  # python/README's install commands in it (pip into a fresh venv), then its wheel commands
  # (python -m build, the wheel into another fresh venv); both compile the extension from
  # scratch (through this build's compiler launcher, e.g. ccache, when it has one).
  add_test(NAME python.install
           COMMAND ${TAKENS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/tests/install_check.py
                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/install-check
                   "${CMAKE_CXX_COMPILER_LAUNCHER}")
  set_tests_properties(python.pytest python.gil python.readme python.front_readme PROPERTIES
  ENVIRONMENT "${py_env}")
  set_tests_properties(python.pytest python.gil python.readme python.front_readme PROPERTIES
  TIMEOUT 300)
  set_tests_properties(python.install PROPERTIES TIMEOUT 1800)
endif()
