#include "client/lib/voxelizer_client.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <thread>
#include <utility>

#include <grpcpp/client_context.h>
#include <grpcpp/create_channel.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/channel_arguments.h>

#include "rpc/grpc_status.h"
#include "common/rle.h"

namespace voxel::client {
namespace {

namespace v1 = voxelizer::v1;

void SetDeadline(grpc::ClientContext* context, std::chrono::milliseconds deadline) {
  if (deadline.count() > 0) context->set_deadline(std::chrono::system_clock::now() + deadline);
}

std::string Dims(uint32_t nx, uint32_t ny, uint32_t nz) {
  return std::to_string(nx) + "x" + std::to_string(ny) + "x" + std::to_string(nz);
}

std::string Slabs(uint32_t x_begin, uint32_t x_end) {
  return "slabs [" + std::to_string(x_begin) + ", " + std::to_string(x_end) + ")";
}

// Holds a reply to the stream's grammar: one header, then runs in increasing x covering every
// slab once (progress anywhere before the summary), then one summary; hands the slabs to the
// receiver as they decode and checks them against the summary. A reply that breaks the grammar
// is the server's bug, hence INTERNAL; the receiver's own errors pass through as they are.
class ReplyReader {
 public:
  // `holds_volume`: the receiver allocates the grid, so max_voxels applies; a streamed reply
  // costs one slab whatever the grid.
  ReplyReader(const ClientLimits& limits, const SlabReceiver& receiver, bool holds_volume)
      : limits_(limits), receiver_(receiver), holds_volume_(holds_volume) {}

  Status Add(v1::VoxelizeResponse& response) {
    if (have_summary_) return Internal("reply: a message after the summary");
    switch (response.part_case()) {
      case v1::VoxelizeResponse::kHeader: return AddHeader(std::move(*response.mutable_header()));
      case v1::VoxelizeResponse::kRuns: return AddRuns(response.runs());
      case v1::VoxelizeResponse::kSummary:
        return AddSummary(std::move(*response.mutable_summary()));
      case v1::VoxelizeResponse::kProgress:
      case v1::VoxelizeResponse::PART_NOT_SET:  // a part newer than this client: skipped
        return Status::Ok();
    }
    return Status::Ok();
  }

  uint32_t nx() const { return result_.grid.dims.x; }  // 0 before the header
  // The reply's slabs, [x_begin, x_end): valid once nx() > 0.
  uint32_t x_begin() const { return result_.header.x_begin(); }
  uint32_t x_end() const { return result_.header.x_end(); }

  void set_first_runs_ms(double ms) { result_.first_runs_ms = ms; }

  StatusOr<RemoteResult> Finish() && {
    if (!have_header_) return Internal("reply: the stream ended without a header");
    if (!have_summary_) return Internal("reply: the stream ended without a summary");
    const uint64_t solid = checksum_.solid_voxels();
    if (solid != result_.summary.solid_voxels()) {
      return Internal("solid voxel count mismatch: the summary says " +
                      std::to_string(result_.summary.solid_voxels()) + ", the runs hold " +
                      std::to_string(solid));
    }
    const uint32_t crc = checksum_.Finish();
    if (crc != result_.summary.crc32()) {
      return Internal("checksum mismatch: the summary says crc32 " +
                      std::to_string(result_.summary.crc32()) + ", the decoded volume has " +
                      std::to_string(crc));
    }
    return std::move(result_);
  }

 private:
  Status AddHeader(v1::VolumeHeader&& header) {
    if (have_header_) return Internal("reply: a second header");
    const uint32_t nx = header.nx(), ny = header.ny(), nz = header.nz();
    if (nx == 0 || ny == 0 || nz == 0) return Internal("header: empty grid " + Dims(nx, ny, nz));
    if (nx > limits_.max_dim || ny > limits_.max_dim || nz > limits_.max_dim) {
      return ResourceExhausted("header: grid " + Dims(nx, ny, nz) +
                               " has an axis over this client's max_dim " +
                               std::to_string(limits_.max_dim));
    }
    // nx * ny fits in 64 bits; dividing keeps the product with nz from overflowing.
    if (holds_volume_ && uint64_t(nx) * ny > limits_.max_voxels / nz) {
      return ResourceExhausted("header: grid " + Dims(nx, ny, nz) +
                               " has more voxels than this client's max_voxels " +
                               std::to_string(limits_.max_voxels));
    }
    const glm::dvec3 origin(header.origin().x(), header.origin().y(), header.origin().z());
    if (!(std::isfinite(header.voxel_size()) && header.voxel_size() > 0) ||
        !std::isfinite(origin.x) || !std::isfinite(origin.y) || !std::isfinite(origin.z)) {
      return Internal("header: voxel_size or origin is not a finite grid");
    }
    // A server older than ranges sends no x_end: the whole grid.
    const uint32_t x_begin = header.x_begin(), x_end = header.x_end() == 0 ? nx : header.x_end();
    if (x_begin >= x_end || x_end > nx)
      return Internal("header: " + Slabs(x_begin, x_end) + " is not a range of a grid " +
                      Dims(nx, ny, nz));
    header.set_x_end(x_end);
    next_x_ = x_begin;
    result_.grid.dims = glm::uvec3(nx, ny, nz);
    result_.grid.origin = origin;
    result_.grid.voxel_size = header.voxel_size();
    result_.header = std::move(header);
    have_header_ = true;
    return receiver_.start ? receiver_.start(result_.grid, result_.header) : Status::Ok();
  }

  Status AddRuns(const v1::VoxelRuns& runs) {
    if (!have_header_) return Internal("reply: runs before the header");
    const uint32_t x_begin = runs.x_begin(), x_end = runs.x_end();
    if (x_begin < next_x_) {
      return Internal("reply: " + Slabs(x_begin, x_end) + " overlap slabs already received (up to " +
                      std::to_string(next_x_) + ")");
    }
    if (x_begin > next_x_) {
      return Internal("reply: " + Slabs(x_begin, x_end) + " leave out " +
                      Slabs(next_x_, x_begin));
    }
    Status receiver_status;
    const Status decoded = DecodeRunsBySlab(
        runs.runs().data(), size_t(runs.runs_size()), x_begin, x_end, result_.grid.dims,
        [&](uint32_t x, const BitVolume& slab) {
          checksum_.Add(slab);
          receiver_status = receiver_.slab(x, slab);
          return receiver_status;
        });
    if (!receiver_status.ok()) return receiver_status;
    if (!decoded.ok()) return Internal("reply: " + decoded.message());
    next_x_ = x_end;
    return Status::Ok();
  }

  Status AddSummary(v1::VolumeSummary&& summary) {
    if (!have_header_) return Internal("reply: a summary before the header");
    if (next_x_ != result_.header.x_end()) {
      return Internal("reply: the summary came after " + Slabs(result_.header.x_begin(), next_x_) +
                      " of " + Slabs(result_.header.x_begin(), result_.header.x_end()));
    }
    result_.summary = std::move(summary);
    have_summary_ = true;
    return Status::Ok();
  }

  ClientLimits limits_;
  const SlabReceiver& receiver_;
  const bool holds_volume_;
  bool have_header_ = false;
  bool have_summary_ = false;
  uint32_t next_x_ = 0;  // the x_begin the next runs message must have
  VolumeChecksum checksum_;
  RemoteResult result_;
};

CallDetails DetailsOf(const grpc::ClientContext& context) {
  CallDetails details;
  const auto& trailers = context.GetServerTrailingMetadata();
  if (auto it = trailers.find("grpc-retry-pushback-ms"); it != trailers.end()) {
    const std::string value(it->second.data(), it->second.size());
    char* end = nullptr;
    const long long ms = std::strtoll(value.c_str(), &end, 10);
    // Per gRFC A6 a negative or malformed value means "do not retry".
    if (end != value.c_str() && *end == '\0' && ms >= 0)
      details.retry_pushback = std::chrono::milliseconds(std::min<long long>(ms, 60'000));
  }
  return details;
}

}  // namespace

std::shared_ptr<grpc::Channel> MakeVoxelizerChannel(
    const std::string& target, bool own_connection,
    std::shared_ptr<grpc::ChannelCredentials> credentials, const std::string& tls_server_name) {
  grpc::ChannelArguments args;
  if (!tls_server_name.empty()) args.SetSslTargetNameOverride(tls_server_name);
  if (own_connection) args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  args.SetLoadBalancingPolicyName("round_robin");
  // The server never splits a slab, and one 4096^2 slab of many runs exceeds gRPC's default
  // 4 MiB receive limit: a reply message of up to 256 MiB is taken.
  args.SetMaxReceiveMessageSize(kMaxReplyMessageBytes);
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 200);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 200);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  return grpc::CreateCustomChannel(
      target, credentials ? std::move(credentials) : grpc::InsecureChannelCredentials(), args);
}

VoxelizerClient::VoxelizerClient(std::shared_ptr<grpc::Channel> channel, ClientLimits limits,
                                 std::string bearer_token)
    : channel_(std::move(channel)), stub_(v1::Voxelizer::NewStub(channel_)), limits_(limits),
      authorization_(bearer_token.empty() ? std::string() : "Bearer " + bearer_token) {}

// Metadata rather than gRPC call credentials: those are refused on plaintext channels, and a
// token over plaintext is legitimate behind a TLS-terminating proxy or on a loopback test.
void VoxelizerClient::Prepare(grpc::ClientContext* context, std::chrono::milliseconds deadline) const {
  SetDeadline(context, deadline);
  if (!authorization_.empty()) context->AddMetadata("authorization", authorization_);
}

void VoxelizerClient::PauseBeforeRetry(std::chrono::milliseconds pause) const {
  if (channel_->GetState(/*try_to_connect=*/false) == GRPC_CHANNEL_READY) {
    std::this_thread::sleep_for(pause);
    return;
  }
  channel_->WaitForConnected(std::chrono::system_clock::now() + pause);
}

StatusOr<RemoteResult> VoxelizerClient::Voxelize(std::string_view draco_bytes,
                                                 const v1::VoxelizeOptions& options,
                                                 std::chrono::milliseconds deadline,
                                                 size_t chunk_bytes,
                                                 const ProgressFn& progress,
                                                 CallDetails* details) const {
  BitVolume volume;
  SlabReceiver into_volume;
  into_volume.start = [&](const Grid& grid, const v1::VolumeHeader&) {
    volume = BitVolume(grid.dims);
    return Status::Ok();
  };
  into_volume.slab = [&](uint32_t x, const BitVolume& slab) {
    std::copy(slab.data(), slab.data() + slab.word_count(), volume.Row(x, 0));
    return Status::Ok();
  };
  ASSIGN_OR_RETURN(RemoteResult result, Call(draco_bytes, options, into_volume, /*holds_volume=*/true,
                                             deadline, chunk_bytes, progress, details));
  result.volume = std::move(volume);
  return result;
}

StatusOr<RemoteResult> VoxelizerClient::VoxelizeStreamed(std::string_view draco_bytes,
                                                         const v1::VoxelizeOptions& options,
                                                         const SlabReceiver& receiver,
                                                         std::chrono::milliseconds deadline,
                                                         size_t chunk_bytes,
                                                         const ProgressFn& progress,
                                                         CallDetails* details) const {
  return Call(draco_bytes, options, receiver, /*holds_volume=*/false, deadline, chunk_bytes,
              progress, details);
}

StatusOr<RemoteResult> VoxelizerClient::Call(std::string_view draco_bytes,
                                             const v1::VoxelizeOptions& options,
                                             const SlabReceiver& receiver, bool holds_volume,
                                             std::chrono::milliseconds deadline,
                                             size_t chunk_bytes, const ProgressFn& progress,
                                             CallDetails* details) const {
  if (chunk_bytes == 0) return InvalidArgument("chunk_bytes must be > 0");
  grpc::ClientContext context;
  Prepare(&context, deadline);
  const auto call_start = std::chrono::steady_clock::now();
  auto stream = stub_->Voxelize(&context);

  // Upload everything before reading: the server reads the whole upload before it answers, so
  // one thread is enough. A failed write means the call is over (the server answered early, or
  // the deadline passed); Finish then says why.
  v1::VoxelizeRequest request;
  *request.mutable_options() = options;
  auto report = [&](std::string_view stage, double fraction) {
    if (progress) progress(stage, fraction);
  };
  bool writing = stream->Write(request);
  for (size_t offset = 0; writing && offset < draco_bytes.size(); offset += chunk_bytes) {
    const std::string_view chunk = draco_bytes.substr(offset, chunk_bytes);
    request.mutable_mesh_chunk()->assign(chunk.data(), chunk.size());
    writing = stream->Write(request);
    report("upload", double(offset + chunk.size()) / double(draco_bytes.size()));
  }
  if (writing) stream->WritesDone();
  report("queue+voxelize", -1.0);

  ReplyReader reader(limits_, receiver, holds_volume);
  Status broken;  // the first protocol error, which wins over the status of the cancelled call
  v1::VoxelizeResponse response;
  while (stream->Read(&response)) {
    broken = reader.Add(response);
    if (!broken.ok()) {
      context.TryCancel();
      while (stream->Read(&response)) {
      }
      break;
    }
    if (response.has_progress()) report(response.progress().stage(), response.progress().fraction());
    if (response.has_runs() && response.runs().x_begin() == reader.x_begin()) {
      reader.set_first_runs_ms(std::chrono::duration<double, std::milli>(
                                   std::chrono::steady_clock::now() - call_start).count());
    }
    if (response.has_runs() && reader.nx() > 0)
      report("download", double(response.runs().x_end() - reader.x_begin()) /
                             double(reader.x_end() - reader.x_begin()));
  }
  const grpc::Status status = stream->Finish();
  if (details != nullptr) *details = DetailsOf(context);
  if (!broken.ok()) return broken;
  // Our service gives every CANCELLED a reason. A bare one that this client did not ask for is
  // gRPC's own, for a stream that reached a server as it shut down (grpc::Server::Shutdown
  // cancels them): the job never ran, and another replica, or this one restarted, can take it.
  if (status.error_code() == grpc::StatusCode::CANCELLED &&
      (status.error_message().empty() || status.error_message() == "CANCELLED"))
    return Unavailable("the server cancelled the call without a reason (it was shutting down); retry");
  if (!status.ok()) return rpc::FromGrpcStatus(status);
  return std::move(reader).Finish();
}

StatusOr<v1::ServerInfo> VoxelizerClient::GetServerInfo(std::chrono::milliseconds deadline) const {
  grpc::ClientContext context;
  Prepare(&context, deadline);
  v1::ServerInfo info;
  const grpc::Status status = stub_->GetServerInfo(&context, v1::GetServerInfoRequest(), &info);
  if (!status.ok()) return rpc::FromGrpcStatus(status);
  return info;
}

}  // namespace voxel::client
