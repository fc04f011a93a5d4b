#include "io/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <mutex>
#include <set>
#include <utility>

namespace voxel::io {
namespace {

Status CreateError(const std::string& path, int err) {
  std::string message = "cannot create " + path + ": " + std::strerror(err);
  if (err == ENOENT || err == ENOTDIR) return NotFound(message);
  return InvalidArgument(message);
}

// The temporaries that exist on disk and are ours to remove. Every change to the set happens
// together with the file operation (open, rename, unlink) under `mutex`, so the set never lags
// the disk. Never destroyed: the signal thread may use it while the process exits.
struct LiveTemporaries {
  std::mutex mutex;
  std::set<std::string> paths;
};

LiveTemporaries& Live() {
  static LiveTemporaries* const live = new LiveTemporaries;
  return *live;
}

void RemoveTemporary(const std::string& temp_path) {
  LiveTemporaries& live = Live();
  std::lock_guard<std::mutex> lock(live.mutex);
  ::unlink(temp_path.c_str());
  live.paths.erase(temp_path);
}

}  // namespace

StatusOr<AtomicFile> AtomicFile::Create(const std::string& path) {
  // pid + counter keeps concurrent writers (threads or processes) off each other's temporary;
  // O_EXCL makes a clash a retry, never a shared file. Mode 0666 lets the umask decide, as fopen.
  static std::atomic<uint64_t> counter{0};
  LiveTemporaries& live = Live();
  std::lock_guard<std::mutex> lock(live.mutex);
  for (int attempt = 0; attempt < 100; ++attempt) {
    std::string temp_path =
        path + ".tmp-" + std::to_string(getpid()) + "-" + std::to_string(counter.fetch_add(1));
    const int fd = ::open(temp_path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0) {
      if (errno == EEXIST) continue;
      return CreateError(path, errno);
    }
    FILE* file = ::fdopen(fd, "wb");
    if (file == nullptr) {
      const int err = errno;
      ::close(fd);
      ::unlink(temp_path.c_str());
      return CreateError(path, err);
    }
    live.paths.insert(temp_path);
    return AtomicFile(path, std::move(temp_path), file);
  }
  return CreateError(path, EEXIST);
}

AtomicFile::AtomicFile(AtomicFile&& other) noexcept
    : path_(std::move(other.path_)),
      temp_path_(std::move(other.temp_path_)),
      file_(std::exchange(other.file_, nullptr)),
      write_errno_(other.write_errno_) {}

AtomicFile& AtomicFile::operator=(AtomicFile&& other) noexcept {
  if (this != &other) {
    Discard();
    path_ = std::move(other.path_);
    temp_path_ = std::move(other.temp_path_);
    file_ = std::exchange(other.file_, nullptr);
    write_errno_ = other.write_errno_;
  }
  return *this;
}

AtomicFile::~AtomicFile() { Discard(); }

void AtomicFile::Discard() {
  if (file_ == nullptr) return;
  std::fclose(file_);
  file_ = nullptr;
  RemoveTemporary(temp_path_);
}

void AtomicFile::Write(const void* data, size_t size) {
  if (file_ == nullptr || write_errno_ != 0 || size == 0) return;
  if (std::fwrite(data, 1, size, file_) != size) write_errno_ = errno != 0 ? errno : EIO;
}

Status AtomicFile::Commit() {
  if (file_ == nullptr) return Internal("cannot write " + path_ + ": already committed");
  int err = write_errno_;
  if (err == 0 && (std::fflush(file_) != 0 || std::ferror(file_))) err = errno != 0 ? errno : EIO;
  // fclose can be the first to see a deferred error (NFS, quota), so it counts too.
  const int close_result = std::fclose(std::exchange(file_, nullptr));
  if (err == 0 && close_result != 0) err = errno;
  if (err != 0) {
    RemoveTemporary(temp_path_);
    return Internal("cannot write " + path_ + ": " + std::strerror(err));
  }
  {
    LiveTemporaries& live = Live();
    std::lock_guard<std::mutex> lock(live.mutex);
    if (std::rename(temp_path_.c_str(), path_.c_str()) != 0) {
      err = errno;
      ::unlink(temp_path_.c_str());
    }
    live.paths.erase(temp_path_);
  }
  if (err != 0) return InvalidArgument("cannot replace " + path_ + ": " + std::strerror(err));
  return Status::Ok();
}

void RemoveTemporariesAndExit(int exit_status, std::string_view message) {
  LiveTemporaries& live = Live();
  live.mutex.lock();  // never unlocked: Create and Commit on other threads wait here until _exit
  for (const std::string& temp_path : live.paths) ::unlink(temp_path.c_str());
  // One write(2), not stdio: a worker may hold stderr's stdio lock. Nothing to do if it fails.
  [[maybe_unused]] const ssize_t written = ::write(STDERR_FILENO, message.data(), message.size());
  ::_exit(exit_status);
}

}  // namespace voxel::io
