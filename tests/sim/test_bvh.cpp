// SPDX-License-Identifier: Apache-2.0
// BVH reader: forward kinematics on hand-written skeletons, malformed files, the CMU takes.
#include "takens/sim/bvh.hpp"

#include "data_path.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <regex>
#include <sstream>
#include <string>

namespace {

using takens::sim::BvhMotion;
using takens::sim::BvhSettings;
using takens::sim::Failure;
using takens::sim::parse_bvh;
using takens::sim::read_bvh;

// A root with 6 channels, a chest above it with an End Site, and a leg to the side.
// `root_channels` and `chest_channels` are the CHANNELS lines' names.
std::string skeleton(const std::string& root_channels, const std::string& chest_channels,
                     const std::string& frames, int n_frames,
                     const std::string& frame_time = "0.01") {
  return "HIERARCHY\n"
         "ROOT Hips\n"
         "{\n"
         "  OFFSET 0 0 0\n"
         "  CHANNELS 6 " +
         root_channels +
         "\n"
         "  JOINT Chest\n"
         "  {\n"
         "    OFFSET 0 10 0\n"
         "    CHANNELS 3 " +
         chest_channels +
         "\n"
         "    End Site\n"
         "    {\n"
         "      OFFSET 0 5 0\n"
         "    }\n"
         "  }\n"
         "  JOINT RightFoot\n"
         "  {\n"
         "    OFFSET -2 -8 0\n"
         "    CHANNELS 3 Zrotation Xrotation Yrotation\n"
         "  }\n"
         "}\n"
         "MOTION\n"
         "Frames: " +
         std::to_string(n_frames) +
         "\n"
         "Frame Time: " +
         frame_time + "\n" + frames;
}

const std::string kXYZ_ZXY = "Xposition Yposition Zposition Zrotation Xrotation Yrotation";

BvhSettings metres() {
  BvhSettings o;
  o.scale = 1.0;
  return o;
}

Eigen::Vector3d pos(const BvhMotion& m, const std::string& joint, int frame) {
  return m.motion.positions.block<3, 1>(3 * m.motion.joint_index(joint), frame);
}

void expect_near(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol = 1e-12) {
  EXPECT_LT((a - b).norm(), tol) << "got " << a.transpose() << ", expected " << b.transpose();
}

TEST(Bvh, RestPoseIsTheSumOfOffsets) {
  const auto m =
      parse_bvh(skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation", "0 0 0 0 0 0 0 0 0 0 0 0\n", 1),
                "rest.bvh", metres());
  ASSERT_EQ(m.motion.joints(), 3);
  EXPECT_EQ(m.motion.joint_names[0], "Hips");
  EXPECT_EQ(m.motion.joint_names[1], "Chest");
  EXPECT_EQ(m.motion.joint_names[2], "RightFoot");
  EXPECT_EQ(m.skeleton.joints.size(), 4u);  // the End Site too
  EXPECT_EQ(m.skeleton.joints[2].name, "Chest_End");
  EXPECT_EQ(m.skeleton.channels, 12);
  expect_near(pos(m, "Chest", 0), {0, 10, 0});
  expect_near(pos(m, "RightFoot", 0), {-2, -8, 0});
  EXPECT_EQ(m.motion.rate_hz, 100.0);
  EXPECT_EQ(m.motion.unit, "m");
  EXPECT_EQ(m.motion.up_axis, "y");
}

TEST(Bvh, RootTranslationAndRotationMoveTheChildren) {
  // Root at (1, 2, 3) turned 90 degrees about Z: the chest's (0, 10, 0) becomes (-10, 0, 0).
  const auto m = parse_bvh(
      skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation", "1 2 3 90 0 0 0 0 0 0 0 0\n", 1), "t.bvh",
      metres());
  expect_near(pos(m, "Hips", 0), {1, 2, 3});
  expect_near(pos(m, "Chest", 0), {-9, 2, 3});
  expect_near(pos(m, "RightFoot", 0), {1 + 8, 2 - 2, 3});
  const Eigen::Matrix3d Rz90 =
      Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LT((m.rotation(0, 0).toRotationMatrix() - Rz90).norm(), 1e-12);
  // The chest has no rotation of its own: it carries the root's.
  EXPECT_LT((m.rotation(1, 0).toRotationMatrix() - Rz90).norm(), 1e-12);
}

TEST(Bvh, ChainedRotationsCompose) {
  // Root Z 90 and chest Z 90: the End Site's (0, 5, 0) is turned by 180 degrees.
  BvhSettings o = metres();
  o.end_sites = true;
  const auto m = parse_bvh(
      skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation", "0 0 0 90 0 0 90 0 0 0 0 0\n", 1),
      "c.bvh", o);
  ASSERT_EQ(m.motion.joints(), 4);
  expect_near(pos(m, "Chest", 0), {-10, 0, 0});
  expect_near(pos(m, "Chest_End", 0), {-10, -5, 0});
  // A rotation of the chest moves its End Site but not the chest itself.
  const auto m2 = parse_bvh(
      skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation", "0 0 0 0 0 0 0 90 0 0 0 0\n", 1),
      "c2.bvh", o);
  expect_near(pos(m2, "Chest", 0), {0, 10, 0});
  expect_near(pos(m2, "Chest_End", 0), {0, 10, 5});  // Rx(90) (0, 5, 0) = (0, 0, 5)
}

TEST(Bvh, RotationOrderIsTheDeclaredOrder) {
  // Z = 90 and X = 90 on the root. Declared "Z X": R = Rz Rx, so the chest's (0, 10, 0) goes to
  // Rz (Rx (0, 10, 0)) = Rz (0, 0, 10) = (0, 0, 10). Declared "X Z": R = Rx Rz, giving
  // Rx (Rz (0, 10, 0)) = Rx (-10, 0, 0) = (-10, 0, 0). The values follow the declared columns.
  const auto zx =
      parse_bvh(skeleton("Xposition Yposition Zposition Zrotation Xrotation Yrotation",
                         "Zrotation Xrotation Yrotation", "0 0 0 90 90 0 0 0 0 0 0 0\n", 1),
                "zx.bvh", metres());
  const auto xz =
      parse_bvh(skeleton("Xposition Yposition Zposition Xrotation Zrotation Yrotation",
                         "Zrotation Xrotation Yrotation", "0 0 0 90 90 0 0 0 0 0 0 0\n", 1),
                "xz.bvh", metres());
  expect_near(pos(zx, "Chest", 0), {0, 0, 10});
  expect_near(pos(xz, "Chest", 0), {-10, 0, 0});
  // Y then X with Y = 90, X = 90: Ry (Rx (0, 10, 0)) = Ry (0, 0, 10) = (10, 0, 0).
  const auto yx =
      parse_bvh(skeleton("Xposition Yposition Zposition Yrotation Xrotation Zrotation",
                         "Zrotation Xrotation Yrotation", "0 0 0 90 90 0 0 0 0 0 0 0\n", 1),
                "yx.bvh", metres());
  expect_near(pos(yx, "Chest", 0), {10, 0, 0});
}

TEST(Bvh, PositionChannelsFollowTheDeclaredOrder) {
  const auto m =
      parse_bvh(skeleton("Zposition Xposition Yposition Zrotation Xrotation Yrotation",
                         "Zrotation Xrotation Yrotation", "1 2 3 0 0 0 0 0 0 0 0 0\n", 1),
                "p.bvh", metres());
  expect_near(pos(m, "Hips", 0), {2, 3, 1});
}

TEST(Bvh, ScaleFramesAndRates) {
  BvhSettings o;
  o.scale = 0.5;
  const auto m = parse_bvh(skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation",
                                    "0 0 0 0 0 0 0 0 0 0 0 0\n"
                                    "4 0 0 0 0 0 0 0 0 0 0 0\n",
                                    2, "0.008333"),
                           "s.bvh", o);
  ASSERT_EQ(m.motion.frames(), 2);
  expect_near(pos(m, "Chest", 0), {0, 5, 0});
  expect_near(pos(m, "Chest", 1), {2, 5, 0});
  EXPECT_EQ(m.motion.rate_hz, 120.0);  // 0.008333 is 1/120 to the digits printed
  EXPECT_DOUBLE_EQ(m.frame_time_s, 0.008333);
  EXPECT_FALSE(m.scale_inferred);
  // A frame time that is no integer rate's period keeps 1 / frame time.
  const auto m2 = parse_bvh(
      skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation", "0 0 0 0 0 0 0 0 0 0 0 0\n", 1, "0.007"),
      "r.bvh", o);
  EXPECT_DOUBLE_EQ(m2.motion.rate_hz, 1.0 / 0.007);
}

TEST(Bvh, CanonicalSitesMapToJoints) {
  const auto m =
      parse_bvh(skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation", "0 0 0 0 0 0 0 0 0 0 0 0\n", 1),
                "sites.bvh", metres());
  EXPECT_EQ(m.site_index("Root"), 0);
  EXPECT_EQ(m.site_index("Chest"), 1);
  EXPECT_EQ(m.site_index("RightFoot"), 2);
  EXPECT_THROW(m.site_index("LeftHand"), Failure);
  const auto sub = takens::sim::select_sites(m, {"RightFoot", "Root"});
  ASSERT_EQ(sub.joints(), 2);
  EXPECT_EQ(sub.joint_names[1], "Root");
  expect_near(sub.positions.block<3, 1>(0, 0), {-2, -8, 0});
}

// Expects parse_bvh(text) to throw an Failure whose message starts "bad.bvh:<line>:" and holds
// `words`.
void expect_error(const std::string& text, int line, const std::string& words) {
  try {
    parse_bvh(text, "bad.bvh", metres());
    ADD_FAILURE() << "no error; expected line " << line << ": " << words;
  } catch (const Failure& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("bad.bvh:" + std::to_string(line) + ": ", 0), 0u) << what;
    EXPECT_NE(what.find(words), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
}

// Line numbers of the skeleton() text: MOTION is line 21, frames start at line 24.
TEST(BvhErrors, TruncatedMotion) {
  const std::string two = "0 0 0 0 0 0 0 0 0 0 0 0\n0 0 0 0 0 0 0 0 0 0 0 0\n";
  expect_error(skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation", two, 3), 25,
               "file ends after 2 of the 3 frames");
  // Cut off in the middle of the third frame line.
  expect_error(skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation", two + "0 0 0 0 0", 3), 26,
               "expected 12 channel values, found 5");
  // A corrupt, huge frame count is a truncation, not an allocation of 10^9 frames.
  expect_error(skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation", two, 999999999), 25,
               "file ends after 2 of the 999999999 frames");
  // No motion section at all.
  expect_error("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 0\n}\n", 6, "no MOTION");
}

TEST(BvhErrors, BadNumber) {
  expect_error(skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation",
                        "0 0 0 0 0 0 0 0 0 0 0 0\n0 0 0 0 0 abc 0 0 0 0 0 0\n", 2),
               25, "bad number 'abc' (value 6 of frame 2)");
  std::string text =
      skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation", "0 0 0 0 0 0 0 0 0 0 0 0\n", 1);
  text.replace(text.find("OFFSET 0 10 0"), 13, "OFFSET 0 1O 0");
  expect_error(text, 8, "bad number '1O'");
  expect_error(skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation", "", 1, "fast"), 23,
               "bad frame time 'fast'");
}

TEST(BvhErrors, MissingBrace) {
  std::string text =
      skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation", "0 0 0 0 0 0 0 0 0 0 0 0\n", 1);
  std::string no_open = text;
  no_open.erase(no_open.find("  {\n    OFFSET 0 10 0"), 4);  // the chest's '{' (line 7)
  expect_error(no_open, 7, "expected '{' after JOINT Chest, found 'OFFSET'");
  std::string no_close = text;
  no_close.erase(no_close.rfind("}\nMOTION"), 2);  // the root's closing brace (line 20)
  expect_error(no_close, 20, "missing '}': ROOT Hips (line 2) is not closed before MOTION");
}

TEST(BvhErrors, WrongChannelCount) {
  expect_error(skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation",
                        "0 0 0 0 0 0 0 0 0 0 0 0\n0 0 0 0 0 0 0 0 0 0 0 0 0\n", 2),
               25, "expected 12 channel values, found 13");
  expect_error(skeleton(kXYZ_ZXY, "Zrotation Xrotation", "", 1), 10,
               "unknown channel 'End' (JOINT Chest declares 3 channels)");
  expect_error(skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation",
                        "0 0 0 0 0 0 0 0 0 0 0 0\n0 0 0 0 0 0 0 0 0 0 0 0\n", 1),
               25, "more frame lines than the 1");
}

TEST(BvhErrors, MissingFileAndDuplicateJoint) {
  EXPECT_THROW(read_bvh("/nonexistent/x.bvh"), Failure);
  std::string text =
      skeleton(kXYZ_ZXY, "Zrotation Xrotation Yrotation", "0 0 0 0 0 0 0 0 0 0 0 0\n", 1);
  text.replace(text.find("JOINT RightFoot"), 15, "JOINT Chest");
  expect_error(text, 15, "duplicate joint name 'Chest' (first at line 6)");
}

TEST(BvhErrors, CorruptedFilesThrowErrorOrParse) {
  // Random cuts and byte changes of the bundled walk: each either parses or throws Failure with a
  // "file:line:" message; nothing else (no crash, no other exception; the sanitizer build checks
  // memory).
  std::ifstream f(takens::test::source_dir() / "data/samples/cmu_02_01_walk.bvh", std::ios::binary);
  std::stringstream buffer;
  buffer << f.rdbuf();
  const std::string good = buffer.str().substr(0, 20000);  // the hierarchy and ~20 frames
  std::mt19937_64 rng(5);
  const std::string junk = "{}\n\t -.e+x0123456789JOINTEndSiteMOTION:";
  int errors = 0, parsed = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::string text = good;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % text.size();
      switch (rng() % 3) {
        case 0:
          text.resize(at);
          break;
        case 1:
          text[at] = junk[rng() % junk.size()];
          break;
        default:
          text.erase(at, 1 + rng() % 40);
          break;
      }
      if (text.empty()) break;
    }
    try {
      parse_bvh(text, "fuzz.bvh", metres());
      ++parsed;
    } catch (const Failure& e) {
      ++errors;
      ASSERT_TRUE(std::regex_search(e.what(), std::regex("^fuzz\\.bvh:[0-9]+: "))) << e.what();
    }
  }
  EXPECT_GT(errors, 200);
}

// ---- Real CMU files --------------------------------------------------------------------------

// Every bone keeps its length in every frame (a check of the kinematics on real rotations).
void expect_rigid_bones(const BvhMotion& m) {
  const auto& joints = m.skeleton.joints;
  for (int j = 0; j < m.motion.joints(); ++j) {
    const auto& joint = joints[m.joint_of[j]];
    if (joint.parent < 0 || joint.channels.size() > 3) continue;  // skip translating joints
    const int parent = m.motion.joint_index(joints[joint.parent].name);
    const double length = joint.offset.norm() * m.scale;
    for (int f = 0; f < m.motion.frames(); f += 7) {
      const double d =
          (m.motion.positions.block<3, 1>(3 * j, f) - m.motion.positions.block<3, 1>(3 * parent, f))
              .norm();
      ASSERT_NEAR(d, length, 1e-9) << joint.name << " frame " << f;
    }
  }
  for (int f = 0; f < m.motion.frames(); f += 11)
    for (int j = 0; j < m.motion.joints(); ++j)
      ASSERT_NEAR((m.rotations.block<4, 1>(4 * j, f).norm()), 1.0, 1e-12);
}

TEST(BvhCmu, BundledWalk) {
  const auto path = takens::test::source_dir() / "data/samples/cmu_02_01_walk.bvh";
  const auto m = read_bvh(path.string());
  EXPECT_EQ(m.motion.frames(), 343);
  EXPECT_EQ(m.motion.joints(), 31);
  EXPECT_EQ(m.skeleton.joints.size(), 38u);
  EXPECT_EQ(m.skeleton.channels, 96);
  EXPECT_EQ(m.motion.rate_hz, 120.0);
  EXPECT_TRUE(m.scale_inferred);
  EXPECT_DOUBLE_EQ(m.scale, takens::sim::kCmuBvhUnitMetres);
  EXPECT_EQ(m.motion.up_axis, "y");
  // First frame: the root's first three values times the CMU unit.
  expect_near(pos(m, "Hips", 0),
              Eigen::Vector3d(11.077051, 17.759173, -32.000170) * takens::sim::kCmuBvhUnitMetres);
  // Hips about 1 m up; the feet (ankles) near the floor; a walk of a few metres.
  const int hips = m.site_index("Root");
  const int lf = m.site_index("LeftFoot"), rf = m.site_index("RightFoot");
  EXPECT_GT(m.motion.positions(3 * hips + 1, 0), 0.8);
  EXPECT_LT(m.motion.positions(3 * hips + 1, 0), 1.1);
  const double foot_min = std::min(m.motion.positions.row(3 * lf + 1).minCoeff(),
                                   m.motion.positions.row(3 * rf + 1).minCoeff());
  EXPECT_LT(std::abs(foot_min - m.motion.positions.row(3 * hips + 1).mean() + 0.9), 0.15)
      << "ankles about 0.9 m below the hips";
  const Eigen::Vector3d travel =
      m.motion.positions.block<3, 1>(3 * hips, 342) - m.motion.positions.block<3, 1>(3 * hips, 0);
  EXPECT_GT(travel.norm(), 2.0);
  EXPECT_LT(travel.norm(), 6.0);
  EXPECT_LT(std::abs(travel.y()), 0.1);
  expect_rigid_bones(m);
}

TEST(BvhCmu, SharedTakes) {
  TAKENS_REQUIRE_SHARED("cmu-bvh");
  const auto dir = takens::test::shared_data() / "cmu-bvh";
  struct Take {
    const char* file;
    int frames;
    double scale;
  };
  const Take takes[] = {{"02_01.bvh", 343, takens::sim::kCmuBvhUnitMetres},
                        {"05_06.bvh", 885, takens::sim::kCmuBvhUnitMetres},
                        {"131_03.bvh", 1102, takens::sim::kCmuBvhUnitMetres},
                        {"scaled_131_01.bvh", 995, 1.0}};
  double leg_131[2] = {0, 0};
  for (const auto& take : takes) {
    SCOPED_TRACE(take.file);
    const auto m = read_bvh((dir / take.file).string());
    EXPECT_EQ(m.motion.frames(), take.frames);
    EXPECT_EQ(m.motion.joints(), 31);
    EXPECT_EQ(m.motion.rate_hz, 120.0);
    EXPECT_DOUBLE_EQ(m.scale, take.scale);
    for (const auto& site : takens::sim::site_names(takens::sim::SiteSet::kM5))
      EXPECT_NO_THROW(m.site_index(site)) << site;
    expect_rigid_bones(m);
    // Hip to ankle in metres (the same subject 131 in both unit systems).
    const int hips = m.site_index("Root"), foot = m.site_index("RightFoot");
    const double leg = (m.motion.positions.col(0).segment<3>(3 * hips) -
                        m.motion.positions.col(0).segment<3>(3 * foot))
                           .norm();
    EXPECT_GT(leg, 0.7);
    EXPECT_LT(leg, 1.1);
    if (std::string(take.file) == "131_03.bvh") leg_131[0] = leg;
    if (std::string(take.file) == "scaled_131_01.bvh") leg_131[1] = leg;
  }
  EXPECT_NEAR(leg_131[0] / leg_131[1], 1.0, 0.1);
  // 131's hand and foot sites are the wrist and the ankle.
  const auto m = read_bvh((dir / "131_03.bvh").string());
  EXPECT_EQ(m.motion.joint_names[m.site_index("RightHand")], "RightWrist");
  EXPECT_EQ(m.motion.joint_names[m.site_index("LeftFoot")], "LeftAnkle");
}

}  // namespace
