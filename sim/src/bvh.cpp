// SPDX-License-Identifier: Apache-2.0
// BVH reader: see bvh.hpp.
#include "takens/sim/bvh.hpp"

#include "takens/sim/text_file.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <system_error>
#include <utility>

namespace takens::sim {

const char* to_string(BvhChannel channel) {
  switch (channel) {
    case BvhChannel::kXposition:
      return "Xposition";
    case BvhChannel::kYposition:
      return "Yposition";
    case BvhChannel::kZposition:
      return "Zposition";
    case BvhChannel::kXrotation:
      return "Xrotation";
    case BvhChannel::kYrotation:
      return "Yrotation";
    case BvhChannel::kZrotation:
      return "Zrotation";
  }
  return "?";
}

int BvhSkeleton::find(std::string_view name) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

Eigen::Quaterniond BvhMotion::rotation(int joint, int frame) const {
  const auto q = rotations.block<4, 1>(4 * joint, frame);
  return Eigen::Quaterniond(q(0), q(1), q(2), q(3));
}

namespace {

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f';
}

// Parses a whole token as a finite double ("+1.5", ".5", "-2e-3"); false otherwise.
bool parse_number(std::string_view s, double& out) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc{} && ptr == s.data() + s.size() && std::isfinite(out);
}

struct Token {
  std::string_view text;
  int line = 0;
};

class Parser {
 public:
  Parser(std::string_view text, std::string name) : name_(std::move(name)) { split_lines(text); }

  BvhSkeleton parse_hierarchy();
  // Fills the channel values (frames x channels, row-major) and returns the frame time.
  double parse_motion(const BvhSkeleton& skeleton, std::vector<double>& values, int& frames,
                      int& frame_time_decimals);

 private:
  [[noreturn]] void fail(int line, const std::string& what) const {
    throw Failure(name_ + ":" + std::to_string(line) + ": " + what);
  }
  void split_lines(std::string_view text);
  std::vector<std::string_view> split_ws(std::string_view line) const;
  // Hierarchy tokens.
  bool at_end() const { return pos_ >= tokens_.size(); }
  int here() const { return at_end() ? motion_line_ : tokens_[pos_].line; }
  std::string_view peek() const { return at_end() ? std::string_view{} : tokens_[pos_].text; }
  Token next(const char* what) {
    if (at_end()) fail(motion_line_, std::string("expected ") + what + ", found " + end_what());
    return tokens_[pos_++];
  }
  std::string end_what() const {
    return motion_line_ <= static_cast<int>(lines_.size()) ? "MOTION" : "end of file";
  }
  void expect(std::string_view word, const std::string& context) {
    if (at_end())
      fail(motion_line_,
           "expected '" + std::string(word) + "' " + context + ", found " + end_what());
    const Token t = tokens_[pos_];
    if (t.text != word)
      fail(t.line, "expected '" + std::string(word) + "' " + context + ", found '" +
                       std::string(t.text) + "'");
    ++pos_;
  }
  double number(const std::string& context) {
    const Token t = next(context.c_str());
    double v = 0.0;
    if (!parse_number(t.text, v))
      fail(t.line, "bad number '" + std::string(t.text) + "' (" + context + ")");
    return v;
  }
  void parse_joint(BvhSkeleton& skeleton, int parent, int keyword_line, bool end_site);

  std::string name_;
  std::vector<std::string_view> lines_;
  std::vector<Token> tokens_;  // hierarchy tokens (lines before MOTION)
  std::size_t pos_ = 0;
  int motion_line_ = 0;  // 1-based line of MOTION; lines_.size() + 1 when absent
};

void Parser::split_lines(std::string_view text) {
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines_.push_back(line);
    start = end + 1;
  }
  motion_line_ = static_cast<int>(lines_.size()) + 1;
  for (std::size_t i = 0; i < lines_.size(); ++i) {
    const auto words = split_ws(lines_[i]);
    if (!words.empty() && words.front() == "MOTION") {
      motion_line_ = static_cast<int>(i) + 1;
      break;
    }
    for (auto w : words) tokens_.push_back({w, static_cast<int>(i) + 1});
  }
}

std::vector<std::string_view> Parser::split_ws(std::string_view line) const {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    std::size_t j = i;
    while (j < line.size() && !is_space(line[j])) ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

BvhSkeleton Parser::parse_hierarchy() {
  BvhSkeleton skeleton;
  if (at_end()) fail(1, "expected HIERARCHY, found " + end_what());
  expect("HIERARCHY", "at the start of the file");
  while (!at_end()) {
    const Token t = next("ROOT");
    if (t.text != "ROOT")
      fail(t.line, "expected ROOT or MOTION, found '" + std::string(t.text) + "'");
    parse_joint(skeleton, -1, t.line, false);
  }
  if (skeleton.joints.empty()) fail(motion_line_, "no ROOT in the HIERARCHY");
  if (motion_line_ > static_cast<int>(lines_.size()))
    fail(static_cast<int>(lines_.size()), "no MOTION section");
  return skeleton;
}

void Parser::parse_joint(BvhSkeleton& skeleton, int parent, int keyword_line, bool end_site) {
  BvhJoint joint;
  joint.parent = parent;
  joint.end_site = end_site;
  joint.line = keyword_line;
  if (end_site) {
    std::string base = skeleton.joints[parent].name + "_End";
    joint.name = base;
    for (int k = 2; skeleton.find(joint.name) >= 0; ++k) joint.name = base + std::to_string(k);
  } else {
    const Token name = next("a joint name");
    if (name.text == "{") fail(name.line, "expected a joint name, found '{'");
    joint.name = std::string(name.text);
    if (const int other = skeleton.find(joint.name); other >= 0)
      fail(name.line, "duplicate joint name '" + joint.name + "' (first at line " +
                          std::to_string(skeleton.joints[other].line) + ")");
  }
  const std::string what = end_site ? "End Site of " + skeleton.joints[parent].name
                                    : (parent < 0 ? "ROOT " : "JOINT ") + joint.name;
  expect("{", "after " + what);
  expect("OFFSET", "in " + what);
  for (int k = 0; k < 3; ++k) joint.offset(k) = number("OFFSET of " + what);
  if (!end_site) {
    expect("CHANNELS", "after the OFFSET of " + what);
    const Token count = next("a channel count");
    double n = 0.0;
    if (!parse_number(count.text, n) || n != std::floor(n) || n < 0 || n > 6)
      fail(count.line, "bad channel count '" + std::string(count.text) + "' (" + what + ")");
    joint.first_channel = skeleton.channels;
    for (int k = 0; k < static_cast<int>(n); ++k) {
      const Token c = next("a channel name");
      static constexpr std::array<std::pair<const char*, BvhChannel>, 6> kNames{{
          {"Xposition", BvhChannel::kXposition},
          {"Yposition", BvhChannel::kYposition},
          {"Zposition", BvhChannel::kZposition},
          {"Xrotation", BvhChannel::kXrotation},
          {"Yrotation", BvhChannel::kYrotation},
          {"Zrotation", BvhChannel::kZrotation},
      }};
      bool found = false;
      for (const auto& [text, channel] : kNames) {
        if (iequals(c.text, text)) {
          joint.channels.push_back(channel);
          found = true;
        }
      }
      if (!found)
        fail(c.line, "unknown channel '" + std::string(c.text) + "' (" + what + " declares " +
                         std::to_string(static_cast<int>(n)) + " channels)");
    }
    skeleton.channels += static_cast<int>(n);
  }
  const int self = static_cast<int>(skeleton.joints.size());
  skeleton.joints.push_back(std::move(joint));
  const std::string self_name = skeleton.joints[self].name;
  for (;;) {
    if (at_end())
      fail(motion_line_, "missing '}': " + what + " (line " + std::to_string(keyword_line) +
                             ") is not closed before " + end_what());
    const Token t = tokens_[pos_++];
    if (t.text == "}") return;
    if (end_site)
      fail(t.line, "expected '}' closing the " + what + ", found '" + std::string(t.text) + "'");
    if (t.text == "JOINT") {
      parse_joint(skeleton, self, t.line, false);
    } else if (t.text == "End") {
      expect("Site", "after 'End'");
      parse_joint(skeleton, self, t.line, true);
    } else {
      fail(t.line,
           "expected JOINT, End Site or '}' in " + what + ", found '" + std::string(t.text) + "'");
    }
  }
}

double Parser::parse_motion(const BvhSkeleton& skeleton, std::vector<double>& values, int& frames,
                            int& frame_time_decimals) {
  const int n_lines = static_cast<int>(lines_.size());
  int i = motion_line_;  // 0-based index of the line after MOTION
  auto next_nonempty = [&](const char* what) {
    while (i < n_lines && split_ws(lines_[i]).empty()) ++i;
    if (i >= n_lines) fail(n_lines, std::string("file ends before '") + what + "'");
    return i++;
  };
  if (split_ws(lines_[motion_line_ - 1]).size() != 1)
    fail(motion_line_, "unexpected text after MOTION");

  // "Frames: N"
  const int frames_at = next_nonempty("Frames:");
  {
    auto w = split_ws(lines_[frames_at]);
    if (w.size() != 2 || w[0] != "Frames:")
      fail(frames_at + 1,
           "expected 'Frames: <count>', found '" + std::string(lines_[frames_at]) + "'");
    double n = 0.0;
    if (!parse_number(w[1], n) || n != std::floor(n) || n < 0 || n > 1e9)
      fail(frames_at + 1, "bad frame count '" + std::string(w[1]) + "'");
    frames = static_cast<int>(n);
  }
  // "Frame Time: dt"
  double frame_time = 0.0;
  {
    const int at = next_nonempty("Frame Time:");
    auto w = split_ws(lines_[at]);
    if (w.size() != 3 || w[0] != "Frame" || w[1] != "Time:")
      fail(at + 1, "expected 'Frame Time: <seconds>', found '" + std::string(lines_[at]) + "'");
    if (!parse_number(w[2], frame_time) || frame_time <= 0.0)
      fail(at + 1, "bad frame time '" + std::string(w[2]) + "'");
    frame_time_decimals = -1;
    const auto dot = w[2].find('.');
    if (dot != std::string_view::npos && w[2].find_first_of("eE") == std::string_view::npos)
      frame_time_decimals = static_cast<int>(w[2].size() - dot - 1);
  }

  const int channels = skeleton.channels;
  // Sized by the lines present, not by the declared count (which may be corrupt and huge).
  values.assign(static_cast<std::size_t>(std::min(frames, std::max(n_lines - i, 0))) * channels,
                0.0);
  int frame = 0;
  int last_line = i;
  for (; i < n_lines; ++i) {
    const std::string_view line = lines_[i];
    const char* p = line.data();
    const char* end = p + line.size();
    int count = 0;
    bool any = false;
    while (p < end) {
      while (p < end && is_space(*p)) ++p;
      if (p == end) break;
      const char* q = p;
      while (q < end && !is_space(*q)) ++q;
      if (!any) {
        any = true;
        if (frame >= frames)
          fail(i + 1, "more frame lines than the " + std::to_string(frames) +
                          " that 'Frames:' (line " + std::to_string(frames_at + 1) + ") declares");
      }
      double v = 0.0;
      if (!parse_number(std::string_view(p, static_cast<std::size_t>(q - p)), v))
        fail(i + 1, "bad number '" + std::string(p, q) + "' (value " + std::to_string(count + 1) +
                        " of frame " + std::to_string(frame + 1) + ")");
      if (count < channels) values.at(static_cast<std::size_t>(frame) * channels + count) = v;
      ++count;
      p = q;
    }
    if (!any) continue;
    if (count != channels)
      fail(i + 1, "expected " + std::to_string(channels) + " channel values, found " +
                      std::to_string(count));
    ++frame;
    last_line = i + 1;
  }
  if (frame < frames)
    fail(std::max(last_line, 1), "file ends after " + std::to_string(frame) + " of the " +
                                     std::to_string(frames) + " frames that 'Frames:' (line " +
                                     std::to_string(frames_at + 1) + ") declares");
  return frame_time;
}

int axis_index(const std::string& axis) {
  if (axis == "x") return 0;
  if (axis == "y") return 1;
  if (axis == "z") return 2;
  throw Failure("bad up axis '" + axis + "': expected x, y or z");
}

// Metres per unit that puts the rest pose's joint extent along `up` nearest to 1.5 m.
double infer_scale(const BvhSkeleton& skeleton, int up, const std::string& name) {
  std::vector<Eigen::Vector3d> rest(skeleton.joints.size());
  double lo = 0.0, hi = 0.0;
  for (std::size_t j = 0; j < skeleton.joints.size(); ++j) {
    const auto& joint = skeleton.joints[j];
    rest[j] = joint.offset + (joint.parent >= 0 ? rest[joint.parent] : Eigen::Vector3d::Zero());
    if (j == 0 || rest[j](up) < lo) lo = rest[j](up);
    if (j == 0 || rest[j](up) > hi) hi = rest[j](up);
  }
  const double height = hi - lo;
  if (!(height > 0.0))
    throw Failure(name +
                  ": cannot infer the length unit of a skeleton with no height: pass a scale");
  static constexpr std::array<double, 5> kUnits{1.0, 0.01, 0.001, 0.0254, kCmuBvhUnitMetres};
  double best = kUnits[0];
  for (double unit : kUnits)
    if (std::abs(std::log(height * unit / 1.5)) < std::abs(std::log(height * best / 1.5)))
      best = unit;
  return best;
}

const std::vector<std::string>& aliases(const std::string& site) {
  static const std::vector<std::pair<std::string, std::vector<std::string>>> kAliases{
      {"RightHand", {"RightHand", "RightWrist", "RWrist", "R_Wrist", "RHand"}},
      {"LeftHand", {"LeftHand", "LeftWrist", "LWrist", "L_Wrist", "LHand"}},
      {"RightFoot", {"RightFoot", "RightAnkle", "RAnkle", "R_Ankle", "RFoot"}},
      {"LeftFoot", {"LeftFoot", "LeftAnkle", "LAnkle", "L_Ankle", "LFoot"}},
  };
  static const std::vector<std::string> kNone;
  for (const auto& [canonical, names] : kAliases)
    if (iequals(canonical, site)) return names;
  return kNone;
}

}  // namespace

int BvhMotion::site_index(const std::string& site) const {
  for (int j = 0; j < motion.joints(); ++j)
    if (motion.joint_names[j] == site) return j;
  if (iequals(site, "Root")) {
    for (int j = 0; j < motion.joints(); ++j)
      if (skeleton.joints[joint_of[j]].parent < 0) return j;
  }
  for (const auto& alias : aliases(site))
    for (int j = 0; j < motion.joints(); ++j)
      if (iequals(motion.joint_names[j], alias)) return j;
  std::string list;
  for (const auto& n : motion.joint_names) list += (list.empty() ? "" : ", ") + n;
  throw Failure("'" + site + "' is not a site or joint of " + motion.source +
                " (sites: Root, RightHand, LeftHand, RightFoot, LeftFoot; joints: " + list + ")");
}

Motion select_sites(const BvhMotion& bvh, const std::vector<std::string>& sites) {
  Motion out;
  out.rate_hz = bvh.motion.rate_hz;
  out.unit = bvh.motion.unit;
  out.up_axis = bvh.motion.up_axis;
  out.source = bvh.motion.source;
  out.positions.resize(3 * static_cast<Eigen::Index>(sites.size()), bvh.motion.frames());
  for (std::size_t s = 0; s < sites.size(); ++s) {
    const int j = bvh.site_index(sites[s]);
    out.joint_names.push_back(sites[s]);
    out.positions.middleRows(3 * static_cast<Eigen::Index>(s), 3) =
        bvh.motion.positions.middleRows(3 * j, 3);
  }
  return out;
}

BvhMotion parse_bvh(std::string_view text, const std::string& name, const BvhSettings& options) {
  Parser parser(text, name);
  BvhMotion out;
  out.skeleton = parser.parse_hierarchy();
  std::vector<double> values;
  int frames = 0;
  int decimals = -1;
  out.frame_time_s = parser.parse_motion(out.skeleton, values, frames, decimals);

  const int up = axis_index(options.up_axis);
  if (options.scale < 0.0 || !std::isfinite(options.scale))
    throw Failure(name + ": bad unit scale " + std::to_string(options.scale));
  out.scale_inferred = options.scale == 0.0;
  out.scale = out.scale_inferred ? infer_scale(out.skeleton, up, name) : options.scale;

  double rate = 1.0 / out.frame_time_s;
  const double rounded = std::round(rate);
  if (decimals >= 0 && rounded >= 1.0 && std::abs(rate - rounded) <= 1e-4 * rounded &&
      std::abs(1.0 / rounded - out.frame_time_s) <= 0.5 * std::pow(10.0, -decimals) * (1 + 1e-9))
    rate = rounded;

  const auto& joints = out.skeleton.joints;
  for (std::size_t j = 0; j < joints.size(); ++j) {
    if (joints[j].end_site && !options.end_sites) continue;
    out.joint_of.push_back(static_cast<int>(j));
    out.motion.joint_names.push_back(joints[j].name);
  }
  const int J = static_cast<int>(out.joint_of.size());
  out.motion.rate_hz = rate;
  out.motion.unit = "m";
  out.motion.up_axis = options.up_axis;
  out.motion.source = name;
  out.motion.positions.resize(3 * J, frames);
  out.rotations.resize(4 * J, frames);

  // Motion row of each skeleton joint (-1 when not in the Motion).
  std::vector<int> row(joints.size(), -1);
  for (int j = 0; j < J; ++j) row[out.joint_of[j]] = j;

  std::vector<Eigen::Quaterniond> R(joints.size());
  std::vector<Eigen::Vector3d> P(joints.size());
  constexpr double kDeg = std::numbers::pi / 180.0;
  for (int f = 0; f < frames; ++f) {
    const double* v = values.data() + static_cast<std::size_t>(f) * out.skeleton.channels;
    for (std::size_t j = 0; j < joints.size(); ++j) {
      const BvhJoint& joint = joints[j];
      Eigen::Quaterniond local = Eigen::Quaterniond::Identity();
      Eigen::Vector3d t = joint.offset;
      for (std::size_t c = 0; c < joint.channels.size(); ++c) {
        const double x = v[joint.first_channel + static_cast<int>(c)];
        switch (joint.channels[c]) {
          case BvhChannel::kXposition:
            t.x() += x;
            break;
          case BvhChannel::kYposition:
            t.y() += x;
            break;
          case BvhChannel::kZposition:
            t.z() += x;
            break;
          case BvhChannel::kXrotation:
            local = local * Eigen::AngleAxisd(x * kDeg, Eigen::Vector3d::UnitX());
            break;
          case BvhChannel::kYrotation:
            local = local * Eigen::AngleAxisd(x * kDeg, Eigen::Vector3d::UnitY());
            break;
          case BvhChannel::kZrotation:
            local = local * Eigen::AngleAxisd(x * kDeg, Eigen::Vector3d::UnitZ());
            break;
        }
      }
      if (joint.parent < 0) {
        R[j] = local;
        P[j] = t;
      } else {
        R[j] = R[joint.parent] * local;
        P[j] = P[joint.parent] + R[joint.parent] * t;
      }
      R[j].normalize();
      if (const int r = row[j]; r >= 0) {
        out.motion.positions.block<3, 1>(3 * r, f) = P[j] * out.scale;
        out.rotations.block<4, 1>(4 * r, f) << R[j].w(), R[j].x(), R[j].y(), R[j].z();
      }
    }
  }
  return out;
}

BvhMotion read_bvh(const std::string& path, const BvhSettings& options) {
  return parse_bvh(read_text_file(path, "BVH file"), path, options);
}

}  // namespace takens::sim
