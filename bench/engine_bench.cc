// engine_bench MESH -r N [options]: runs one voxelization job K times on one warm backend
// (context and framebuffers reused) and prints the cold first run, the median of each stage over
// the warm runs and the process's peak RSS. --help lists the options.
#include <sys/resource.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/grid.h"
#include "common/json_dump.h"
#include "gpu/backend_factory.h"
#include "gpu/cpu/cpu_slice_backend.h"
#include "gpu/gl/egl_context.h"
#include "gpu/gl/egl_display.h"
#include "gpu/job_memory.h"
#include "gpu/option_names.h"
#include "gpu/voxelizer.h"
#include "io/mesh_loading.h"

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

// Peak resident set of this process so far, in MiB (Linux reports ru_maxrss in KiB).
double PeakRssMib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_maxrss) / 1024.0;
}

// An option whose text value is turned into an enum by one of gpu/option_names.h's parsers.
template <typename T, typename Parse>
void AddNamed(CLI::App& app, const std::string& flag, T* value, Parse parse, const std::string& help) {
  app.add_option_function<std::string>(
         flag,
         [value, parse, flag](const std::string& text) {
           auto parsed = parse(text);
           if (!parsed) throw CLI::ValidationError(flag, "unknown value '" + text + "'");
           *value = *parsed;
         },
         help)
      ->type_name("NAME");
}

// --list-devices: each EGL device with its EGL vendor and GL renderer (both need the device
// initialized and a context made on it), as text or one JSON object.
int ListDevices(bool json) {
  using namespace voxel;
  StatusOr<std::vector<gpu::EglDeviceInfo>> devices = gpu::ListEglDevices();
  if (!devices.ok()) return std::fprintf(stderr, "%s\n", devices.status().ToString().c_str()), 1;
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const gpu::EglDeviceInfo& device : *devices) {
    std::string vendor, renderer, error;
    StatusOr<std::shared_ptr<gpu::EglDisplay>> display = gpu::EglDisplay::Shared(std::to_string(device.index));
    if (display.ok()) {
      vendor = display.value()->device().vendor;
      StatusOr<std::unique_ptr<gpu::EglContext>> context = gpu::EglContext::Create(display.value());
      if (context.ok()) renderer = context.value()->renderer();
      else error = context.status().ToString();
    } else {
      error = display.status().ToString();
    }
    const bool nvidia = device.nvidia || vendor.find("NVIDIA") != std::string::npos;
    list.push_back({{"index", device.index}, {"software", device.software}, {"nvidia", nvidia},
                    {"vendor", vendor}, {"renderer", renderer}, {"error", error},
                    {"extensions", device.extensions}});
    if (!json)
      std::printf("egl device %d: %s%s, EGL vendor '%s', GL renderer '%s'%s%s\n", device.index,
                  device.software ? "software" : "hardware", nvidia ? " (NVIDIA)" : "", vendor.c_str(),
                  renderer.c_str(), error.empty() ? "" : ", error: ", error.c_str());
  }
  if (json) std::printf("%s\n", DumpJson(nlohmann::ordered_json{{"devices", list}}).c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace voxel;
  std::string path;
  GridOptions grid_options;
  gpu::VoxelizeOptions options;
  gpu::BackendOptions backend_options;
  backend_options.kind = gpu::BackendKind::kGl;
  int repeat = 5;
  bool json = false;

  CLI::App app("Times one voxelization job on a warm engine.", "engine_bench");
  bool list_devices = false;
  app.add_flag("--list-devices", list_devices,
               "print the EGL devices (index, hardware or software, EGL vendor, GL renderer)\n"
               "and exit; with --json as one JSON object");
  CLI::Option* mesh_option = app.add_option("mesh", path, "mesh file (any format voxelize reads)");
  CLI::Option* resolution_option =
      app.add_option("-r,--resolution", grid_options.resolution, "voxels along the longest side")
          ->check(CLI::Range(1u, 65535u));
  AddNamed(app, "--method", &options.method, gpu::ParseMethod, "grouped | traditional | x | y | z");
  AddNamed(app, "--mode", &options.mode, gpu::ParseMode, "solid | surface | solid+surface");
  AddNamed(app, "--vote", &options.vote, gpu::ParseVote, "leak-aware (default) | winding | plain");
  AddNamed(app, "--grouping", &options.grouping, gpu::ParseGrouping, "adaptive | components");
  AddNamed(
      app, "--backend", &backend_options.kind,
      [](const std::string& text) -> std::optional<gpu::BackendKind> {
        StatusOr<gpu::BackendKind> kind = gpu::ParseBackendKind(text);
        return kind.ok() ? std::optional(kind.value()) : std::nullopt;
      },
      "gl (default) | cpu | auto");
  app.add_option("--egl-device", backend_options.egl_device,
                 "GL backend's EGL device: auto | hardware | software | an index")
      ->capture_default_str();
  app.add_option("--threads", backend_options.cpu_threads,
                 "CPU backend threads (0: one per core), e.g. to see what the second one buys")
      ->capture_default_str();
  app.add_option("--repeat", repeat, "warm runs after the cold one")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app.add_flag_function("--no-batching", [&](int64_t) { options.batching = false; },
                        "one pass per group");
  app.add_flag_function("--pass-by-pass",
                        [&](int64_t) { backend_options.cpu_sweep = backend_options.gl_device_vote = false; },
                        "whole volumes per pass, voted on the host: the CPU backend without its\n"
                        "sweep, the GL backend reading back every pass (for comparison)");
  bool streamed = false;
  app.add_flag("--streamed", streamed,
               "hand the slabs to a sink that drops them, as the server does, instead of\n"
               "returning the volume (no max_voxels); also prints the memory estimate");
  app.add_flag("--json", json, "one JSON object on stdout");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int help = app.exit(e);  // prints the help, or the error and a hint
    return e.get_exit_code() == 0 ? help : 2;
  }
  if (list_devices) return ListDevices(json);
  if (mesh_option->count() == 0 || resolution_option->count() == 0)
    return std::fprintf(stderr, "engine_bench: a mesh and -r N are required (see --help)\n"), 2;

  if (streamed) grid_options.max_voxels = ~uint64_t(0);
  StatusOr<Mesh> mesh = io::LoadMesh(path);
  if (!mesh.ok()) return std::fprintf(stderr, "%s\n", mesh.status().ToString().c_str()), 1;
  StatusOr<Grid> grid = FitGrid(TriangleBounds(*mesh), grid_options);
  if (!grid.ok()) return std::fprintf(stderr, "%s\n", grid.status().ToString().c_str()), 1;
  StatusOr<std::unique_ptr<gpu::SliceBackend>> backend = gpu::CreateBackend(backend_options);
  if (!backend.ok()) return std::fprintf(stderr, "%s\n", backend.status().ToString().c_str()), 1;
  gpu::EngineMemory engine_memory;
  const auto* cpu = dynamic_cast<const gpu::CpuSliceBackend*>(backend.value().get());
  engine_memory.sweep = cpu != nullptr && cpu->RendersWholeSolid();  // the sweep's model
  engine_memory.threads = backend_options.cpu_threads != 0 ? unsigned(backend_options.cpu_threads)
                                                          : std::max(1u, std::thread::hardware_concurrency());
  const double estimate_mib =
      double(gpu::EstimateEngineBytes(*mesh, *grid, options, engine_memory)) / (1 << 20);
  gpu::Voxelizer voxelizer(std::move(backend).value());

  std::map<std::string, std::vector<double>> stages;
  double cold_ms = 0.0;
  gpu::VoxelizeStats last;
  for (int run = 0; run <= repeat; ++run) {
    if (streamed) {
      StatusOr<gpu::VoxelizeStats> s = voxelizer.VoxelizeSlabs(
          *mesh, *grid, options, gpu::CancelToken(),
          [](uint32_t, const BitVolume&) { return Status::Ok(); });
      if (!s.ok()) return std::fprintf(stderr, "%s\n", s.status().ToString().c_str()), 1;
      last = s.value();
    } else {
      StatusOr<gpu::VoxelizeResult> r = voxelizer.Voxelize(*mesh, *grid, options, gpu::CancelToken());
      if (!r.ok()) return std::fprintf(stderr, "%s\n", r.status().ToString().c_str()), 1;
      last = r->stats;
    }
    if (run == 0) {
      cold_ms = last.stage_ms["total"];
      continue;
    }
    for (const auto& [stage, ms] : last.stage_ms) stages[stage].push_back(ms);
  }
  const double peak_rss_mib = PeakRssMib();
  if (json) {
    nlohmann::ordered_json median;
    for (const auto& [stage, values] : stages) median[stage] = Thousandths(Median(values));
    const nlohmann::ordered_json report = {
        {"mesh", path},
        {"resolution", grid_options.resolution},
        {"method", gpu::MethodName(options.method)},
        {"vote", gpu::VoteName(options.vote)},
        {"backend", last.backend},
        {"vertices", mesh->positions.size()},
        {"triangles", last.triangles_in},
        {"components", last.components},
        {"dims", {grid->dims.x, grid->dims.y, grid->dims.z}},
        {"groups", last.groups},
        {"passes", last.passes},
        {"solid_voxels", last.solid_voxels},
        {"winding_evaluations", last.winding_evaluations},
        {"winding_voxels", last.winding_voxels},
        {"readback_bytes", last.readback_bytes},
        {"repeat", repeat},
        {"cold_ms", Thousandths(cold_ms)},
        {"median_ms", median},
        {"peak_rss_mib", Thousandths(peak_rss_mib)},
        {"estimate_mib", Thousandths(estimate_mib)},
        {"sweep_buffers_mib", Thousandths(cpu ? double(cpu->last_sweep_bytes()) / (1 << 20) : 0.0)},
        {"streamed", streamed},
    };
    std::printf("%s\n", DumpJson(report).c_str());
  } else {
    std::printf("%s at %u (%ux%ux%u), %s on %s: %u groups, passes %u/%u/%u, %llu solid\n",
                path.c_str(), grid_options.resolution, grid->dims.x, grid->dims.y, grid->dims.z,
                gpu::MethodName(options.method), last.backend.c_str(), last.groups, last.passes[0],
                last.passes[1], last.passes[2], (unsigned long long)last.solid_voxels);
    std::printf("  cold %.2f ms; median of %d warm runs:", cold_ms, repeat);
    for (const auto& [stage, values] : stages) std::printf(" %s %.2f", stage.c_str(), Median(values));
    std::printf(" (ms); read back %.1f MiB; peak RSS %.1f MiB; engine estimate %.1f MiB%s\n",
                double(last.readback_bytes) / (1 << 20), peak_rss_mib, estimate_mib,
                streamed ? " (streamed, no volume)" : " (plus the returned volume)");
  }
  return 0;
}
