# SPDX-License-Identifier: Apache-2.0
# Takens::sinks: where forecasts go besides stdout: the live view (an HTTP server for
# the page and its Server-Sent Events, on GNU libmicrohttpd) and OSC over UDP (liblo).
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBLO REQUIRED IMPORTED_TARGET liblo)
# 0.9.73: MHD_RF_HTTP_1_0_COMPATIBLE_STRICT (the event stream without chunked coding). Its
# header at build time; the library itself is dlopened by its soname when a server starts
# (event_server.cpp), so that GnuTLS, which it links, is not loaded at every start of `takens`.
pkg_check_modules(MICROHTTPD REQUIRED IMPORTED_TARGET libmicrohttpd>=0.9.73)
find_library(TAKENS_MICROHTTPD_LIBRARY NAMES microhttpd HINTS ${MICROHTTPD_LIBRARY_DIRS} REQUIRED)
get_filename_component(microhttpd_real ${TAKENS_MICROHTTPD_LIBRARY} REALPATH)
get_filename_component(microhttpd_real ${microhttpd_real} NAME)
if(NOT microhttpd_real MATCHES "^(libmicrohttpd\\.so\\.[0-9]+)")
  message(FATAL_ERROR "libmicrohttpd: no soname in ${TAKENS_MICROHTTPD_LIBRARY} (${microhttpd_real})")
endif()
set(TAKENS_MICROHTTPD_SONAME ${CMAKE_MATCH_1})
find_package(Threads REQUIRED)

# The page (sinks/web/) compiled in: a generated .cpp holding its bytes.
set(web_files ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html ${CMAKE_CURRENT_SOURCE_DIR}/web/style.css
  ${CMAKE_CURRENT_SOURCE_DIR}/web/app.js)
set(web_cpp ${CMAKE_CURRENT_BINARY_DIR}/web_page.cpp)
add_custom_command(OUTPUT ${web_cpp}
  COMMAND ${CMAKE_COMMAND} -DWEB_DIR=${CMAKE_CURRENT_SOURCE_DIR}/web -DOUT=${web_cpp}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_web.cmake
  DEPENDS ${web_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_web.cmake
  COMMENT "Embedding sinks/web into web_page.cpp")

add_library(takens_sinks STATIC
  src/event_json.cpp
  src/event_server.cpp
  src/osc_sender.cpp
  src/live_outputs.cpp
  ${web_cpp}
)
add_library(Takens::sinks ALIAS takens_sinks)
target_include_directories(takens_sinks PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_compile_features(takens_sinks PUBLIC cxx_std_20)
target_link_libraries(takens_sinks PUBLIC Threads::Threads
  PRIVATE takens_warnings nlohmann_json::nlohmann_json PkgConfig::LIBLO ${CMAKE_DL_LIBS})
target_include_directories(takens_sinks PRIVATE
  $<TARGET_PROPERTY:PkgConfig::MICROHTTPD,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_definitions(takens_sinks PRIVATE
  TAKENS_MICROHTTPD_SONAME="${TAKENS_MICROHTTPD_SONAME}")
