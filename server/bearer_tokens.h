// The bearer tokens of --auth-token-file, checked on every Voxelizer call. The file holds one
// token per line ('#' comments and blank lines ignored; common/flag_files.h ParseTokenFile). It is read again when it changes (its
// modification time or size), looked at most once a second, so that a rotated Kubernetes Secret
// takes effect without a restart; a reload that fails keeps the tokens already loaded.
#pragma once

#include <chrono>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace voxel::server {

class BearerTokens {
 public:
  // Errors: INVALID_ARGUMENT naming the file when it cannot be read or lists no token.
  static StatusOr<std::unique_ptr<BearerTokens>> Load(const std::string& path);

  // `authorization`: the call's "authorization" metadata, if sent. OK for "Bearer <token>" with
  // a listed token (compared in constant time); UNAUTHENTICATED saying what is wrong otherwise.
  // Thread-safe.
  Status Check(std::optional<std::string_view> authorization) const;

 private:
  struct FileStamp {
    int64_t mtime_ns = 0;
    int64_t size = -1;
    bool operator==(const FileStamp& o) const { return mtime_ns == o.mtime_ns && size == o.size; }
  };
  static std::optional<FileStamp> StampOf(const std::string& path);
  std::vector<std::string> Current() const;  // reloads first when due

  const std::string path_;
  mutable std::mutex mutex_;
  mutable std::vector<std::string> tokens_;   // guarded by mutex_
  mutable FileStamp stamp_;                   // guarded by mutex_
  mutable std::chrono::steady_clock::time_point next_look_;  // guarded by mutex_

  explicit BearerTokens(std::string path) : path_(std::move(path)) {}
};

}  // namespace voxel::server
