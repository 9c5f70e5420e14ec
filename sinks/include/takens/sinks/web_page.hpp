// SPDX-License-Identifier: Apache-2.0
// The live view's page: sinks/web/index.html with style.css and app.js put inline, compiled into
// the program at build time (sinks/embed_web.cmake writes the bytes into a generated .cpp), so
// that one path, /, serves everything and nothing is fetched at run time.
#pragma once

#include <string_view>

namespace takens::sinks {

std::string_view web_page();

}  // namespace takens::sinks
