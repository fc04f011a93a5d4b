// All-or-nothing file output: a reader of the target path sees either the old file (or none) or
// the complete new one, never a half-written file, and a failed write leaves nothing behind.
#pragma once

#include <cstddef>
#include <cstdio>
#include <string>
#include <string_view>
#include <utility>

#include "common/status.h"

namespace voxel::io {

// Bytes go to a temporary file beside the target (same directory, so that the final rename is
// atomic); Commit() renames it over the target. Destroying the object without a successful
// Commit() removes the temporary. Move-only; owns the open stream. Every temporary not yet
// renamed or removed is listed process-wide, for RemoveTemporariesAndExit.
class AtomicFile {
 public:
  // Errors name `path`: NOT_FOUND (missing directory), INVALID_ARGUMENT (e.g. no permission).
  static StatusOr<AtomicFile> Create(const std::string& path);

  AtomicFile(AtomicFile&& other) noexcept;
  AtomicFile& operator=(AtomicFile&& other) noexcept;
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  ~AtomicFile();

  // Appends bytes. Writers need not check each call: the first failure is remembered, later
  // writes are dropped, and Commit() reports it.
  void Write(const void* data, size_t size);
  void Write(std::string_view bytes) { Write(bytes.data(), bytes.size()); }
  // For code that writes through stdio itself (libpng); its errors also surface in Commit().
  FILE* stream() const { return file_; }
  // The temporary's name, for a library that opens files by name itself (OpenVDB's io::File);
  // Commit() then renames what that library wrote there.
  const std::string& temp_path() const { return temp_path_; }

  // Flushes, closes and renames over the target; the object is spent afterwards either way.
  // Errors name the path: INTERNAL (I/O error such as a full disk), INVALID_ARGUMENT (the target
  // cannot be replaced, e.g. it is a directory).
  Status Commit();

 private:
  AtomicFile(std::string path, std::string temp_path, FILE* file)
      : path_(std::move(path)), temp_path_(std::move(temp_path)), file_(file) {}
  void Discard();

  std::string path_;
  std::string temp_path_;
  FILE* file_ = nullptr;
  int write_errno_ = 0;  // errno of the first failed Write, 0 if none
};

// Ends the process as a fatal signal would, except that no temporary is left: removes the
// temporary of every AtomicFile not yet committed or discarded, writes `message` to stderr and
// _exit()s with `exit_status` (no destructors, atexit handlers or stdio flushes: other threads
// are still writing). Meant for a thread that took SIGINT/SIGTERM from sigwait(), not for a
// signal handler: it takes the registry's mutex and keeps it to the end, so that no temporary
// can be created (or renamed over its target) after the sweep. Other threads go on until the
// _exit; a library that reopens a temporary by name (OpenVDB) could recreate it in that moment.
[[noreturn]] void RemoveTemporariesAndExit(int exit_status, std::string_view message);

}  // namespace voxel::io
