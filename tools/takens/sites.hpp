// SPDX-License-Identifier: Apache-2.0
// Site lists on the command line: a site set (M1, M5, M17) or comma-separated site names.
#pragma once

#include "takens/sim/motion.hpp"

#include <sstream>
#include <string>
#include <vector>

namespace takens::cli {

inline std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

// "M5" -> its five canonical names; "RightHand,Root" -> those; "" -> empty (the default).
inline std::vector<std::string> parse_sites(const std::string& text) {
  if (text.empty()) return {};
  if ((text[0] == 'M' || text[0] == 'm') && text.find(',') == std::string::npos && text.size() <= 3)
    return sim::site_names(sim::parse_site_set(text));
  return split_list(text);
}

}  // namespace takens::cli
