// SPDX-License-Identifier: Apache-2.0
#include "takens/drivers/proto/suit_sites.hpp"

namespace takens::drivers::suit {
namespace {
struct SiteId {
  std::uint8_t id;
  const char* name;
};
// Takens' canonical names where it has one (16..26: the M17 joints the first fifteen lack).
constexpr SiteId kSites[] = {
    {1, "Root"},           {2, "Spine1"},      {3, "Head"},          {4, "LeftArm"},
    {5, "LeftForeArm"},    {6, "LeftHand"},    {7, "RightArm"},      {8, "RightForeArm"},
    {9, "RightHand"},      {10, "LeftUpLeg"},  {11, "LeftLeg"},      {12, "LeftFoot"},
    {13, "RightUpLeg"},    {14, "RightLeg"},   {15, "RightFoot"},    {16, "RightHip"},
    {17, "RightKnee"},     {18, "LeftHip"},    {19, "LeftKnee"},     {20, "Spine"},
    {21, "Thorax"},        {22, "Neck"},       {23, "LeftShoulder"}, {24, "LeftElbow"},
    {25, "RightShoulder"}, {26, "RightElbow"},
};
}  // namespace

std::string site_name(std::uint8_t id) {
  for (const auto& s : kSites)
    if (s.id == id) return s.name;
  return "Site" + std::to_string(id);
}

std::uint8_t site_id(const std::string& name) {
  for (const auto& s : kSites)
    if (name == s.name) return s.id;
  return 0;
}

}  // namespace takens::drivers::suit
