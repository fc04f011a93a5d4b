#include "io/volume_stream_writer.h"

#include <algorithm>
#include <bit>
#include <utility>

namespace voxel::io {
namespace {

std::string Dims(glm::uvec3 d) {
  return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

}  // namespace

Status ForEachSlab(const BitVolume& volume, const std::function<Status(const BitVolume&)>& add) {
  const glm::uvec3 d = volume.dims();
  BitVolume slab(glm::uvec3(1, d.y, d.z));
  // Slab x's rows are contiguous in the volume: (x, z = 0..nz-1), binvox order.
  const size_t slab_words = size_t(d.z) * volume.row_words();
  for (uint32_t x = 0; x < d.x; ++x) {
    if (slab_words > 0) std::copy(volume.Row(x, 0), volume.Row(x, 0) + slab_words, slab.data());
    RETURN_IF_ERROR(add(slab));
  }
  return Status::Ok();
}

Status SlabOrder::Next(const BitVolume& slab) {
  if (slab.dims() != glm::uvec3(1, dims_.y, dims_.z))
    return InvalidArgument(format_ + ": a slab must be " + Dims(glm::uvec3(1, dims_.y, dims_.z)) +
                           ", got " + Dims(slab.dims()));
  if (next_x_ >= dims_.x)
    return InvalidArgument(format_ + ": more slabs than the grid's " + std::to_string(dims_.x));
  ++next_x_;
  return Status::Ok();
}

Status SlabOrder::Done() const {
  if (next_x_ != dims_.x)
    return InvalidArgument(format_ + ": " + std::to_string(next_x_) + " of " +
                           std::to_string(dims_.x) + " slabs written");
  return Status::Ok();
}

void SlabSamples(const BitVolume& volume, uint32_t x, uint8_t* out) {
  // Rows run along y for each z; here z is fastest, so each row's set bits are scattered into
  // a zeroed buffer.
  const glm::uvec3 d = volume.dims();
  std::fill(out, out + size_t(d.y) * d.z, uint8_t(0));
  for (uint32_t z = 0; z < d.z; ++z) {
    const uint64_t* row = volume.Row(x, z);
    for (size_t w = 0; w < volume.row_words(); ++w)
      for (uint64_t bits = row[w]; bits != 0; bits &= bits - 1) {
        const size_t y = w * 64 + size_t(std::countr_zero(bits));
        out[y * d.z + z] = 1;
      }
  }
}

SampleStreamWriter::SampleStreamWriter(AtomicFile file, SlabOrder order)
    : file_(std::move(file)), order_(std::move(order)),
      samples_(size_t(order_.dims().y) * order_.dims().z) {}

StatusOr<SampleStreamWriter> SampleStreamWriter::Create(std::string_view format,
                                                        const std::string& path, glm::uvec3 dims,
                                                        std::string_view header) {
  ASSIGN_OR_RETURN(AtomicFile file, AtomicFile::Create(path));
  file.Write(header);
  return SampleStreamWriter(std::move(file), SlabOrder(format, dims));
}

Status SampleStreamWriter::AddSlab(const BitVolume& slab) {
  RETURN_IF_ERROR(order_.Next(slab));
  SlabSamples(slab, 0, samples_.data());
  file_.Write(samples_.data(), samples_.size());
  return Status::Ok();
}

Status SampleStreamWriter::Finish() {
  RETURN_IF_ERROR(order_.Done());
  return file_.Commit();
}

}  // namespace voxel::io
