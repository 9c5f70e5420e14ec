// SPDX-License-Identifier: Apache-2.0
// BVH (Biovision hierarchy) reader: skeleton, motion, forward kinematics to world positions.
//
// read_bvh() parses the HIERARCHY (ROOT / JOINT / End Site, OFFSET, CHANNELS in the order each
// joint declares them, any rotation order) and the MOTION section (Frames, Frame Time, one line
// of channel values per frame), then runs forward kinematics for every frame. The result is a
// takens::sim::Motion in metres (the file's unit times BvhSettings::scale), the skeleton, and the
// world orientation of every joint in every frame (what the IMU model of accelerometer.hpp
// attaches its sensor frame to).
//
// Conventions (those of the Biovision format and of CMU's conversions):
// - Rotation channels are in degrees; a joint's local rotation is the product of its rotation
//   channels in the order declared (e.g. "Zrotation Yrotation Xrotation" gives Rz * Ry * Rx).
// - Position channels translate the joint in its parent's frame, added to its OFFSET.
// - World position of joint j: p_j = p_parent + R_parent * (offset_j + translation_j); world
//   rotation R_j = R_parent * local_j. An End Site is a point at OFFSET from its parent joint,
//   with the parent's rotation.
//
// Cost: the whole file is read into memory; parsing and kinematics are O(frames x joints).
// Memory: the file's text, plus 3 + 4 doubles per joint and frame. Bad input throws
// takens::sim::Failure with a one-line message "file:line: problem".
#pragma once

#include "takens/sim/motion.hpp"

#include <Eigen/Geometry>

#include <string>
#include <string_view>
#include <vector>

namespace takens::sim {

// Metres per unit of CMU's cgspeed / MotionBuilder BVH conversions: the ASF unit of CMU's
// capture, 1/0.45 inch = 0.05644 m.
inline constexpr double kCmuBvhUnitMetres = 0.0254 / 0.45;

enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };
const char* to_string(BvhChannel channel);

struct BvhJoint {
  std::string name;  // End Sites are named "<parent>_End"
  int parent = -1;   // index into BvhSkeleton::joints; -1 for a ROOT
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // file units, in the parent's frame
  std::vector<BvhChannel> channels;  // in the order the file declares them (empty for End Site)
  int first_channel = 0;             // column of channels[0] in a frame's value line
  bool end_site = false;
  int line = 0;  // line of the ROOT / JOINT / End Site keyword
};

struct BvhSkeleton {
  std::vector<BvhJoint> joints;  // file order: every parent comes before its children
  int channels = 0;              // values per frame line

  // Index of a joint by exact name, or -1.
  int find(std::string_view name) const;
};

struct BvhSettings {
  // Metres per file unit. 0 (the default) infers it from the skeleton's rest-pose height along
  // `up_axis`: of metres, centimetres, millimetres, inches and kCmuBvhUnitMetres, the unit that
  // makes the rest pose's joint extent closest to 1.5 m (a standing adult's joints span
  // 1.3-1.7 m; neighbouring candidates differ by at least 2.2x, so the choice is unambiguous for
  // human skeletons). CMU's cgspeed files come out as kCmuBvhUnitMetres, `scaled_*` files as
  // metres. Pass the scale explicitly for anything else (a child, a robot, an unusual unit).
  double scale = 0.0;
  std::string up_axis = "y";  // world axis that points up: "x", "y" or "z" (BVH files: "y")
  bool end_sites = false;     // also put End Sites into the Motion (as "<parent>_End")
};

struct BvhMotion {
  // Positions in metres ("m"), rate_hz = 1 / Frame Time (snapped to an integer rate when it is
  // within 0.01 % of it and the printed Frame Time is that rate's period rounded to the digits
  // given: CMU's 0.008333 gives 120 Hz, not 120.0048), up_axis from the options, joint names as
  // in the file.
  Motion motion;
  BvhSkeleton skeleton;       // every joint, End Sites included
  std::vector<int> joint_of;  // motion joint j is skeleton joint joint_of[j]
  // (4 J) x frames: world-from-joint rotation of motion joint j as a unit quaternion
  // (w, x, y, z) in rows 4j..4j+3. The joint's frame is the one its children's offsets are
  // expressed in: the segment that starts at the joint (the hand for RightHand, the foot for
  // RightFoot, the pelvis for the root).
  Eigen::MatrixXd rotations;
  double frame_time_s = 0.0;    // as printed in the file
  double scale = 0.0;           // metres per file unit actually used
  bool scale_inferred = false;  // true when BvhSettings::scale was 0

  // World rotation of motion joint `joint` at `frame` (no bounds check beyond Eigen's asserts).
  Eigen::Quaterniond rotation(int joint, int frame) const;
  // Motion joint index of a site: a canonical site name of motion.hpp (Root = the BVH root;
  // RightHand, LeftHand, RightFoot, LeftFoot = the wrists and ankles under their CMU names,
  // RightHand/RightWrist, RightFoot/RightAnkle, ...) or any joint by its own name. Throws Failure
  // naming the file's joints when nothing matches.
  int site_index(const std::string& site) const;
};

// Reads and runs forward kinematics on a BVH file. Throws Failure ("file:line: ...") on a missing
// file, a malformed hierarchy, a bad number or a frame line with the wrong number of values.
BvhMotion read_bvh(const std::string& path, const BvhSettings& options = {});
// The same on text in memory; `name` stands for the file in error messages.
BvhMotion parse_bvh(std::string_view text, const std::string& name, const BvhSettings& options = {});

// The sub-motion of the given sites (canonical site names or joint names, resolved by
// BvhMotion::site_index), its joint_names being the names as given: select_sites(m, site_names(
// SiteSet::kM5)) gives a Motion whose joints are called RightHand, ..., Root.
Motion select_sites(const BvhMotion& bvh, const std::vector<std::string>& sites);

}  // namespace takens::sim
