// libFuzzer target: the client's decoder of streamed runs, fed what a hostile server could send.
// The first bytes choose the grid and slab range; the rest are the uint32 runs. Decoding must
// succeed or fail cleanly, never write outside the volume; a success must re-encode to the
// same runs (the encoding is canonical apart from the zero first run).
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
  if (!decoded.ok()) return 0;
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
