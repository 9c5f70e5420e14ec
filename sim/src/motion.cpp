// SPDX-License-Identifier: Apache-2.0
#include "takens/sim/motion.hpp"

#include <algorithm>
#include <cctype>

namespace takens::sim {

int Motion::joint_index(const std::string& name) const {
  auto it = std::find(joint_names.begin(), joint_names.end(), name);
  if (it != joint_names.end()) return static_cast<int>(it - joint_names.begin());
  std::string known;
  for (const auto& j : joint_names) known += (known.empty() ? "" : ", ") + j;
  throw Failure("no joint '" + name + "' in " + (source.empty() ? "motion" : source) +
              " (joints: " + known + ")");
}

SiteSet parse_site_set(const std::string& name) {
  std::string upper = name;
  std::transform(upper.begin(), upper.end(), upper.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  if (upper == "M1") return SiteSet::kM1;
  if (upper == "M5") return SiteSet::kM5;
  if (upper == "M17") return SiteSet::kM17;
  throw Failure("unknown site set '" + name + "' (expected M1, M5 or M17)");
}

const char* to_string(SiteSet set) {
  switch (set) {
    case SiteSet::kM1:
      return "M1";
    case SiteSet::kM5:
      return "M5";
    case SiteSet::kM17:
      return "M17";
  }
  return "?";
}

const std::vector<std::string>& h36m_joint_names() {
  static const std::vector<std::string> names = {
      "Root",      "RightHip", "RightKnee",     "RightFoot",  "LeftHip",  "LeftKnee",
      "LeftFoot",  "Spine",    "Thorax",        "Neck",       "Head",     "LeftShoulder",
      "LeftElbow", "LeftHand", "RightShoulder", "RightElbow", "RightHand"};
  return names;
}

const std::vector<std::string>& site_names(SiteSet set) {
  static const std::vector<std::string> m1 = {"RightHand"};
  static const std::vector<std::string> m5 = {"RightHand", "LeftHand", "RightFoot", "LeftFoot",
                                              "Root"};
  switch (set) {
    case SiteSet::kM1:
      return m1;
    case SiteSet::kM5:
      return m5;
    case SiteSet::kM17:
      return h36m_joint_names();
  }
  return m1;
}

std::vector<int> rows_of(const Motion& motion, const std::vector<std::string>& joints) {
  std::vector<int> rows;
  rows.reserve(3 * joints.size());
  for (const auto& name : joints) {
    const int j = motion.joint_index(name);
    for (int k = 0; k < 3; ++k) rows.push_back(3 * j + k);
  }
  return rows;
}

Motion select(const Motion& motion, const std::vector<std::string>& joints) {
  const std::vector<int> rows = rows_of(motion, joints);
  Motion out;
  out.joint_names = joints;
  out.positions = motion.positions(rows, Eigen::all);
  out.rate_hz = motion.rate_hz;
  out.unit = motion.unit;
  out.up_axis = motion.up_axis;
  out.source = motion.source;
  return out;
}

}  // namespace takens::sim
