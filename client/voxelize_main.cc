// The `voxelize` command: load a mesh, voxelize it locally on the GPU (or CPU), write binvox.
// Flags are parsed here, once, into Config; everything below main() takes only Config.

#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <fstream>
#include <iterator>

#include <grpcpp/grpcpp.h>

#include "client/binvox_writer.h"
#include "client/mesh_loading.h"
#include "client/voxelizer_client.h"
#include "common/draco_encoding.h"
#include "common/grid.h"
#include "common/mesh.h"
#include "common/status.h"
#include "gpu/backend_factory.h"
#include "gpu/option_names.h"
#include "gpu/slice_backend.h"
#include "gpu/voxelizer.h"

namespace voxel::client {
namespace {

constexpr int kExitError = 1;
constexpr int kExitUsage = 2;

constexpr char kUsage[] =
    R"(usage: voxelize IN -o OUT.binvox (-r N | --voxel-size S) (--server TARGET | --local) [options]

Voxelizes the triangle mesh IN (.obj or .drc) into a solid binvox volume.

  --server TARGET     send the job to a voxelizer-server: gRPC target syntax, e.g.
                      localhost:50051 or dns:///voxelizer:50051 (meshes are uploaded as
                      Draco with exact float positions; .drc files as they are)
  --local             run the engine in this process instead (the default without --server;
                      "--local IN" also works)
  -o, --output OUT    output file; must end in .binvox (the grid is made cubic)
  -r, --resolution N  voxels along the longest side of the mesh's box (1..4096)
  --voxel-size S      edge of one voxel in mesh units, instead of -r
  --padding P         empty voxels added on every side (default 0)
  --method M          grouped (default): per-part parity, the paper's method;
                      traditional: the whole mesh as one group;
                      x | y | z: parity along that one axis only, no vote
  --mode M            solid (default) | surface (voxels touched by a triangle) |
                      solid+surface (their union)
  --vote V            leak-aware (default): a part whose column crosses its surface an
                      odd number of times abstains there; plain: every part always votes
  --grouping G        with --method grouped: adaptive (default) joins open pieces whose
                      seams coincide; components uses connected components only
  --no-batching       one pass per part instead of sharing passes (for comparison)
  --backend B         auto (default): GL on a hardware EGL device, else the CPU backend
                      (faster than software GL); gl: GL on any EGL device or fail; cpu
  --egl-device D      auto (default: hardware such as NVIDIA first, then Mesa's software
                      device), hardware, software, or an index of eglQueryDevicesEXT
  --stats             print one JSON object with counts and timings on stdout
  -h, --help          show this help

Exit status: 0 on success, 1 on an error, 2 on a usage error.
)";

struct Config {
  std::string input;
  std::string output;
  uint32_t resolution = 0;
  double voxel_size = 0.0;
  uint32_t padding = 0;
  gpu::VoxelizeOptions options;
  gpu::BackendKind backend = gpu::BackendKind::kAuto;
  std::string egl_device = "auto";
  std::string server;  // gRPC target; empty: run locally
  bool stats = false;
  bool help = false;
};

// A usage error: the message for stderr.
struct UsageError {
  std::string message;
};

bool EndsWith(std::string_view s, std::string_view suffix) {
  if (s.size() < suffix.size()) return false;
  for (size_t i = 0; i < suffix.size(); ++i) {
    char c = s[s.size() - suffix.size() + i];
    if (c >= 'A' && c <= 'Z') c = char(c - 'A' + 'a');
    if (c != suffix[i]) return false;
  }
  return true;
}

std::optional<uint32_t> ParseUint(const std::string& text) {
  if (text.empty() || text[0] < '0' || text[0] > '9') return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(text.c_str(), &end, 10);
  if (errno != 0 || *end != '\0' || v > std::numeric_limits<uint32_t>::max()) return std::nullopt;
  return uint32_t(v);
}

std::optional<double> ParseDouble(const std::string& text) {
  if (text.empty()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (errno != 0 || *end != '\0') return std::nullopt;
  return v;
}

// Returns the config, or the usage error.
std::optional<UsageError> ParseFlags(int argc, char** argv, Config* config) {
  bool have_resolution = false;
  for (int i = 1; i < argc; ++i) {
    std::string flag = argv[i];
    std::optional<std::string> inline_value;
    if (flag.rfind("--", 0) == 0) {
      if (const size_t eq = flag.find('='); eq != std::string::npos) {
        inline_value = flag.substr(eq + 1);
        flag.resize(eq);
      }
    }
    auto value = [&]() -> std::optional<std::string> {
      if (inline_value) return inline_value;
      if (i + 1 < argc) return std::string(argv[++i]);
      return std::nullopt;
    };
    auto takes_no_value = [&]() { return !inline_value.has_value(); };
    const auto bad = [&](const std::string& what) { return UsageError{flag + ": " + what}; };

    if (flag == "-h" || flag == "--help") {
      config->help = true;
      return std::nullopt;
    } else if (flag == "--local") {
      if (!takes_no_value()) return bad("takes no value");
      config->server.clear();
    } else if (flag == "--server") {
      auto v = value();
      if (!v || v->empty()) return bad("needs a gRPC target such as localhost:50051");
      config->server = *v;
    } else if (flag == "-o" || flag == "--output") {
      auto v = value();
      if (!v) return bad("needs an output file");
      config->output = *v;
    } else if (flag == "-r" || flag == "--resolution") {
      auto v = value();
      std::optional<uint32_t> n = v ? ParseUint(*v) : std::nullopt;
      if (!n || *n == 0) return bad("needs a positive integer");
      config->resolution = *n;
      have_resolution = true;
    } else if (flag == "--voxel-size") {
      auto v = value();
      std::optional<double> s = v ? ParseDouble(*v) : std::nullopt;
      if (!s || !(*s > 0.0) || !std::isfinite(*s)) return bad("needs a positive number");
      config->voxel_size = *s;
    } else if (flag == "--padding") {
      auto v = value();
      std::optional<uint32_t> n = v ? ParseUint(*v) : std::nullopt;
      if (!n) return bad("needs a non-negative integer");
      config->padding = *n;
    } else if (flag == "--method") {
      auto v = value();
      auto m = v ? gpu::ParseMethod(*v) : std::nullopt;
      if (!m) return bad("must be grouped, traditional, x, y or z");
      config->options.method = *m;
    } else if (flag == "--mode") {
      auto v = value();
      auto m = v ? gpu::ParseMode(*v) : std::nullopt;
      if (!m) return bad("must be solid, surface or solid+surface");
      config->options.mode = *m;
    } else if (flag == "--vote") {
      auto v = value();
      auto m = v ? gpu::ParseVote(*v) : std::nullopt;
      if (!m) return bad("must be leak-aware or plain");
      config->options.vote = *m;
    } else if (flag == "--grouping") {
      auto v = value();
      auto m = v ? gpu::ParseGrouping(*v) : std::nullopt;
      if (!m) return bad("must be adaptive or components");
      config->options.grouping = *m;
    } else if (flag == "--no-batching") {
      if (!takes_no_value()) return bad("takes no value");
      config->options.batching = false;
    } else if (flag == "--backend") {
      auto v = value();
      if (!v) return bad("must be auto, gl or cpu");
      StatusOr<gpu::BackendKind> kind = gpu::ParseBackendKind(*v);
      if (!kind.ok()) return bad("must be auto, gl or cpu");
      config->backend = kind.value();
    } else if (flag == "--egl-device") {
      auto v = value();
      if (!v || v->empty()) return bad("must be auto, hardware, software or a device index");
      config->egl_device = *v;
    } else if (flag == "--stats") {
      if (!takes_no_value()) return bad("takes no value");
      config->stats = true;
    } else if (flag.size() > 1 && flag[0] == '-') {
      return UsageError{"unknown argument '" + std::string(argv[i]) + "'"};
    } else {
      if (!config->input.empty()) return UsageError{"one input mesh only (got a second: '" + flag + "')"};
      config->input = flag;
    }
  }

  if (config->input.empty()) return UsageError{"an input mesh file is required"};
  if (config->output.empty()) return UsageError{"-o OUT.binvox is required"};
  if (!EndsWith(config->output, ".binvox"))
    return UsageError{"-o: the output must be a .binvox file"};
  if (have_resolution == (config->voxel_size > 0.0))
    return UsageError{"give exactly one of -r N and --voxel-size S"};
  return std::nullopt;
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (uint8_t(c) < 0x20) {
      char escaped[8];
      std::snprintf(escaped, sizeof escaped, "\\u%04x", unsigned(uint8_t(c)));
      out += escaped;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// passes_total >= 0 (a remote job, whose header gives only the total): "passes" is [total].
void PrintStats(const gpu::VoxelizeStats& s, const Grid& grid,
                const std::vector<std::pair<std::string, double>>& client_ms,
                int64_t passes_total = -1) {
  std::string json = "{";
  json += "\"triangles\":" + std::to_string(s.triangles_in);
  json += ",\"dropped\":" + std::to_string(s.triangles_dropped);
  if (passes_total < 0) json += ",\"components\":" + std::to_string(s.components);
  json += ",\"groups\":" + std::to_string(s.groups);
  if (passes_total < 0) json += ",\"open_groups\":" + std::to_string(s.open_groups);
  json += passes_total >= 0 ? ",\"passes\":[" + std::to_string(passes_total) + "]"
                            : ",\"passes\":[" + std::to_string(s.passes[0]) + "," +
                                  std::to_string(s.passes[1]) + "," + std::to_string(s.passes[2]) + "]";
  json += ",\"dims\":[" + std::to_string(grid.dims.x) + "," + std::to_string(grid.dims.y) + "," +
          std::to_string(grid.dims.z) + "]";
  json += ",\"solid_voxels\":" + std::to_string(s.solid_voxels);
  json += ",\"backend\":" + JsonString(s.backend);
  json += ",\"ms\":{";
  bool first = true;
  auto add_ms = [&](const std::string& stage, double ms) {
    char number[64];
    std::snprintf(number, sizeof number, "%.3f", ms);
    json += (first ? "" : ",") + JsonString(stage) + ":" + number;
    first = false;
  };
  for (const auto& [stage, ms] : client_ms) add_ms(stage, ms);
  for (const auto& [stage, ms] : s.stage_ms) add_ms(stage, ms);
  json += "}}";
  std::printf("%s\n", json.c_str());
}

double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

// Ctrl-C cancels the job between passes, so no half-written output is left behind.
gpu::CancelToken* g_cancel = nullptr;
extern "C" void OnInterrupt(int) {
  if (g_cancel != nullptr) g_cancel->Cancel();
  std::signal(SIGINT, SIG_DFL);
}

namespace v1 = ::voxelizer::v1;

v1::VoxelizeOptions ToWireOptions(const Config& config) {
  v1::VoxelizeOptions o;
  o.set_resolution(config.resolution);
  o.set_voxel_size(config.voxel_size);
  o.set_padding(config.padding);
  o.set_cubic(true);  // binvox, the only output for now, has one size for all axes
  o.set_disable_batching(!config.options.batching);
  switch (config.options.mode) {
    case gpu::Mode::kSolid: o.set_mode(v1::MODE_SOLID); break;
    case gpu::Mode::kSurface: o.set_mode(v1::MODE_SURFACE); break;
    case gpu::Mode::kSolidAndSurface: o.set_mode(v1::MODE_SOLID_AND_SURFACE); break;
  }
  switch (config.options.method) {
    case gpu::Method::kGrouped: o.set_method(v1::METHOD_GROUPED); break;
    case gpu::Method::kTraditional: o.set_method(v1::METHOD_TRADITIONAL); break;
    case gpu::Method::kAxisX: o.set_method(v1::METHOD_AXIS_X); break;
    case gpu::Method::kAxisY: o.set_method(v1::METHOD_AXIS_Y); break;
    case gpu::Method::kAxisZ: o.set_method(v1::METHOD_AXIS_Z); break;
  }
  o.set_vote(config.options.vote == gpu::Vote::kPlain ? v1::VOTE_PLAIN : v1::VOTE_LEAK_AWARE);
  o.set_grouping(config.options.grouping == gpu::Grouping::kComponents ? v1::GROUPING_COMPONENTS
                                                                       : v1::GROUPING_ADAPTIVE);
  o.set_label(config.input);
  return o;
}

// .drc files go as they are; anything else is loaded and encoded without quantization.
StatusOr<std::string> UploadBytes(const std::string& path) {
  if (EndsWith(path, ".drc") || EndsWith(path, ".DRC")) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return NotFound(path + ": cannot open");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  ASSIGN_OR_RETURN(const Mesh mesh, LoadMesh(path));
  return EncodeDracoMesh(mesh);
}

Status RunRemote(const Config& config) {
  auto start = std::chrono::steady_clock::now();
  ASSIGN_OR_RETURN(const std::string bytes, UploadBytes(config.input));
  const double load_ms = MsSince(start);
  VoxelizerClient client(grpc::CreateChannel(config.server, grpc::InsecureChannelCredentials()));
  ASSIGN_OR_RETURN(RemoteResult result, client.Voxelize(bytes, ToWireOptions(config)));
  start = std::chrono::steady_clock::now();
  RETURN_IF_ERROR(WriteBinvox(config.output, result.volume, result.grid));
  const double write_ms = MsSince(start);
  if (config.stats) {
    gpu::VoxelizeStats stats;
    stats.triangles_in = result.header.triangles();
    stats.triangles_dropped = result.header.dropped_triangles();
    stats.groups = result.header.groups();
    stats.solid_voxels = result.summary.solid_voxels();
    stats.backend = "server " + config.server + " (job " + result.header.job_id() + ")";
    for (const auto& [stage, ms] : result.summary.stage_ms()) stats.stage_ms[stage] = ms;
    PrintStats(stats, result.grid, {{"load", load_ms}, {"write", write_ms}},
               int64_t(result.header.passes()));
  }
  return Status::Ok();
}

Status Run(const Config& config) {
  if (!config.server.empty()) return RunRemote(config);
  auto start = std::chrono::steady_clock::now();
  ASSIGN_OR_RETURN(const Mesh mesh, LoadMesh(config.input));
  const double load_ms = MsSince(start);

  GridOptions grid_options;
  grid_options.resolution = config.resolution;
  grid_options.voxel_size = config.voxel_size;
  grid_options.padding = config.padding;
  grid_options.cubic = true;  // binvox, the only output for now, has one size for all axes
  ASSIGN_OR_RETURN(const Grid grid, FitGrid(TriangleBounds(mesh), grid_options));

  gpu::BackendOptions backend_options;
  backend_options.kind = config.backend;
  backend_options.egl_device = config.egl_device;
  ASSIGN_OR_RETURN(std::unique_ptr<gpu::SliceBackend> backend, gpu::CreateBackend(backend_options));
  const gpu::Voxelizer voxelizer(std::move(backend));

  gpu::CancelToken cancel;
  g_cancel = &cancel;
  std::signal(SIGINT, OnInterrupt);
  StatusOr<gpu::VoxelizeResult> result = voxelizer.Voxelize(mesh, grid, config.options, cancel);
  std::signal(SIGINT, SIG_DFL);
  g_cancel = nullptr;
  if (!result.ok()) return result.status();

  start = std::chrono::steady_clock::now();
  RETURN_IF_ERROR(WriteBinvox(config.output, result->volume, grid));
  const double write_ms = MsSince(start);

  if (config.stats) PrintStats(result->stats, grid, {{"load", load_ms}, {"write", write_ms}});
  return Status::Ok();
}

}  // namespace
}  // namespace voxel::client

int main(int argc, char** argv) {
  using namespace voxel::client;
  Config config;
  if (std::optional<UsageError> error = ParseFlags(argc, argv, &config)) {
    std::fprintf(stderr, "voxelize: %s\n(run voxelize --help for the options)\n",
                 error->message.c_str());
    return kExitUsage;
  }
  if (config.help) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  const voxel::Status status = Run(config);
  if (!status.ok()) {
    std::fprintf(stderr, "voxelize: %s\n", status.ToString().c_str());
    return kExitError;
  }
  return 0;
}
