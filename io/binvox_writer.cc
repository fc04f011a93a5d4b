#include "io/binvox_writer.h"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string_view>
#include <vector>

#include "io/atomic_file.h"

namespace voxel::io {
namespace {

using File = std::unique_ptr<FILE, int (*)(FILE*)>;

Status OpenError(const std::string& verb, const std::string& path) {
  const int err = errno;
  std::string message = "cannot " + verb + " " + path + ": " + std::strerror(err);
  if (err == ENOENT || err == ENOTDIR) return NotFound(message);
  return InvalidArgument(message);
}

// Runs are streamed through a small buffer: a checkerboard volume would need two bytes per
// voxel, far too much to build in memory first.
class RunWriter {
 public:
  explicit RunWriter(AtomicFile& file) : file_(file) { buffer_.reserve(kBufferBytes); }

  void Add(bool value, uint64_t length) {
    while (length > 0) {
      const uint8_t count = uint8_t(std::min<uint64_t>(length, 255));
      buffer_.push_back(value ? 1 : 0);
      buffer_.push_back(count);
      length -= count;
      if (buffer_.size() >= kBufferBytes) Flush();
    }
  }
  void Flush() {
    file_.Write(buffer_.data(), buffer_.size());
    buffer_.clear();
  }

 private:
  static constexpr size_t kBufferBytes = 1 << 16;
  AtomicFile& file_;
  std::vector<uint8_t> buffer_;
};

Status CheckGrid(const Grid& grid) {
  const glm::uvec3 d = grid.dims;
  if (d.x != d.y || d.y != d.z)
    return InvalidArgument("binvox needs a cubic grid (nx == ny == nz), got " +
                           std::to_string(d.x) + "x" + std::to_string(d.y) + "x" +
                           std::to_string(d.z) + "; fit the grid with cubic = true");
  if (d.x == 0) return InvalidArgument("binvox: the grid is empty");
  if (!(grid.voxel_size > 0.0) || !std::isfinite(grid.voxel_size))
    return InvalidArgument("binvox: voxel size must be positive and finite");
  return Status::Ok();
}

Status WriteHeader(const Grid& grid, AtomicFile& file) {
  const uint32_t d = grid.dims.x;
  char header[256];
  const int n = std::snprintf(header, sizeof header,
                              "#binvox 1\ndim %u %u %u\ntranslate %.17g %.17g %.17g\nscale "
                              "%.17g\ndata\n",
                              d, d, d, grid.origin.x, grid.origin.y, grid.origin.z,
                              double(d) * grid.voxel_size);
  if (n <= 0 || size_t(n) >= sizeof header) return Internal("binvox: header does not fit");
  file.Write(header, size_t(n));
  return Status::Ok();
}

Status WriteFile(const std::string& path, const BitVolume& volume, const Grid& grid) {
  ASSIGN_OR_RETURN(AtomicFile file, AtomicFile::Create(path));
  RETURN_IF_ERROR(WriteHeader(grid, file));
  RunWriter runs(file);
  volume.ForEachRun([&runs](bool value, uint64_t length) { runs.Add(value, length); });
  runs.Flush();
  return file.Commit();
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t'))
    s.remove_suffix(1);
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  return s;
}

std::vector<std::string_view> Split(std::string_view s) {
  std::vector<std::string_view> words;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    const size_t start = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t') ++i;
    if (i > start) words.push_back(s.substr(start, i - start));
  }
  return words;
}

template <typename T>
bool ParseWord(std::string_view word, T& value) {
  auto [end, ec] = std::from_chars(word.data(), word.data() + word.size(), value);
  return ec == std::errc() && end == word.data() + word.size();
}

// Sets `length` voxels from binvox position `start` on (rows of ny bits, in binvox order).
void SetRun(BitVolume& volume, uint64_t start, uint64_t length) {
  const uint64_t ny = volume.dims().y;
  while (length > 0) {
    const uint64_t row = start / ny;
    uint32_t y = uint32_t(start % ny);
    const uint64_t in_row = std::min<uint64_t>(length, ny - y);
    uint64_t* words = volume.data() + row * volume.row_words();
    for (uint64_t left = in_row; left > 0;) {
      const uint32_t bit = y & 63;
      const uint64_t take = std::min<uint64_t>(left, 64 - bit);
      const uint64_t mask = (take == 64 ? ~uint64_t(0) : ((uint64_t(1) << take) - 1)) << bit;
      words[y >> 6] |= mask;
      y += uint32_t(take);
      left -= take;
    }
    start += in_row;
    length -= in_row;
  }
}

StatusOr<std::pair<BitVolume, Grid>> ParseBinvox(std::string_view bytes) {
  // Caps keep the header scan bounded on garbage and D^3 far from overflowing 64 bits.
  constexpr size_t kMaxHeaderLines = 64;
  constexpr uint64_t kMaxDim = 1u << 20;
  size_t pos = 0;
  bool have_dim = false, have_translate = false, have_scale = false, have_data = false;
  uint64_t dims[3] = {0, 0, 0};
  double translate[3] = {0, 0, 0};
  double scale = 0.0;
  for (size_t line = 1; line <= kMaxHeaderLines && !have_data; ++line) {
    const size_t eol = bytes.find('\n', pos);
    if (eol == std::string_view::npos) return InvalidArgument("header has no 'data' line");
    const std::string_view text = Trim(bytes.substr(pos, eol - pos));
    pos = eol + 1;
    const std::vector<std::string_view> words = Split(text);
    const std::string at = "line " + std::to_string(line) + ": ";
    if (line == 1) {
      if (words.size() != 2 || words[0] != "#binvox" || words[1] != "1")
        return InvalidArgument(at + "expected '#binvox 1'");
      continue;
    }
    if (words.empty()) continue;
    if (words[0] == "data") {
      if (words.size() != 1) return InvalidArgument(at + "junk after 'data'");
      have_data = true;
    } else if (words[0] == "dim") {
      if (have_dim || words.size() != 4) return InvalidArgument(at + "bad or repeated 'dim'");
      for (int a = 0; a < 3; ++a)
        if (!ParseWord(words[1 + a], dims[a]) || dims[a] == 0 || dims[a] > kMaxDim)
          return InvalidArgument(at + "dim must be three integers in 1.." +
                                 std::to_string(kMaxDim));
      have_dim = true;
    } else if (words[0] == "translate") {
      if (have_translate || words.size() != 4)
        return InvalidArgument(at + "bad or repeated 'translate'");
      for (int a = 0; a < 3; ++a)
        if (!ParseWord(words[1 + a], translate[a]) || !std::isfinite(translate[a]))
          return InvalidArgument(at + "translate must be three finite numbers");
      have_translate = true;
    } else if (words[0] == "scale") {
      if (have_scale || words.size() != 2) return InvalidArgument(at + "bad or repeated 'scale'");
      if (!ParseWord(words[1], scale) || !std::isfinite(scale) || !(scale > 0.0))
        return InvalidArgument(at + "scale must be a positive finite number");
      have_scale = true;
    } else {
      return InvalidArgument(at + "unknown header line '" + std::string(text.substr(0, 40)) + "'");
    }
  }
  if (!have_data) return InvalidArgument("header has no 'data' line");
  if (!have_dim || !have_translate || !have_scale)
    return InvalidArgument("header lacks one of 'dim', 'translate', 'scale'");
  if (dims[0] != dims[1] || dims[1] != dims[2])
    return InvalidArgument("non-cubic dims are not supported (binvox has one size)");

  const std::string_view data = bytes.substr(pos);
  if (data.size() % 2 != 0) return InvalidArgument("data has an odd number of bytes");
  const uint64_t total = dims[0] * dims[1] * dims[2];
  // Validated before allocating, so a small file cannot ask for a huge volume.
  uint64_t covered = 0;
  for (size_t i = 0; i < data.size(); i += 2) {
    const uint8_t value = uint8_t(data[i]), count = uint8_t(data[i + 1]);
    if (value > 1)
      return InvalidArgument("data: value byte " + std::to_string(value) + " at pair " +
                             std::to_string(i / 2) + " is not 0 or 1");
    if (count == 0)
      return InvalidArgument("data: run of length 0 at pair " + std::to_string(i / 2));
    covered += count;
    if (covered > total) return InvalidArgument("data: runs cover more than D^3 voxels");
  }
  if (covered != total) return InvalidArgument("data: runs cover fewer than D^3 voxels");

  const uint32_t d = uint32_t(dims[0]);
  BitVolume volume{glm::uvec3(d)};
  uint64_t at = 0;
  for (size_t i = 0; i < data.size(); i += 2) {
    const uint8_t count = uint8_t(data[i + 1]);
    if (data[i] == 1) SetRun(volume, at, count);
    at += count;
  }
  Grid grid;
  grid.dims = glm::uvec3(d);
  grid.origin = glm::dvec3(translate[0], translate[1], translate[2]);
  grid.voxel_size = scale / d;
  return std::make_pair(std::move(volume), grid);
}

}  // namespace

Status WriteBinvox(const std::string& path, const BitVolume& volume, const Grid& grid) {
  RETURN_IF_ERROR(CheckGrid(grid));
  if (volume.dims() != grid.dims) return InvalidArgument("binvox: volume dims differ from grid dims");
  return WriteFile(path, volume, grid);
}

struct BinvoxStreamWriter::State {
  State(AtomicFile f, const Grid& g)
      : file(std::move(f)), grid(g), runs(file),
        tracker([this](bool value, uint64_t length) { runs.Add(value, length); }) {}
  AtomicFile file;
  Grid grid;
  RunWriter runs;
  RunTracker tracker;
  uint32_t next_x = 0;
};

BinvoxStreamWriter::BinvoxStreamWriter(std::unique_ptr<State> state) : state_(std::move(state)) {}
BinvoxStreamWriter::BinvoxStreamWriter(BinvoxStreamWriter&&) noexcept = default;
BinvoxStreamWriter& BinvoxStreamWriter::operator=(BinvoxStreamWriter&&) noexcept = default;
BinvoxStreamWriter::~BinvoxStreamWriter() = default;

StatusOr<BinvoxStreamWriter> BinvoxStreamWriter::Create(const std::string& path, const Grid& grid) {
  RETURN_IF_ERROR(CheckGrid(grid));
  ASSIGN_OR_RETURN(AtomicFile file, AtomicFile::Create(path));
  auto state = std::make_unique<State>(std::move(file), grid);
  RETURN_IF_ERROR(WriteHeader(grid, state->file));
  return BinvoxStreamWriter(std::move(state));
}

Status BinvoxStreamWriter::AddSlab(const BitVolume& slab) {
  const glm::uvec3 d = state_->grid.dims;
  if (slab.dims() != glm::uvec3(1, d.y, d.z))
    return InvalidArgument("binvox: a slab must be 1x" + std::to_string(d.y) + "x" + std::to_string(d.z));
  if (state_->next_x >= d.x) return InvalidArgument("binvox: more slabs than the grid has");
  for (uint32_t z = 0; z < d.z; ++z) state_->tracker.AddRow(slab.Row(0, z), d.y);
  ++state_->next_x;
  return Status::Ok();
}

Status BinvoxStreamWriter::Finish() {
  if (state_->next_x != state_->grid.dims.x)
    return InvalidArgument("binvox: " + std::to_string(state_->next_x) + " of " +
                           std::to_string(state_->grid.dims.x) + " slabs written");
  state_->tracker.Finish();
  state_->runs.Flush();
  return state_->file.Commit();
}

StatusOr<std::pair<BitVolume, Grid>> ReadBinvox(const std::string& path) {
  File file(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!file) return OpenError("open", path);
  struct stat info;
  if (fstat(fileno(file.get()), &info) != 0 || !S_ISREG(info.st_mode))
    return InvalidArgument("cannot read " + path + ": not a regular file");
  std::string bytes(size_t(info.st_size), '\0');
  if (std::fread(bytes.data(), 1, bytes.size(), file.get()) != bytes.size())
    return InvalidArgument("cannot read " + path + ": " + std::strerror(errno));
  StatusOr<std::pair<BitVolume, Grid>> parsed = ParseBinvox(bytes);
  if (!parsed.ok()) return InvalidArgument(path + ": " + parsed.status().message());
  return parsed;
}

}  // namespace voxel::io
