// SPDX-License-Identifier: Apache-2.0
// Bounded whole-file text reads: see text_file.hpp.
#include "takens/sim/text_file.hpp"

#include "takens/sim/motion.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace takens::sim {

std::string read_text_file(const std::string& path, const char* what) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw Failure(path + ": cannot open " + what + ": " + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) == 0 && S_ISDIR(st.st_mode)) throw Failure(path + ": is a folder");
  constexpr std::size_t kChunk = std::size_t{1} << 20;
  std::string text;
  int line = 1;                // of the byte at line_start
  std::size_t line_start = 0;  // offset of the current line's first byte
  for (;;) {
    const std::size_t old = text.size();
    if (old >= kMaxTextFileBytes)
      throw Failure(path + ": larger than " + std::to_string(kMaxTextFileBytes >> 20) +
                    " MiB: not a " + what);
    text.resize(old + kChunk);
    ssize_t n = 0;
    do n = ::read(fd, text.data() + old, kChunk);
    while (n < 0 && errno == EINTR);
    if (n < 0) throw Failure(path + ": read error: " + std::strerror(errno));
    text.resize(old + static_cast<std::size_t>(n));
    if (n == 0) break;
    // Lines and NUL bytes of the new chunk.
    for (std::size_t i = old; i < text.size(); ++i) {
      const char c = text[i];
      if (c == '\0')
        throw Failure(path + ":" + std::to_string(line) + ": a NUL byte: binary data, not a " +
                      what);
      if (c == '\n') {
        ++line;
        line_start = i + 1;
      }
    }
    if (text.size() - line_start > kMaxLineBytes)
      throw Failure(path + ":" + std::to_string(line) + ": line longer than " +
                    std::to_string(kMaxLineBytes) + " bytes: not a " + what);
  }
  return text;
}

}  // namespace takens::sim
