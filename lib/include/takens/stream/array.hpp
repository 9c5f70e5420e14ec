// SPDX-License-Identifier: Apache-2.0
// The fixed-size arrays of the streaming cores, sized by their int capacities (MaxChannels,
// MaxHorizon, ...): std::array takes a std::size_t, and saying the conversion once here keeps
// the headers quiet under -Wsign-conversion in the builds of those who include them.
#pragma once

#include <array>
#include <cstddef>

namespace takens::detail {

template <typename T, int N>
using Array = std::array<T, static_cast<std::size_t>(N)>;

}  // namespace takens::detail
