// SPDX-License-Identifier: Apache-2.0
// Output files that never destroy what a user owns: one helper for every file the tools write.
//
// OutputFile writes to a temporary file in the target's own folder (".<name>.takens-XXXXXX") and
// renames it into place on commit(): nobody sees half a file, and a failure (a full disk, an
// error in the middle) leaves whatever was there before untouched; the temporary file is removed
// when the OutputFile goes without commit(). A target that exists and is not a regular file
// (/dev/null, /dev/full, a FIFO, a terminal) is written directly; "-" is standard output.
// commit() flushes and checks every write: a failed write is an Failure, never a silent loss.
//
// refuse_inputs() makes an output that is one of the inputs an Failure: the same file by device
// and inode, whatever path names it (a symbolic link, "./x", a hard link, a shell redirection).
//
// ScratchDir is a private temporary directory (mkdtemp under $TMPDIR or /tmp, mode 0700) for
// files nobody asked for (gnuplot's data), removed with its contents when it goes.
// Cost: one temporary file and one rename per output.
#pragma once

#include <filesystem>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

namespace takens::sim {

class OutputFile {
 public:
  // Opens `path` ("-": standard output) for writing; throws Failure when its folder cannot take a
  // file.
  explicit OutputFile(const std::string& path);
  OutputFile(OutputFile&&) noexcept;
  OutputFile& operator=(OutputFile&&) noexcept;
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;
  ~OutputFile();  // without commit(): removes the temporary file, never throws

  std::ostream& stream();
  const std::string& path() const;
  // Flushes, checks, closes and renames into place. Throws Failure "<path>: write failed: <why>".
  void commit();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Throws Failure "<output>: is also an input (<input>); refusing to overwrite it" when `output`
// exists and is the same file as one of `inputs` (paths that do not exist are skipped). "-" is
// standard output as the output and standard input as an input, compared when it is a regular
// file (`-o - >> input`, `- < output`).
void refuse_inputs(const std::string& output, const std::vector<std::string>& inputs);

class ScratchDir {
 public:
  ScratchDir();  // throws Failure when no temporary directory can be made
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  ~ScratchDir();  // removes the directory and everything in it
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace takens::sim
