# The Python package (python/, issue 14) inside the CMake build: target takens_python makes a
# virtual environment of Debian's Python (TAKENS_PYTHON, /usr/bin/python3; --system-site-packages
# for numpy, pybind11, pytest, matplotlib) in <build>/python/venv and pip-installs ./python into
# it offline (--no-build-isolation --no-index), linking the libtakens_app.a and libtakens_sim.a this build made; the
# CTest test python.pytest runs python/tests with it. Users install it with
# `pip install --no-build-isolation ./python` (python/README.md).
set(TAKENS_PYTHON /usr/bin/python3 CACHE FILEPATH "Python the package is built for and tested with")
execute_process(COMMAND ${TAKENS_PYTHON} -c "import numpy, pybind11, setuptools"
                RESULT_VARIABLE py_ok OUTPUT_QUIET ERROR_QUIET)
if(NOT py_ok EQUAL 0)
  message(FATAL_ERROR "${TAKENS_PYTHON} lacks numpy, pybind11 or setuptools: run scripts/setup.sh, "
                      "or configure with -DTAKENS_BUILD_PYTHON=OFF")
endif()

set(venv ${CMAKE_CURRENT_BINARY_DIR}/venv)
set(stamp ${CMAKE_CURRENT_BINARY_DIR}/installed.stamp)
file(GLOB_RECURSE py_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/takens/*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp ${PROJECT_SOURCE_DIR}/lib/include/*.hpp
     ${PROJECT_SOURCE_DIR}/sim/include/*.hpp ${PROJECT_SOURCE_DIR}/app/include/*.hpp)
add_custom_command(OUTPUT ${stamp}
  COMMAND ${TAKENS_PYTHON} -m venv --system-site-packages ${venv}
  COMMAND ${CMAKE_COMMAND} -E env TAKENS_SIM_LIBRARY=$<TARGET_FILE:takens_sim>
          TAKENS_APP_LIBRARY=$<TARGET_FILE:takens_app>
          TAKENS_PY_BUILD_DIR=${CMAKE_CURRENT_BINARY_DIR}/setuptools
          ${venv}/bin/python -m pip install --quiet --no-build-isolation --no-deps --no-index
          --no-cache-dir --disable-pip-version-check ${CMAKE_CURRENT_SOURCE_DIR}
  COMMAND ${CMAKE_COMMAND} -E touch ${stamp}
  DEPENDS ${py_sources} ${CMAKE_CURRENT_SOURCE_DIR}/setup.py ${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml
          takens_sim takens_app
  COMMENT "pip install ./python into ${venv}"
  VERBATIM)
add_custom_target(takens_python ALL DEPENDS ${stamp})

if(TAKENS_BUILD_TESTS)
  # The Human3.6M test skips, saying so, when TAKENS_SHARED_DATA/h36m is absent.
  add_test(NAME python.pytest
    COMMAND ${venv}/bin/python -m pytest -q -rs -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python.pytest PROPERTIES TIMEOUT 300 ENVIRONMENT
    "TAKENS_BIN=$<TARGET_FILE:takens_cli>;TAKENS_SHARED_DATA=${TAKENS_SHARED_DATA};TAKENS_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endif()
