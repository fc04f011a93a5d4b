// One job cut into x ranges of its grid (VoxelizeOptions.x_begin/x_end), the ranges run in
// parallel on several servers (or replicas), their slabs handed on in x order as one volume.
// Each range holds exactly the voxels the whole job gives those slabs, so the result is the
// unsplit job's, slab for slab.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "client/lib/voxelizer_client.h"
#include "common/grid.h"
#include "common/status.h"
#include "voxelizer/v1/voxelizer.pb.h"

namespace voxel::client {

struct SplitSettings {
  uint32_t parts = 2;  // ranges, of nearly equal width (fewer when the grid has fewer slabs)
  // Further attempts per range after a retryable failure (UNAVAILABLE, or RESOURCE_EXHAUSTED
  // with the server's retry pushback), each on the next client in turn.
  int retries = 2;
  std::chrono::milliseconds deadline{0};  // per attempt; zero: none
  size_t chunk_bytes = size_t(1) << 20;
};

struct SplitReport {
  uint32_t parts = 0;
  uint32_t retries = 0;  // attempts made beyond the first, over all ranges
};

// The grid a server fits for `options` around the mesh in `draco_bytes`: decoded and fitted
// here with the same code, so that the ranges can be cut before any call. Errors: the decode's
// INVALID_ARGUMENT, FitGrid's.
StatusOr<Grid> FitGridForRequest(std::string_view draco_bytes,
                                 const voxelizer::v1::VoxelizeOptions& options);

// Runs the job of `options` (whose own x range must be unset) as settings.parts ranges, range
// i first on clients[i % clients.size()], all at once. `receiver` gets `start` once, with the
// whole grid and a header whose range is [0, nx), then every slab x = 0 .. nx - 1 in order, on
// one thread at a time (any of the calls' threads). Slabs of a range that arrive before the
// ranges ahead of it are done are held, run-length encoded, until their turn: memory is the
// runs of the ranges not yet reached, at most (parts - 1) / parts of the volume's runs.
// A retried range skips the slabs already handed on (they are the same voxels). Each range's
// crc32 and solid count are checked by its call; the result's summary holds the solid count
// over all ranges (no crc32: there is none for the whole volume) and each stage's largest time.
// Errors: the first range that fails for good (its status); INVALID_ARGUMENT for no client or
// an options range; INTERNAL when a server fits another grid than this client (a server of
// another version) or answers with another range.
StatusOr<RemoteResult> VoxelizeSplit(const std::vector<const VoxelizerClient*>& clients,
                                     std::string_view draco_bytes,
                                     const voxelizer::v1::VoxelizeOptions& options,
                                     const SlabReceiver& receiver, const SplitSettings& settings,
                                     SplitReport* report = nullptr);

}  // namespace voxel::client
