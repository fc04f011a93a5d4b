#include "io/npy_writer.h"

#include <zip.h>

#include <algorithm>
#include <bit>
#include <cstring>
#include <memory>

#include "io/atomic_file.h"
#include "io/volume_formats.h"

namespace voxel::io {
namespace {

// NumPy's format 1.0: magic, version, little-endian header length, then a Python dict literal
// padded with spaces and ended by '\n' so that the data starts 64-byte aligned.
std::string NpyHeader(const std::string& descr, const std::vector<size_t>& shape) {
  std::string dims;
  for (size_t n : shape) dims += std::to_string(n) + ", ";
  if (shape.size() > 1) dims.resize(dims.size() - 2);  // (3,) keeps its comma; (a, b, c) drops it
  if (shape.size() == 1) dims.pop_back();
  std::string dict = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (" + dims + "), }";
  const size_t unpadded = 10 + dict.size() + 1;
  dict.append((64 - unpadded % 64) % 64, ' ');
  dict += '\n';
  std::string header = "\x93NUMPY";
  header += char(1);
  header += char(0);
  header += char(dict.size() & 0xff);
  header += char(dict.size() >> 8);
  return header + dict;
}

// A zip source (libzip's callback protocol) that reads the volume's .npy bytes as the archive
// is written: the compressor pulls one x slab at a time.
zip_int64_t ReadNpyForZip(void* user, void* data, zip_uint64_t len, zip_source_cmd_t command) {
  auto* bytes = static_cast<NpyVolumeBytes*>(user);
  switch (command) {
    case ZIP_SOURCE_OPEN:
    case ZIP_SOURCE_CLOSE:
    case ZIP_SOURCE_FREE:
      return 0;
    case ZIP_SOURCE_READ:
      return zip_int64_t(bytes->Read(static_cast<uint8_t*>(data), size_t(len)));
    case ZIP_SOURCE_STAT: {
      auto* stat = static_cast<zip_stat_t*>(data);
      zip_stat_init(stat);
      stat->size = bytes->size();
      stat->valid |= ZIP_STAT_SIZE;
      return sizeof(*stat);
    }
    case ZIP_SOURCE_ERROR:  // nothing here fails; libzip still asks: {ZIP_ER_OK, errno 0}
      std::memset(data, 0, 2 * sizeof(int));
      return 2 * sizeof(int);
    case ZIP_SOURCE_SUPPORTS:
      return zip_source_make_command_bitmap(ZIP_SOURCE_OPEN, ZIP_SOURCE_READ, ZIP_SOURCE_CLOSE,
                                            ZIP_SOURCE_STAT, ZIP_SOURCE_ERROR, ZIP_SOURCE_FREE, -1);
    default:
      return -1;
  }
}

// Level 1, not zlib's default 6: bun_zipper at 1024^3 deflates in 1.5 s instead of 5.7 s, to
// 7.9 MB instead of 2.4 MB (docs/benchmarks.md); a volume's long runs compress well either way.
constexpr zip_uint32_t kDeflateLevel = 1;

struct ZipSourceFree {
  void operator()(zip_source_t* source) const { zip_source_free(source); }
};
struct ZipDiscard {
  void operator()(zip_t* archive) const { zip_discard(archive); }
};

Status ZipError(const std::string& path, const std::string& what, zip_error_t* error) {
  return Internal("npz " + path + ": " + what + ": " + zip_error_strerror(error));
}

}  // namespace

NpyVolumeBytes::NpyVolumeBytes(const BitVolume& volume)
    : volume_(volume),
      dims_(volume.dims()),
      header_(NpyHeader("|u1", {dims_.x, dims_.y, dims_.z})),
      slab_bytes_(size_t(dims_.y) * dims_.z),
      slab_(slab_bytes_) {}

size_t NpyVolumeBytes::Read(uint8_t* out, size_t capacity) {
  size_t done = 0;
  while (done < capacity && position_ < size()) {
    if (position_ < header_.size()) {
      const size_t n = std::min(capacity - done, size_t(header_.size() - position_));
      std::memcpy(out + done, header_.data() + position_, n);
      done += n;
      position_ += n;
      continue;
    }
    const uint64_t data_at = position_ - header_.size();
    const uint32_t x = uint32_t(data_at / slab_bytes_);
    const size_t offset = size_t(data_at % slab_bytes_);
    if (filled_slab_ != int64_t(x)) {
      SlabSamples(volume_, x, slab_.data());
      filled_slab_ = x;
    }
    const size_t n = std::min(capacity - done, slab_bytes_ - offset);
    std::memcpy(out + done, slab_.data() + offset, n);
    done += n;
    position_ += n;
  }
  return done;
}

std::string NpyFloat64Array(const std::vector<double>& values, const std::vector<size_t>& shape) {
  std::string file = NpyHeader("<f8", shape);
  static_assert(std::endian::native == std::endian::little, "'<f8' is written as the host's bytes");
  file.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(double));
  return file;
}

StatusOr<NpyStreamWriter> NpyStreamWriter::Create(const std::string& path, const Grid& grid) {
  RETURN_IF_ERROR(CheckWritableGrid("npy", path, grid));
  const glm::uvec3 d = grid.dims;
  ASSIGN_OR_RETURN(SampleStreamWriter samples,
                   SampleStreamWriter::Create("npy " + path, path, d, NpyHeader("|u1", {d.x, d.y, d.z})));
  return NpyStreamWriter(std::move(samples));
}

Status WriteNpy(const std::string& path, const BitVolume& volume, const Grid& grid) {
  RETURN_IF_ERROR(CheckWritableVolume("npy", path, volume, grid));
  return WriteSlabs(volume, NpyStreamWriter::Create(path, grid));
}

Status WriteNpz(const std::string& path, const BitVolume& volume, const Grid& grid) {
  RETURN_IF_ERROR(CheckWritableVolume("npz", path, volume, grid));
  // Opened first, so that a bad path fails before any compression.
  ASSIGN_OR_RETURN(AtomicFile file, AtomicFile::Create(path));

  zip_error_t error;
  zip_error_init(&error);
  std::unique_ptr<zip_source_t, ZipSourceFree> archive_bytes(zip_source_buffer_create(nullptr, 0, 0, &error));
  if (!archive_bytes) return ZipError(path, "creating the archive buffer", &error);
  zip_source_keep(archive_bytes.get());  // zip_close would free it; its bytes are read after
  std::unique_ptr<zip_t, ZipDiscard> archive(zip_open_from_source(archive_bytes.get(), ZIP_TRUNCATE, &error));
  if (!archive) return ZipError(path, "opening the archive", &error);

  NpyVolumeBytes volume_bytes(volume);
  const std::string origin = NpyFloat64Array({grid.origin.x, grid.origin.y, grid.origin.z}, {3});
  const std::string voxel_size = NpyFloat64Array({grid.voxel_size}, {});
  struct Member {
    const char* name;
    zip_source_t* source;
  };
  const Member members[] = {
      {"volume.npy", zip_source_function(archive.get(), ReadNpyForZip, &volume_bytes)},
      {"origin.npy", zip_source_buffer(archive.get(), origin.data(), origin.size(), 0)},
      {"voxel_size.npy", zip_source_buffer(archive.get(), voxel_size.data(), voxel_size.size(), 0)},
  };
  for (const Member& member : members) {
    if (member.source == nullptr) return ZipError(path, member.name, zip_get_error(archive.get()));
    const zip_int64_t index = zip_file_add(archive.get(), member.name, member.source, ZIP_FL_ENC_UTF_8);
    if (index < 0) {
      zip_source_free(member.source);
      return ZipError(path, member.name, zip_get_error(archive.get()));
    }
    if (zip_set_file_compression(archive.get(), zip_uint64_t(index), ZIP_CM_DEFLATE, kDeflateLevel) != 0)
      return ZipError(path, member.name, zip_get_error(archive.get()));
  }
  // Compresses every member into archive_bytes; the archive handle is spent either way.
  if (zip_close(archive.get()) != 0) return ZipError(path, "compressing", zip_get_error(archive.get()));
  archive.release();

  if (zip_source_open(archive_bytes.get()) != 0)
    return ZipError(path, "reading the archive", zip_source_error(archive_bytes.get()));
  std::vector<uint8_t> buffer(size_t(1) << 20);
  zip_int64_t n;
  while ((n = zip_source_read(archive_bytes.get(), buffer.data(), buffer.size())) > 0)
    file.Write(buffer.data(), size_t(n));
  zip_source_close(archive_bytes.get());
  if (n < 0) return ZipError(path, "reading the archive", zip_source_error(archive_bytes.get()));
  return file.Commit();
}

}  // namespace voxel::io
