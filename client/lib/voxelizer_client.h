// A blocking client for the Voxelizer service: uploads a Draco mesh, and returns the decoded
// volume only after checking it against the server's summary (solid count and crc32), or hands
// the volume on slab by slab as it arrives, without holding it.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <grpcpp/channel.h>
#include <grpcpp/security/credentials.h>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/rle.h"
#include "common/status.h"
#include "voxelizer/v1/voxelizer.grpc.pb.h"

namespace voxel::client {

struct RemoteResult {
  BitVolume volume;  // empty from VoxelizeStreamed
  Grid grid;  // from the header: dims, origin, voxel size
  voxelizer::v1::VolumeHeader header;
  voxelizer::v1::VolumeSummary summary;
  // Milliseconds from the call's start to the first VoxelRuns: how soon a streamed reply began.
  double first_runs_ms = -1.0;
};

// Called on the calling thread as the call moves on: ("upload", fraction of the bytes sent),
// ("queue+voxelize", -1) once the upload is done, each Progress message the server sends as
// (its stage, its fraction), then ("download", fraction of the x slabs received).
using ProgressFn = std::function<void(std::string_view stage, double fraction)>;

// The largest reply message a client channel takes (one slab is never split).
constexpr int kMaxReplyMessageBytes = 256 << 20;

// A channel for `target` (gRPC target syntax) set up for this service: round-robin over every
// address a name resolves to (dns:///name:port spreads jobs over replicas), and reconnect
// attempts at most ~1 s apart, so a restarted server is found again soon, and reply messages
// up to kMaxReplyMessageBytes. `own_connection`:
// its own TCP connections, not shared with other channels to the same target (load tests).
// `credentials`: null for plaintext; `tls_server_name` overrides the name TLS verifies.
std::shared_ptr<grpc::Channel> MakeVoxelizerChannel(
    const std::string& target, bool own_connection = false,
    std::shared_ptr<grpc::ChannelCredentials> credentials = nullptr,
    const std::string& tls_server_name = "");

// Where VoxelizeStreamed hands the reply: `start` once, with the header's grid and the header,
// then `slab` for x = x_begin, ..., x_end - 1 of the header (0 to nx - 1 unless the options
// asked for a range; dims (1, ny, nz), valid during the call). The summary's
// crc32 and solid count are checked only after the last slab, so whatever the slabs were
// written to is final only when the call returns OK. An error from either cancels the call and
// is what the call returns.
struct SlabReceiver {
  std::function<Status(const Grid& grid, const voxelizer::v1::VolumeHeader& header)> start;
  SlabFn slab;
};

// What a failed call said beyond its status: the pause the server asked for before a retry
// (gRPC's grpc-retry-pushback-ms trailer), which it sends only when retrying can succeed.
struct CallDetails {
  std::optional<std::chrono::milliseconds> retry_pushback;
};

// What this client agrees to allocate for a reply, whatever the server says: a guard against a
// buggy or hostile server, not the service's limits (GetServerInfo has those).
struct ClientLimits {
  uint32_t max_dim = 16384;                // voxels along any axis
  uint64_t max_voxels = uint64_t(1) << 34;  // 2 GiB of bits
};

class VoxelizerClient {
 public:
  // The channel is shared; calls on one client may run from several threads at once.
  // `bearer_token`, when not empty, is sent on every call as "authorization: Bearer <token>".
  explicit VoxelizerClient(std::shared_ptr<grpc::Channel> channel, ClientLimits limits = {},
                           std::string bearer_token = "");

  // One Voxelize call: the options, then `draco_bytes` in messages of at most `chunk_bytes`
  // (> 0), then reads the whole reply. `deadline` counts from the call; zero means none.
  // Errors: the server's status mapped by rpc::FromGrpcStatus (code and message as sent), but
  // a CANCELLED without a reason that this client did not cause is UNAVAILABLE (gRPC cancels
  // streams that reach a server as it shuts down: retryable);
  // DEADLINE_EXCEEDED when the deadline passes; RESOURCE_EXHAUSTED when the header's grid is
  // over `limits`; INTERNAL for a reply that breaks the protocol (runs before the header, slab
  // ranges out of order, overlapping or missing, bad runs, no summary) or that fails its check
  // ("checksum mismatch", "solid voxel count mismatch").
  StatusOr<RemoteResult> Voxelize(std::string_view draco_bytes,
                                  const voxelizer::v1::VoxelizeOptions& options,
                                  std::chrono::milliseconds deadline = std::chrono::milliseconds(0),
                                  size_t chunk_bytes = size_t(1) << 20,
                                  const ProgressFn& progress = nullptr,
                                  CallDetails* details = nullptr) const;
  // The same call, its volume handed to `receiver` as it arrives instead of held: the client's
  // memory is one message and one slab, whatever the grid (so `limits.max_voxels` does not
  // apply; max_dim does). The result has no volume. Errors as Voxelize's, and the receiver's.
  StatusOr<RemoteResult> VoxelizeStreamed(
      std::string_view draco_bytes, const voxelizer::v1::VoxelizeOptions& options,
      const SlabReceiver& receiver,
      std::chrono::milliseconds deadline = std::chrono::milliseconds(0),
      size_t chunk_bytes = size_t(1) << 20, const ProgressFn& progress = nullptr,
      CallDetails* details = nullptr) const;
  StatusOr<RemoteResult> Voxelize(const std::vector<uint8_t>& draco_bytes,
                                  const voxelizer::v1::VoxelizeOptions& options,
                                  std::chrono::milliseconds deadline = std::chrono::milliseconds(0),
                                  size_t chunk_bytes = size_t(1) << 20,
                                  const ProgressFn& progress = nullptr,
                                  CallDetails* details = nullptr) const {
    return Voxelize(std::string_view(reinterpret_cast<const char*>(draco_bytes.data()),
                                     draco_bytes.size()),
                    options, deadline, chunk_bytes, progress, details);
  }

  // The pause before retrying an UNAVAILABLE call. Connected (the server itself refused, e.g.
  // draining): sleeps it. Not connected: spends it reconnecting and ends early once connected,
  // because a call made while the channel waits between reconnect attempts fails at once even
  // when the server is back.
  void PauseBeforeRetry(std::chrono::milliseconds pause) const;

  // Errors: the server's status, mapped; DEADLINE_EXCEEDED (zero deadline means none).
  StatusOr<voxelizer::v1::ServerInfo> GetServerInfo(
      std::chrono::milliseconds deadline = std::chrono::milliseconds(0)) const;

 private:
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<voxelizer::v1::Voxelizer::Stub> stub_;
  ClientLimits limits_;
  std::string authorization_;  // the metadata value; empty: none
  void Prepare(grpc::ClientContext* context, std::chrono::milliseconds deadline) const;
  StatusOr<RemoteResult> Call(std::string_view draco_bytes,
                              const voxelizer::v1::VoxelizeOptions& options,
                              const SlabReceiver& receiver, bool holds_volume,
                              std::chrono::milliseconds deadline, size_t chunk_bytes,
                              const ProgressFn& progress, CallDetails* details) const;
};

}  // namespace voxel::client
