// SPDX-License-Identifier: Apache-2.0
// The suit protocol's body-site ids (docs/suit-protocol.md, section 3.2) and Takens' site names.
//
// Cost: pure; a linear search of 26 entries.
#pragma once

#include <cstdint>
#include <string>

namespace takens::drivers::suit {

// "RightHand" for 9; "Site<id>" for an id the protocol does not name.
std::string site_name(std::uint8_t id);
// 0 when the name has no id (the fake hub then numbers it from 32 up).
std::uint8_t site_id(const std::string& name);

}  // namespace takens::drivers::suit
