// SPDX-License-Identifier: Apache-2.0
// Text inputs read whole (BVH, Xsens MT Manager exports), bounded as the log reader is: a line
// longer than kMaxLineBytes, a file larger than kMaxTextFileBytes, or a NUL byte (binary data:
// /dev/zero, /dev/urandom, an image) is an error naming the file and line, found while reading,
// so that a device or a huge file costs at most kMaxTextFileBytes of memory.
//
// Cost: one read(2) pass in 1 MiB chunks into the string returned; a memchr per chunk.
#pragma once

#include <cstddef>
#include <string>

namespace takens::sim {

// The longest line any text reader takes (LogReader's too): no row of a log or motion file is
// a megabyte long.
inline constexpr std::size_t kMaxLineBytes = std::size_t{1} << 20;
// The largest text file read whole: 256 MiB is hours of motion capture.
inline constexpr std::size_t kMaxTextFileBytes = std::size_t{256} << 20;

// The contents of `path`, `what` naming its kind in the error for a file that cannot be opened
// ("BVH file"). Throws Failure "path: ..." or "path:line: ...".
std::string read_text_file(const std::string& path, const char* what);

}  // namespace takens::sim
