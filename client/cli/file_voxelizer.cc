#include "client/cli/file_voxelizer.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <random>
#include <thread>

#include "client/lib/split_job.h"
#include "client/lib/upload_encoding.h"
#include "common/grid.h"
#include "common/json_dump.h"
#include "gpu/backend_factory.h"
#include "gpu/option_names.h"
#include "io/mesh_loading.h"
#include "io/volume_formats.h"

namespace voxel::client {

struct FileVoxelizer::Voxelized {
  BitVolume volume;
  Grid grid;
  uint64_t triangles = 0;
  uint64_t dropped = 0;
  uint32_t groups = 0;
  int64_t components = -1;   // local runs only
  int64_t open_groups = -1;  // local runs only
  uint32_t passes = 0;
  uint64_t solid = 0;
  uint64_t winding_evaluations = 0;  // the winding vote's (0 for the others)
  uint64_t winding_voxels = 0;
  uint64_t readback_bytes = 0;  // device to host (GL)
  std::string where;   // backend, or server and job id
  std::string upload;  // remote: bytes and quantization
  std::vector<std::pair<std::string, double>> stage_ms;  // in the order they happened
  std::optional<BitVolume> surface;  // solid+surface mode, for formats that keep it apart (vdb)
  bool written = false;  // the outputs were written while voxelizing (streamed)
  double first_runs_ms = -1.0;  // remote: when the first slabs arrived, from the call's start
};

namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

std::string Dims(const Grid& g) {
  return std::to_string(g.dims.x) + "x" + std::to_string(g.dims.y) + "x" + std::to_string(g.dims.z);
}

std::string FormatMs(double ms) {
  char text[32];
  std::snprintf(text, sizeof text, "%.0f", ms);
  return text;
}

void MakeParentFolder(const std::string& path) {
  std::error_code ec;
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
}

// binvox, nrrd, npy and png are written a slab at a time as the engine (or the server) makes
// them, without the volume; the others need the whole volume (raw is x fastest, vox is models
// of 256^3, vdb and npz are built whole). One output that does not stream holds the volume.
bool StreamsEveryOutput(const PlannedFile& file) {
  for (const PlannedOutput& output : file.outputs)
    if (!io::FormatStreams(output.format)) return false;
  return !file.outputs.empty();
}

// What the files that carry metadata say; `groups` is known once the voxels are made (0 when a
// stream writer starts before that).
io::VolumeMetadata MetadataFor(const PlannedFile& file, const gpu::VoxelizeOptions& engine,
                               uint32_t groups) {
  return {file.input, gpu::ModeName(engine.mode), gpu::MethodName(engine.method),
          gpu::VoteName(engine.vote), groups};
}

constexpr uint64_t kStreamedMaxVoxels = uint64_t(1) << 36;  // 4096^3

// In solid+surface mode a .vdb also holds the surface voxels alone, which takes a second job
// in surface mode (the engine hands over only the union).
bool WantsSeparateSurface(const PlannedFile& file, const gpu::VoxelizeOptions& engine) {
  if (engine.mode != gpu::Mode::kSolidAndSurface) return false;
  for (const PlannedOutput& output : file.outputs)
    if (io::FormatTakesSurface(output.format)) return true;
  return false;
}

// The stream writers of one file's outputs, fed slab by slab; nothing is left on disk unless
// Finish succeeds.
class StreamedOutputs {
 public:
  Status Start(const PlannedFile& file, const Grid& grid, const io::VolumeMetadata& metadata) {
    writers_.clear();
    for (const PlannedOutput& output : file.outputs) {
      MakeParentFolder(output.path);
      ASSIGN_OR_RETURN(std::unique_ptr<io::VolumeStreamWriter> writer,
                       io::CreateStreamWriter(output.path, output.format, grid, metadata));
      writers_.push_back(std::move(writer));
    }
    return Status::Ok();
  }
  Status AddSlab(const BitVolume& slab) {
    const Clock::time_point t = Clock::now();
    for (const auto& writer : writers_) RETURN_IF_ERROR(writer->AddSlab(slab));
    write_ms_ += MsSince(t);
    return Status::Ok();
  }
  Status Finish() {
    const Clock::time_point t = Clock::now();
    for (const auto& writer : writers_) RETURN_IF_ERROR(writer->Finish());
    write_ms_ += MsSince(t);
    return Status::Ok();
  }
  double write_ms() const { return write_ms_; }

 private:
  std::vector<std::unique_ptr<io::VolumeStreamWriter>> writers_;
  double write_ms_ = 0.0;
};

}  // namespace

FileVoxelizer::FileVoxelizer(const CliOptions& options, const ClientCredentials& credentials,
                             unsigned workers)
    : options_(options), engines_(workers) {
  retry_.max_retries = options.retries;
  for (const std::string& target : options.server_targets)
    clients_.push_back(std::make_unique<VoxelizerClient>(MakeChannel(target, credentials),
                                                         ClientLimits{}, credentials.bearer_token));
}

StatusOr<const gpu::Voxelizer*> FileVoxelizer::EngineFor(unsigned worker) {
  std::lock_guard<std::mutex> lock(engines_mutex_);
  if (!engines_.at(worker)) {
    ASSIGN_OR_RETURN(std::unique_ptr<gpu::SliceBackend> backend,
                     gpu::CreateBackend(options_.backend));
    engines_[worker] = std::make_unique<gpu::Voxelizer>(std::move(backend));
  }
  return engines_[worker].get();
}

StatusOr<FileVoxelizer::Voxelized> FileVoxelizer::RunLocal(const PlannedFile& file,
                                                           unsigned worker, const StageFn& stage) {
  Voxelized out;
  stage("load", -1.0);
  Clock::time_point t = Clock::now();
  ASSIGN_OR_RETURN(const Mesh mesh, io::LoadMesh(file.input));
  out.stage_ms.emplace_back("load", MsSince(t));
  GridOptions grid_options = ToGridOptions(options_.job);
  // Streamed outputs hold one slab, not the volume: the grid is bounded by its axes alone (as
  // the server's default --max-voxels is), not by the whole-volume limit.
  if (StreamsEveryOutput(file)) grid_options.max_voxels = kStreamedMaxVoxels;
  ASSIGN_OR_RETURN(out.grid, FitGrid(TriangleBounds(mesh), grid_options));
  ASSIGN_OR_RETURN(const gpu::Voxelizer* engine, EngineFor(worker));
  stage("voxelize", -1.0);
  gpu::CancelToken never;
  gpu::VoxelizeStats s;
  StreamedOutputs streamed;
  if (StreamsEveryOutput(file)) {
    RETURN_IF_ERROR(streamed.Start(file, out.grid, MetadataFor(file, options_.job.engine, 0)));
    ASSIGN_OR_RETURN(s, engine->VoxelizeSlabs(mesh, out.grid, options_.job.engine, never,
                                              [&](uint32_t, const BitVolume& slab) {
                                                return streamed.AddSlab(slab);
                                              }));
    RETURN_IF_ERROR(streamed.Finish());
    out.written = true;
  } else {
    StatusOr<gpu::VoxelizeResult> result = engine->Voxelize(mesh, out.grid, options_.job.engine, never);
    if (!result.ok()) return result.status();
    s = result->stats;
    out.volume = std::move(result->volume);
    if (WantsSeparateSurface(file, options_.job.engine)) {
      gpu::VoxelizeOptions surface_options = options_.job.engine;
      surface_options.mode = gpu::Mode::kSurface;
      StatusOr<gpu::VoxelizeResult> surface = engine->Voxelize(mesh, out.grid, surface_options, never);
      if (!surface.ok()) return surface.status();
      out.surface = std::move(surface->volume);
    }
  }
  out.triangles = s.triangles_in;
  out.dropped = s.triangles_dropped;
  out.groups = s.groups;
  out.components = s.components;
  out.open_groups = s.open_groups;
  out.passes = s.passes[0] + s.passes[1] + s.passes[2];
  out.solid = s.solid_voxels;
  out.winding_evaluations = s.winding_evaluations;
  out.winding_voxels = s.winding_voxels;
  out.readback_bytes = s.readback_bytes;
  out.where = s.backend;
  // The engine's own "total" is the voxelize stage here; "total" is the whole file's.
  for (const auto& [name, ms] : s.stage_ms) out.stage_ms.emplace_back(name == "total" ? "voxelize" : name, ms);
  if (out.written) out.stage_ms.emplace_back("write", streamed.write_ms());  // within voxelize
  return out;
}

StatusOr<FileVoxelizer::Voxelized> FileVoxelizer::RunRemote(const PlannedFile& file,
                                                            const StageFn& stage, int* attempts) {
  Voxelized out;
  stage("load", -1.0);
  Clock::time_point t = Clock::now();
  std::string bytes;
  if (io::IsDracoPath(file.input)) {
    ASSIGN_OR_RETURN(bytes, io::ReadFileBytes(file.input));  // as it is: the user chose its encoding
    out.upload = std::to_string(bytes.size()) + " B .drc as given";
  } else {
    ASSIGN_OR_RETURN(const Mesh mesh, io::LoadMesh(file.input));
    UploadEncodingOptions encoding;
    encoding.position_bits = options_.position_bits;
    // The server fits the same grid; a tenth of its voxel bounds the quantization error. If the
    // grid does not fit here, the server will say why: send exact positions.
    StatusOr<Grid> grid = FitGrid(TriangleBounds(mesh), ToGridOptions(options_.job));
    if (grid.ok()) {
      encoding.max_error = grid->voxel_size / 10.0;
    } else {
      encoding.position_bits = 0;
    }
    ASSIGN_OR_RETURN(UploadEncoding encoded, EncodeForUpload(mesh, encoding));
    bytes = std::move(encoded.draco);
    out.upload = std::to_string(bytes.size()) + " B, " +
                 (encoded.position_bits == 0 ? std::string("exact positions")
                                             : std::to_string(encoded.position_bits) + "-bit positions");
  }
  out.stage_ms.emplace_back("load", MsSince(t));

  const voxelizer::v1::VoxelizeOptions wire = ToWireOptions(options_.job, file.input);
  // A good reply (its crc32 checked): what to report, and the surface job a .vdb may need.
  auto take = [&](RemoteResult r, const std::string& where, double write_ms) -> StatusOr<Voxelized> {
    out.stage_ms.emplace_back("remote", MsSince(t));
    out.grid = r.grid;
    out.volume = std::move(r.volume);
    if (out.written) out.stage_ms.emplace_back("write", write_ms);  // within remote
    out.triangles = r.header.triangles();
    out.dropped = r.header.dropped_triangles();
    out.groups = r.header.groups();
    out.passes = r.header.passes();
    out.solid = r.summary.solid_voxels();
    out.winding_evaluations = r.summary.winding_evaluations();
    out.winding_voxels = r.summary.winding_voxels();
    out.readback_bytes = r.summary.readback_bytes();
    out.where = where;
    out.first_runs_ms = r.first_runs_ms;
    for (const auto& [name, ms] : r.summary.stage_ms()) out.stage_ms.emplace_back("server." + name, ms);
    if (WantsSeparateSurface(file, options_.job.engine)) {
      voxelizer::v1::VoxelizeOptions surface_wire = wire;
      surface_wire.set_mode(voxelizer::v1::MODE_SURFACE);
      CallDetails surface_details;
      StatusOr<RemoteResult> surface = clients_[0]->Voxelize(bytes, surface_wire, options_.deadline,
                                                             size_t(1) << 20, stage, &surface_details);
      if (!surface.ok()) return surface.status();
      if (surface->grid.dims != out.grid.dims)
        return Internal("the surface job's grid differs from the solid job's");
      out.surface = std::move(surface->volume);
    }
    return std::move(out);
  };
  t = Clock::now();
  if (options_.split > 1) {
    // The ranges retry themselves (VoxelizeSplit), each on the next target.
    std::vector<const VoxelizerClient*> clients;
    for (const auto& c : clients_) clients.push_back(c.get());
    SplitSettings settings;
    settings.parts = options_.split;
    settings.retries = options_.retries;
    settings.deadline = options_.deadline;
    const bool streams = StreamsEveryOutput(file);
    StreamedOutputs streamed;
    BitVolume volume;
    SlabReceiver receiver;
    receiver.start = [&](const Grid& grid, const voxelizer::v1::VolumeHeader&) -> Status {
      if (streams) return streamed.Start(file, grid, MetadataFor(file, options_.job.engine, 0));
      if (grid.VoxelCount() > ClientLimits{}.max_voxels)
        return ResourceExhausted("grid " + std::to_string(grid.VoxelCount()) +
                                 " voxels: too many to hold for this output format");
      volume = BitVolume(grid.dims);
      return Status::Ok();
    };
    receiver.slab = [&](uint32_t x, const BitVolume& slab) {
      if (streams) return streamed.AddSlab(slab);
      volume.OrAt(slab, glm::uvec3(x, 0, 0));
      return Status::Ok();
    };
    stage("split", -1.0);
    SplitReport report;
    StatusOr<RemoteResult> result = VoxelizeSplit(clients, bytes, wire, receiver, settings, &report);
    *attempts = 1 + int(report.retries);
    if (!result.ok()) return result.status();
    if (streams) {
      RETURN_IF_ERROR(streamed.Finish());
      out.written = true;
    }
    result->volume = std::move(volume);
    return take(std::move(result).value(),
                "split into " + std::to_string(report.parts) + " ranges over " +
                    std::to_string(clients.size()) + " servers, " + std::to_string(report.retries) +
                    " retried",
                streamed.write_ms());
  }
  std::mt19937_64 rng(std::random_device{}());
  for (int retry = 0;; ++retry) {
    *attempts = retry + 1;
    CallDetails details;
    StatusOr<RemoteResult> result = Internal("not called");
    StreamedOutputs streamed;  // a new attempt starts its files again
    if (StreamsEveryOutput(file)) {
      SlabReceiver receiver;
      receiver.start = [&](const Grid& grid, const voxelizer::v1::VolumeHeader&) {
        return streamed.Start(file, grid, MetadataFor(file, options_.job.engine, 0));
      };
      receiver.slab = [&](uint32_t, const BitVolume& slab) { return streamed.AddSlab(slab); };
      result = clients_[0]->VoxelizeStreamed(bytes, wire, receiver, options_.deadline, size_t(1) << 20,
                                         stage, &details);
      // Checked against the summary by now: the files may become final.
      if (result.ok()) {
        const Status finished = streamed.Finish();
        if (!finished.ok()) return finished;
        out.written = true;
      }
    } else {
      result = clients_[0]->Voxelize(bytes, wire, options_.deadline, size_t(1) << 20, stage, &details);
    }
    if (result.ok()) {
      const std::string where = "server job " + result->header.job_id();
      return take(std::move(result).value(), where, streamed.write_ms());
    }
    // RESOURCE_EXHAUSTED is worth retrying only when the server says so (a full queue, not a
    // grid over its limits); UNAVAILABLE always (restarting, draining, unreachable).
    const Status& why = result.status();
    const bool retryable = why.code() == StatusCode::kUnavailable ||
                           (IsRetryable(why) && details.retry_pushback.has_value());
    if (!retryable || retry >= retry_.max_retries) return why;
    std::chrono::milliseconds pause = BackoffDelay(retry_, retry + 1, rng);
    if (details.retry_pushback && *details.retry_pushback > pause) pause = *details.retry_pushback;
    char text[64];
    std::snprintf(text, sizeof text, "retry %d in %.1f s", retry + 1, double(pause.count()) / 1000.0);
    stage(text, -1.0);
    if (why.code() == StatusCode::kUnavailable) {
      clients_[0]->PauseBeforeRetry(pause);
    } else {
      std::this_thread::sleep_for(pause);
    }
  }
}

FileResult FileVoxelizer::Run(const PlannedFile& file, unsigned worker, const StageFn& stage) {
  FileResult result;
  const Clock::time_point start = Clock::now();
  StatusOr<Voxelized> done = !clients_.empty() ? RunRemote(file, stage, &result.attempts)
                                     : RunLocal(file, worker, stage);
  if (result.attempts == 0) result.attempts = 1;
  if (!done.ok()) {
    result.status = done.status();
    result.summary = done.status().ToString();
    if (result.attempts > 1) result.summary += " (after " + std::to_string(result.attempts) + " attempts)";
    return result;
  }
  Voxelized& v = done.value();

  if (!v.written) {
    stage("write", -1.0);
    const Clock::time_point t = Clock::now();
    const io::VolumeMetadata metadata = MetadataFor(file, options_.job.engine, v.groups);
    for (const PlannedOutput& output : file.outputs) {
      MakeParentFolder(output.path);
      result.status = io::WriteVolume(output.path, output.format, v.volume, v.grid, metadata,
                                      v.surface ? &*v.surface : nullptr);
      if (!result.status.ok()) {
        result.summary = result.status.ToString();
        return result;
      }
    }
    v.stage_ms.emplace_back("write", MsSince(t));
  }
  const double total_ms = MsSince(start);

  std::string outputs;
  for (const PlannedOutput& output : file.outputs) outputs += (outputs.empty() ? "" : ", ") + output.path;
  result.summary = file.input + " -> " + outputs + ": " + Dims(v.grid) + ", " +
                   std::to_string(v.solid) + " solid, " + std::to_string(v.groups) + " groups, " +
                   std::to_string(v.passes) + " passes, " + FormatMs(total_ms) + " ms (";
  bool first = true;
  for (const auto& [name, ms] : v.stage_ms) {
    if (name.find('.') != std::string::npos && name != "server.total" && name != "server.queue") continue;
    result.summary += (first ? "" : ", ") + name + " " + FormatMs(ms);
    first = false;
  }
  result.summary += ")";
  if (result.attempts > 1) result.summary += ", " + std::to_string(result.attempts) + " attempts";

  if (options_.stats) {
    nlohmann::ordered_json j = {{"input", file.input},   {"triangles", v.triangles}, {"dropped", v.dropped},
                        {"groups", v.groups}};
    if (v.components >= 0) j["components"] = v.components;
    if (v.open_groups >= 0) j["open_groups"] = v.open_groups;
    j["passes"] = v.passes;
    j["dims"] = {v.grid.dims.x, v.grid.dims.y, v.grid.dims.z};
    j["solid_voxels"] = v.solid;
    j["winding_evaluations"] = v.winding_evaluations;
    j["winding_voxels"] = v.winding_voxels;
    j["readback_bytes"] = v.readback_bytes;
    j["backend"] = v.where;
    if (!v.upload.empty()) j["upload"] = v.upload;
    j["attempts"] = result.attempts;
    nlohmann::ordered_json& ms = j["ms"] = nlohmann::ordered_json::object();
    for (const auto& [stage, stage_ms] : v.stage_ms) ms[stage] = Thousandths(stage_ms);
    ms["total"] = Thousandths(total_ms);
    if (v.first_runs_ms >= 0) j["first_runs_ms"] = Thousandths(v.first_runs_ms);
    result.stats_json = DumpJson(j);
  }
  return result;
}

}  // namespace voxel::client
