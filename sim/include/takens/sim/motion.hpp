// SPDX-License-Identifier: Apache-2.0
// Motion: joint positions over time, the common currency of every motion source.
//
// A Motion holds J named joints' positions, one frame per column: rows 3j..3j+2 are joint j's
// x, y, z. Readers (Human3.6M HDF5, BVH) produce it; site selection and the accelerometer
// simulator consume it. Host-side code: it owns heap memory and reports bad input by throwing
// takens::sim::Failure with a one-line message.
#pragma once

#include <Eigen/Core>

#include <stdexcept>
#include <string>
#include <vector>

namespace takens::sim {

// A one-line, user-facing error (bad file, bad shape, bad name). The CLI prints what() and exits 1.
class Failure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Motion {
  std::vector<std::string> joint_names;  // J names, in row order
  Eigen::MatrixXd positions;             // (3 J) x frames
  double rate_hz = 0.0;                  // frames per second
  std::string unit;                      // length unit of positions: "mm" or "m"
  std::string up_axis = "z";             // world axis that points up: "y" or "z"
  std::string source;                    // file it came from

  int joints() const { return static_cast<int>(joint_names.size()); }
  int frames() const { return static_cast<int>(positions.cols()); }
  // Index of a joint by name; throws Failure naming the motion's joints when absent.
  int joint_index(const std::string& name) const;
};

// The paper's site sets (docs/protocol.md): M1 = right hand; M5 = right hand, left hand, right
// foot, left foot, root; M17 = all 17 Human3.6M joints. Site names are the canonical names below.
enum class SiteSet { kM1, kM5, kM17 };

// Parses "M1", "M5", "M17" (case-insensitive); throws Failure otherwise.
SiteSet parse_site_set(const std::string& name);
const char* to_string(SiteSet set);

// Canonical names of the 17 Human3.6M joints in docs/protocol.md's order.
const std::vector<std::string>& h36m_joint_names();
// Canonical site names of a set: M1 {"RightHand"}, M5 {"RightHand","LeftHand","RightFoot",
// "LeftFoot","Root"}, M17 = h36m_joint_names().
const std::vector<std::string>& site_names(SiteSet set);

// Rows of `motion.positions` for the named joints, in the order given (3 rows per joint).
std::vector<int> rows_of(const Motion& motion, const std::vector<std::string>& joints);
// The sub-motion with only the named joints, in the order given.
Motion select(const Motion& motion, const std::vector<std::string>& joints);

}  // namespace takens::sim
