# SPDX-License-Identifier: Apache-2.0
# See CMakeLists.txt. Arguments: BUILD (a Takens build tree, built), WORK, SOURCE, HERE,
# CMAKE_GENERATOR, CXX, LIBDIR and DOCDIR (GNUInstallDirs' CMAKE_INSTALL_LIBDIR, _DOCDIR).
include(${HERE}/common.cmake)
set(prefix ${WORK}/prefix)
file(REMOVE_RECURSE ${WORK})
run("cmake --install" ${CMAKE_COMMAND} --install ${BUILD} --prefix ${prefix})
set(pcs ${prefix}/${LIBDIR}/pkgconfig/takens.pc)
foreach(f bin/takens include/takens/stream/anticipator.hpp include/takens/sim/log.hpp include/takens/app/replay.hpp
          include/takens/app/version.hpp include/takens/drivers/frame_assembler.hpp ${LIBDIR}/cmake/Takens/TakensConfig.cmake
          ${LIBDIR}/pkgconfig/takens.pc ${DOCDIR}/LICENSE ${DOCDIR}/NOTICE
          ${DOCDIR}/LICENSES/MIT.txt ${DOCDIR}/LICENSES/GPL-2.0-or-later.txt)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
# The generated version header, not its template.
if(EXISTS ${prefix}/include/takens/app/version.hpp.in)
  message(FATAL_ERROR "installed: include/takens/app/version.hpp.in")
endif()

# examples/downstream against the prefix: builds, runs, prints one finite number.
run("downstream configure" ${CMAKE_COMMAND} -S ${SOURCE}/examples/downstream -B ${WORK}/downstream
    -G ${CMAKE_GENERATOR} -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_PREFIX_PATH=${prefix})
run("downstream build" ${CMAKE_COMMAND} --build ${WORK}/downstream)
run("downstream run" ${WORK}/downstream/forecast)
if(NOT run_out MATCHES "^[0-9.e+-]+\n$")
  message(FATAL_ERROR "downstream printed '${run_out}', not a number")
endif()
set(cmake_number "${run_out}")

# The same file through pkg-config (takens.pc).
get_filename_component(pcdir ${pcs} DIRECTORY)
find_program(PKG_CONFIG pkg-config REQUIRED)
set(ENV{PKG_CONFIG_PATH} ${pcdir})
run("pkg-config takens" ${PKG_CONFIG} --cflags takens)
separate_arguments(cflags UNIX_COMMAND "${run_out}")
run("compile with pkg-config" ${CXX} -std=c++20 -O2 ${cflags}
    ${SOURCE}/examples/downstream/forecast.cpp -o ${WORK}/forecast-pc)
run("pkg-config build run" ${WORK}/forecast-pc)
if(NOT run_out STREQUAL cmake_number)
  message(FATAL_ERROR "pkg-config build printed '${run_out}', the CMake one '${cmake_number}'")
endif()
run("pkg-config takens-app takens-drivers" ${PKG_CONFIG} --libs takens-app takens-drivers)
if(NOT run_out MATCHES "-ltakens_app" OR NOT run_out MATCHES "-ltakens_sim" OR NOT run_out MATCHES "-ltakens_drivers")
  message(FATAL_ERROR "pkg-config --libs takens-sim takens-drivers: ${run_out}")
endif()

# Components sim and drivers: a program linking both builds and runs.
run("components configure" ${CMAKE_COMMAND} -S ${HERE}/components -B ${WORK}/components
    -G ${CMAKE_GENERATOR} -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_PREFIX_PATH=${prefix})
run("components build" ${CMAKE_COMMAND} --build ${WORK}/components)
run("components run" ${WORK}/components/components)

# What must fail: a newer minor version (SameMinorVersion), an unknown component.
foreach(case "VERSION=0.2" "COMPONENTS=nonsense")
  execute_process(COMMAND ${CMAKE_COMMAND} -S ${HERE}/components -B ${WORK}/fail -D${case}
                  -G ${CMAKE_GENERATOR} -DCMAKE_PREFIX_PATH=${prefix}
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
  if(rc EQUAL 0 OR NOT err MATCHES "Takens")
    message(FATAL_ERROR "find_package(Takens ${case}) did not fail with a message:\n${err}")
  endif()
  file(REMOVE_RECURSE ${WORK}/fail)
endforeach()
# The README's C++ example is a run of this program's lines, verbatim (so what it shows is
# compiled and run).
file(READ ${SOURCE}/examples/downstream/forecast.cpp program)
file(READ ${SOURCE}/README.md readme)
string(FIND "${readme}" "```cpp\n" at)
if(at EQUAL -1)
  message(FATAL_ERROR "README.md has no ```cpp example")
endif()
math(EXPR at "${at} + 7")
string(SUBSTRING "${readme}" ${at} -1 example)
string(FIND "${example}" "```" end)
string(SUBSTRING "${example}" 0 ${end} example)
string(FIND "${program}" "${example}" at)
if(at EQUAL -1 OR example STREQUAL "")
  message(FATAL_ERROR "README.md's C++ example is not lines of examples/downstream/forecast.cpp "
                      "verbatim:\n${example}")
endif()
message(STATUS "install + downstream ok: ${cmake_number}")
