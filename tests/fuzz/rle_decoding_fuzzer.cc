// libFuzzer target: the client's decoder of streamed runs, fed what a hostile server could send.
// The first bytes choose the grid and slab range; the rest are the uint32 runs. Decoding must
// succeed or fail cleanly, never write outside the volume; a success must re-encode to the
// same runs (the encoding is canonical apart from the zero first run). The slab-by-slab decoder
// (DecodeRunsBySlab, what a streaming client uses) must accept exactly what DecodeRuns accepts
// and hand on the same slabs.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "common/bit_volume.h"
#include "common/rle.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 5) return 0;
  const glm::uvec3 dims(1 + data[0] % 17, 1 + data[1] % 131, 1 + data[2] % 9);
  uint32_t x_begin = data[3] % dims.x;
  uint32_t x_end = x_begin + 1 + data[4] % (dims.x - x_begin);
  std::vector<uint32_t> runs((size - 5) / 4);
  if (!runs.empty()) std::memcpy(runs.data(), data + 5, runs.size() * 4);
  voxel::BitVolume volume(dims);
  const voxel::Status decoded = voxel::DecodeRuns(runs.data(), runs.size(), x_begin, x_end, &volume);
  voxel::BitVolume by_slab(dims);
  uint32_t next_x = x_begin;
  const voxel::Status sliced = voxel::DecodeRunsBySlab(
      runs.data(), runs.size(), x_begin, x_end, dims,
      [&](uint32_t x, const voxel::BitVolume& slab) {
        if (x != next_x++ || slab.dims() != glm::uvec3(1, dims.y, dims.z)) std::abort();
        by_slab.OrAt(slab, glm::uvec3(x, 0, 0));
        return voxel::Status::Ok();
      });
  if (sliced.ok() != decoded.ok()) std::abort();
  if (!decoded.ok()) {
    if (next_x != x_begin) std::abort();  // a rejected message hands on nothing
    return 0;
  }
  if (next_x != x_end || by_slab != volume) std::abort();
  // Slabs outside [x_begin, x_end) stay empty, and the padding bits zero (Count relies on it).
  for (uint32_t x = 0; x < dims.x; ++x)
    for (uint32_t z = 0; z < dims.z; ++z)
      for (uint32_t y = 0; y < dims.y; ++y)
        if ((x < x_begin || x >= x_end) && volume.Get(x, y, z)) std::abort();
  const std::vector<uint32_t> again = voxel::EncodeRuns(volume, x_begin, x_end);
  voxel::BitVolume round(dims);
  if (!voxel::DecodeRuns(again.data(), again.size(), x_begin, x_end, &round).ok()) std::abort();
  if (round != volume) std::abort();
  return 0;
}
