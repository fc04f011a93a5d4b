// `voxelize-load`: a load generator for the Voxelize RPC in the spirit of ghz. Meshes are read
// and encoded once, before the clock starts; every reply is verified (solid count and crc32).

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "client/cli/flag_values.h"
#include "client/load/load_generator.h"
#include "client/load/load_report.h"
#include "io/mesh_loading.h"
#include "client/lib/upload_encoding.h"
#include "gpu/option_names.h"

namespace voxel::client {
namespace {

constexpr char kUsage[] =
    R"(usage: voxelize-load --target TARGET [options] MESH...

Sends Voxelize calls to a voxelizer-server and reports throughput, latency and status codes.
MESH: mesh files (any format voxelize reads; .drc sent as it is) or folders of them; each call
takes the next mesh, round robin.

  --target T[,T...]     gRPC target(s), e.g. localhost:50051 or dns:///voxelizer:50051
                        (repeatable); calls rotate over them
  -c, --concurrency N   workers, i.e. calls in flight at most (default 4)
  -n, --total N         calls to make (default 100 unless --duration is given)
  -z, --duration D      run for D instead: 10s, 5m, 250ms
  --rps R               open loop: start R calls per second (default 0: closed loop, each
                        worker starts its next call when its last one ends)
  --connections N       TCP connections per target (default 1)
  -r, --resolution R[,R...]
                        grid resolution, or a mix the calls rotate over (default 128)
  --deadline D          per call (default none)
  --method M, --mode M  as for voxelize (default grouped, solid)
  --format F            text (default), json or csv, on stdout
  --invalid-fraction F  this fraction of the calls sends a request the server must refuse
                        (truncated or random uploads, bad options), rotating over the kinds;
                        an error is then any status other than the expected one (default 0)
  --max-error-rate X    exit 1 when more than this fraction of calls failed (default 0)
  -h, --help            show this help
Security:
)" VOXEL_CHANNEL_SECURITY_USAGE;

struct LoadCli {
  LoadPlan plan;
  ChannelSecurity security;
  std::vector<std::string> inputs;
  std::string format = "text";
  double max_error_rate = 0.0;
  bool help = false;
};

std::optional<std::string> Parse(int argc, char** argv, LoadCli* cli) {
  LoadPlan& plan = cli->plan;
  bool have_total = false;
  for (int i = 1; i < argc; ++i) {
    std::string flag = argv[i];
    std::optional<std::string> value;
    if (const size_t eq = flag.find('='); flag.rfind("--", 0) == 0 && eq != std::string::npos) {
      value = flag.substr(eq + 1);
      flag.resize(eq);
    }
    if (flag == "-h" || flag == "--help") {
      cli->help = true;
      return std::nullopt;
    }
    if (flag.empty() || flag[0] != '-') {
      cli->inputs.push_back(flag);
      continue;
    }
    if (IsSecuritySwitch(flag)) {
      if (value) return flag + ": takes no value";
      cli->security.tls = true;
      continue;
    }
    if (!value) {
      if (i + 1 >= argc) return flag + ": needs a value";
      value = argv[++i];
    }
    const std::string& v = *value;
    const auto bad = [&](const std::string& need) { return std::optional<std::string>(flag + ": " + need); };
    if (flag == "--target") {
      for (const std::string& t : SplitCommas(v)) {
        if (t.empty()) return bad("needs gRPC targets");
        plan.targets.push_back(t);
      }
    } else if (flag == "-c" || flag == "--concurrency") {
      std::optional<uint64_t> n = ParseUnsigned(v, 4096);
      if (!n || *n == 0) return bad("needs an integer in 1..4096");
      plan.concurrency = unsigned(*n);
    } else if (flag == "-n" || flag == "--total") {
      std::optional<uint64_t> n = ParseUnsigned(v, uint64_t(1) << 40);
      if (!n || *n == 0) return bad("needs a positive integer");
      plan.total = *n;
      have_total = true;
    } else if (flag == "-z" || flag == "--duration") {
      std::optional<std::chrono::milliseconds> d = ParseDuration(v);
      if (!d) return bad("needs a duration such as 10s or 5m");
      plan.duration = *d;
    } else if (flag == "--rps") {
      std::optional<double> r = ParseFinite(v);
      if (!r || *r < 0) return bad("needs a non-negative number");
      plan.rps = *r;
    } else if (flag == "--connections") {
      std::optional<uint64_t> n = ParseUnsigned(v, 1024);
      if (!n || *n == 0) return bad("needs an integer in 1..1024");
      plan.connections = unsigned(*n);
    } else if (flag == "-r" || flag == "--resolution") {
      plan.resolutions.clear();
      for (const std::string& item : SplitCommas(v)) {
        std::optional<uint64_t> n = ParseUnsigned(item, 1u << 20);
        if (!n || *n == 0) return bad("needs positive integers, e.g. 128 or 64,128,256");
        plan.resolutions.push_back(uint32_t(*n));
      }
    } else if (flag == "--deadline") {
      std::optional<std::chrono::milliseconds> d = ParseDuration(v);
      if (!d) return bad("needs a duration such as 30s");
      plan.deadline = *d;
    } else if (flag == "--method") {
      std::optional<gpu::Method> m = gpu::ParseMethod(v);
      if (!m) return bad("must be grouped, traditional, x, y or z");
      plan.job.engine.method = *m;
    } else if (flag == "--mode") {
      std::optional<gpu::Mode> m = gpu::ParseMode(v);
      if (!m) return bad("must be solid, surface or solid+surface");
      plan.job.engine.mode = *m;
    } else if (flag == "--format") {
      if (v != "text" && v != "json" && v != "csv") return bad("must be text, json or csv");
      cli->format = v;
    } else if (flag == "--max-error-rate") {
      std::optional<double> x = ParseFinite(v);
      if (!x || *x < 0 || *x > 1) return bad("needs a fraction in 0..1");
      cli->max_error_rate = *x;
    } else if (flag == "--invalid-fraction") {
      std::optional<double> x = ParseFinite(v);
      if (!x || *x < 0 || *x > 1) return bad("needs a fraction in 0..1");
      plan.invalid_fraction = *x;
    } else if (IsSecurityFlag(flag)) {
      if (std::optional<std::string> need = ApplySecurityFlag(flag, v, &cli->security)) return bad(*need);
    } else {
      return "unknown argument '" + std::string(argv[i]) + "'";
    }
  }
  if (std::optional<std::string> error = CheckSecurity(cli->security)) return error;
  if (plan.targets.empty()) return "--target is required";
  if (cli->inputs.empty()) return "at least one mesh is required";
  if (have_total && plan.duration.count() > 0) return "give --total or --duration, not both";
  if (!have_total && plan.duration.count() == 0) plan.total = 100;
  return std::nullopt;
}

StatusOr<LoadTestMesh> ReadMesh(const std::string& path, uint32_t finest_resolution) {
  LoadTestMesh mesh;
  mesh.name = std::filesystem::path(path).filename().string();
  if (io::IsDracoPath(path)) {
    ASSIGN_OR_RETURN(mesh.draco, io::ReadFileBytes(path));
    return mesh;
  }
  ASSIGN_OR_RETURN(const Mesh loaded, io::LoadMesh(path));
  // The same rule as voxelize: an error under a tenth of the finest grid's voxel.
  const glm::dvec3 size = TriangleBounds(loaded).Size();
  UploadEncodingOptions encoding;
  encoding.max_error = std::max({size.x, size.y, size.z}) / double(finest_resolution) / 10.0;
  ASSIGN_OR_RETURN(UploadEncoding encoded, EncodeForUpload(loaded, encoding));
  mesh.draco = std::move(encoded.draco);
  return mesh;
}

StatusOr<std::vector<LoadTestMesh>> ReadMeshes(const std::vector<std::string>& inputs,
                                           uint32_t finest_resolution) {
  std::vector<std::string> paths;
  for (const std::string& input : inputs) {
    std::error_code ec;
    if (!std::filesystem::is_directory(input, ec)) {
      paths.push_back(input);
      continue;
    }
    std::vector<std::string> found;
    for (const auto& entry : std::filesystem::recursive_directory_iterator(input, ec))
      if (entry.is_regular_file() && io::IsMeshPath(entry.path().string())) found.push_back(entry.path().string());
    if (found.empty()) return InvalidArgument(input + ": no mesh files (" + std::string(io::MeshExtensionsList()) + ")");
    std::sort(found.begin(), found.end());
    paths.insert(paths.end(), found.begin(), found.end());
  }
  std::vector<LoadTestMesh> meshes;
  for (const std::string& path : paths) {
    StatusOr<LoadTestMesh> mesh = ReadMesh(path, finest_resolution);
    if (!mesh.ok()) return Status(mesh.status().code(), path + ": " + mesh.status().message());
    meshes.push_back(std::move(mesh).value());
  }
  return meshes;
}

}  // namespace
}  // namespace voxel::client

int main(int argc, char** argv) {
  using namespace voxel::client;
  LoadCli cli;
  if (std::optional<std::string> error = Parse(argc, argv, &cli)) {
    std::fprintf(stderr, "voxelize-load: %s\n(run voxelize-load --help for the options)\n", error->c_str());
    return 2;
  }
  if (cli.help) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  voxel::StatusOr<ClientCredentials> credentials = LoadCredentials(cli.security);
  if (!credentials.ok()) {
    std::fprintf(stderr, "voxelize-load: %s\n", credentials.status().message().c_str());
    return 2;
  }
  cli.plan.credentials = std::move(credentials).value();
  const uint32_t finest = *std::max_element(cli.plan.resolutions.begin(), cli.plan.resolutions.end());
  voxel::StatusOr<std::vector<LoadTestMesh>> meshes = ReadMeshes(cli.inputs, finest);
  if (!meshes.ok()) {
    std::fprintf(stderr, "voxelize-load: %s\n", meshes.status().ToString().c_str());
    return 2;
  }
  const LoadReport report = SummarizeLoad(RunLoad(cli.plan, meshes.value()));
  const std::string text = cli.format == "json"  ? FormatJson(report)
                           : cli.format == "csv" ? FormatCsv(report)
                                                 : FormatText(report);
  std::fputs(text.c_str(), stdout);
  if (report.error_rate > cli.max_error_rate) {
    std::fprintf(stderr, "voxelize-load: error rate %.4f is over --max-error-rate %.4f\n",
                 report.error_rate, cli.max_error_rate);
    return 1;
  }
  return 0;
}
