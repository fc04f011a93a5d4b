// The wire checksum's cost: zlib's crc32 against ISA-L's (common/rle.cc uses ISA-L) on the same
// bytes in one process, and VolumeChecksum::Add (crc32 and solid count) on one x slab of an
// n x n grid, as the server runs it per slab sent and the client per slab received.
// usage: checksum_bench [-n 4096] [--repeat 50]
#include <chrono>
#include <cstdio>
#include <random>
#include <vector>

#include <CLI/CLI.hpp>
#include <isa-l/crc.h>
#include <zlib.h>

#include "common/bit_volume.h"
#include "common/rle.h"

namespace {

using Clock = std::chrono::steady_clock;

template <typename Fn>
double MsPerCall(int repeat, Fn&& fn) {
  const Clock::time_point start = Clock::now();
  for (int i = 0; i < repeat; ++i) fn();
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count() / repeat;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("Times the wire checksum: zlib against ISA-L, and one slab's VolumeChecksum.");
  uint32_t n = 4096;
  int repeat = 50;
  app.add_option("-n", n, "the slab is n x n voxels (a disc of radius 0.37 n)")->capture_default_str();
  app.add_option("--repeat", repeat, "calls per figure")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  std::vector<unsigned char> bytes(size_t(2) << 20);
  std::mt19937 random(1);
  for (unsigned char& b : bytes) b = static_cast<unsigned char>(random());
  uLong zlib_crc = 0;
  uint32_t isal_crc = 0;
  const double zlib_ms = MsPerCall(repeat, [&] { zlib_crc = crc32_z(0, bytes.data(), bytes.size()); });
  const double isal_ms = MsPerCall(repeat, [&] { isal_crc = crc32_gzip_refl(0, bytes.data(), bytes.size()); });

  voxel::BitVolume slab(glm::uvec3(1, n, n));
  const double r = 0.37 * n, c = 0.5 * n;
  for (uint32_t z = 0; z < n; ++z)
    for (uint32_t y = 0; y < n; ++y)
      if ((y - c) * (y - c) + (z - c) * (z - c) < r * r) slab.Set(0, y, z);
  const double slab_ms = MsPerCall(repeat, [&] {
    voxel::VolumeChecksum checksum;
    checksum.Add(slab);
    (void)checksum.Finish();
  });
  const double runs_ms = MsPerCall(repeat, [&] { (void)voxel::EncodeRuns(slab, 0, 1); });
  std::printf("2 MiB of random bytes: zlib crc32 %.3f ms, ISA-L %.3f ms (%s)\n", zlib_ms, isal_ms,
              uint32_t(zlib_crc) == isal_crc ? "same value" : "DIFFERENT VALUES");
  std::printf("one %u x %u slab: VolumeChecksum %.3f ms, EncodeRuns %.3f ms\n", n, n, slab_ms, runs_ms);
  return uint32_t(zlib_crc) == isal_crc ? 0 : 1;
}
