// SPDX-License-Identifier: Apache-2.0
// Atomic output files, input/output identity, scratch directories: see output_file.hpp.
#include "takens/sim/output_file.hpp"

#include "takens/sim/motion.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>

namespace takens::sim {

struct OutputFile::Impl {
  std::string path;    // the target
  std::string temp;    // the temporary file renamed onto it; empty: written directly
  std::ofstream file;  // unused for standard output
  std::ostream* out = nullptr;
  bool committed = false;

  void discard() noexcept {
    if (!temp.empty() && !committed) {
      file.close();
      ::unlink(temp.c_str());
    }
  }
};

OutputFile::OutputFile(const std::string& path) : impl_(std::make_unique<Impl>()) {
  Impl& f = *impl_;
  f.path = path;
  if (path == "-") {
    f.out = &std::cout;
    return;
  }
  if (path.empty()) throw Failure("empty output file name");
  struct stat st {};
  const bool exists = ::stat(path.c_str(), &st) == 0;
  if (exists && S_ISDIR(st.st_mode)) throw Failure(path + ": is a folder, not a file");
  if (exists && !S_ISREG(st.st_mode)) {
    // A device, a FIFO, a terminal: there is nothing to replace, write to it.
    f.file.open(path, std::ios::binary | std::ios::out);
    if (!f.file) throw Failure(path + ": cannot write: " + std::strerror(errno));
    f.out = &f.file;
    return;
  }
  const std::filesystem::path target(path);
  const std::filesystem::path dir = target.has_parent_path() ? target.parent_path() : ".";
  std::string leaf = ".";  // (appended, not "." + name: GCC 12 warns falsely on that)
  leaf.append(target.filename().string()).append(".takens-XXXXXX");
  std::string tmpl = (dir / leaf).string();
  const int fd = ::mkstemp(tmpl.data());
  if (fd < 0)
    throw Failure(path + ": cannot create a file in " + dir.string() + ": " + std::strerror(errno));
  f.temp = tmpl;
  // mkstemp makes it 0600; the result gets the old file's mode, or the usual 0666 & ~umask.
  mode_t mode = 0;
  if (exists) {
    mode = st.st_mode & 07777;
  } else {
    const mode_t mask = ::umask(0);
    ::umask(mask);
    mode = 0666 & ~mask;
  }
  ::fchmod(fd, mode);
  ::close(fd);
  f.file.open(f.temp, std::ios::binary | std::ios::out | std::ios::trunc);
  if (!f.file) {
    ::unlink(f.temp.c_str());
    throw Failure(path + ": cannot write: " + std::strerror(errno));
  }
  f.out = &f.file;
}

OutputFile::OutputFile(OutputFile&&) noexcept = default;
OutputFile& OutputFile::operator=(OutputFile&& other) noexcept {
  if (impl_) impl_->discard();
  impl_ = std::move(other.impl_);
  return *this;
}
OutputFile::~OutputFile() {
  if (impl_) impl_->discard();
}

std::ostream& OutputFile::stream() {
  return *impl_->out;
}
const std::string& OutputFile::path() const {
  return impl_->path;
}

void OutputFile::commit() {
  Impl& f = *impl_;
  if (f.committed) return;
  const std::string name = f.path == "-" ? std::string("standard output") : f.path;
  errno = 0;
  f.out->flush();
  if (!*f.out)
    throw Failure(name + ": write failed" +
                  (errno ? std::string(": ") + std::strerror(errno) : ""));
  if (f.out == &f.file) {
    f.file.close();
    if (f.file.fail())
      throw Failure(name + ": write failed on close" +
                    (errno ? std::string(": ") + std::strerror(errno) : ""));
  }
  if (!f.temp.empty() && ::rename(f.temp.c_str(), f.path.c_str()) != 0)
    throw Failure(name + ": cannot rename " + f.temp + " into place: " + std::strerror(errno));
  f.committed = true;
}

namespace {
// The file that `path` names: "-" is standard input as an input, standard output as an output
// (`std_fd`). False when there is none (a path that does not exist yet).
bool file_of(const std::string& path, int std_fd, struct stat& st) {
  return path == "-" ? ::fstat(std_fd, &st) == 0 : ::stat(path.c_str(), &st) == 0;
}
}  // namespace

void refuse_inputs(const std::string& output, const std::vector<std::string>& inputs) {
  struct stat out {};
  if (!file_of(output, STDOUT_FILENO, out)) return;
  for (const auto& in : inputs) {
    struct stat st {};
    if (!file_of(in, STDIN_FILENO, st)) continue;
    // Through standard input or output only a regular file can be destroyed (one terminal is
    // often both).
    if ((output == "-" || in == "-") && !S_ISREG(st.st_mode)) continue;
    if (st.st_dev == out.st_dev && st.st_ino == out.st_ino)
      throw Failure((output == "-" ? std::string("standard output") : output) +
                    ": is also an input (" + (in == "-" ? std::string("standard input") : in) +
                    "); refusing to overwrite it");
  }
}

ScratchDir::ScratchDir() {
  const char* tmp = std::getenv("TMPDIR");
  std::string tmpl = (std::filesystem::path(tmp && *tmp ? tmp : "/tmp") / "takens-XXXXXX").string();
  if (::mkdtemp(tmpl.data()) == nullptr)
    throw Failure("cannot make a temporary directory " + tmpl + ": " + std::strerror(errno));
  path_ = tmpl;
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

}  // namespace takens::sim
