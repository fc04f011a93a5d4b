// engine_bench MESH -r N [--method M] [--backend gl|cpu] [--repeat K] [--json] [--mode M]
//                       [--no-batching] [--vote leak-aware|plain] [--grouping adaptive|components]
// Runs one voxelization job K times on one warm backend (context and framebuffers reused) and
// prints the cold first run and the median of each stage over the warm runs.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "io/mesh_loading.h"
#include "common/grid.h"
#include "gpu/backend_factory.h"
#include "gpu/option_names.h"
#include "gpu/voxelizer.h"

namespace {

int Usage() {
  std::fprintf(stderr,
               "usage: engine_bench MESH -r N [--method grouped|traditional|x|y|z] "
               "[--backend gl|cpu] [--repeat K] [--json] [--mode solid|surface|solid+surface] "
               "[--no-batching] [--vote leak-aware|plain] [--grouping adaptive|components]\n");
  return 2;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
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
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* { return i + 1 < argc ? argv[++i] : nullptr; };
    if (a == "-r") {
      const char* v = next();
      if (!v) return Usage();
      grid_options.resolution = uint32_t(std::strtoul(v, nullptr, 10));
    } else if (a == "--method") {
      const char* v = next();
      auto m = v ? gpu::ParseMethod(v) : std::nullopt;
      if (!m) return Usage();
      options.method = *m;
    } else if (a == "--mode") {
      const char* v = next();
      auto m = v ? gpu::ParseMode(v) : std::nullopt;
      if (!m) return Usage();
      options.mode = *m;
    } else if (a == "--vote") {
      const char* v = next();
      auto m = v ? gpu::ParseVote(v) : std::nullopt;
      if (!m) return Usage();
      options.vote = *m;
    } else if (a == "--grouping") {
      const char* v = next();
      auto m = v ? gpu::ParseGrouping(v) : std::nullopt;
      if (!m) return Usage();
      options.grouping = *m;
    } else if (a == "--backend") {
      const char* v = next();
      auto k = v ? gpu::ParseBackendKind(v) : StatusOr<gpu::BackendKind>(InvalidArgument(""));
      if (!k.ok()) return Usage();
      backend_options.kind = k.value();
    } else if (a == "--repeat") {
      const char* v = next();
      if (!v) return Usage();
      repeat = std::max(1, std::atoi(v));
    } else if (a == "--no-batching") {
      options.batching = false;
    } else if (a == "--json") {
      json = true;
    } else if (!a.empty() && a[0] != '-' && path.empty()) {
      path = a;
    } else {
      return Usage();
    }
  }
  if (path.empty()) return Usage();

  StatusOr<Mesh> mesh = io::LoadMesh(path);
  if (!mesh.ok()) return std::fprintf(stderr, "%s\n", mesh.status().ToString().c_str()), 1;
  StatusOr<Grid> grid = FitGrid(TriangleBounds(*mesh), grid_options);
  if (!grid.ok()) return std::fprintf(stderr, "%s\n", grid.status().ToString().c_str()), 1;
  StatusOr<std::unique_ptr<gpu::SliceBackend>> backend = gpu::CreateBackend(backend_options);
  if (!backend.ok()) return std::fprintf(stderr, "%s\n", backend.status().ToString().c_str()), 1;
  gpu::Voxelizer voxelizer(std::move(backend).value());

  std::map<std::string, std::vector<double>> stages;
  double cold_ms = 0.0;
  gpu::VoxelizeStats last;
  for (int run = 0; run <= repeat; ++run) {
    StatusOr<gpu::VoxelizeResult> r = voxelizer.Voxelize(*mesh, *grid, options, gpu::CancelToken());
    if (!r.ok()) return std::fprintf(stderr, "%s\n", r.status().ToString().c_str()), 1;
    last = r->stats;
    if (run == 0) {
      cold_ms = last.stage_ms["total"];
      continue;
    }
    for (const auto& [stage, ms] : last.stage_ms) stages[stage].push_back(ms);
  }
  if (json) {
    std::printf("{\"mesh\": \"%s\", \"resolution\": %u, \"method\": \"%s\", \"backend\": \"%s\", "
                "\"vertices\": %zu, \"triangles\": %llu, \"components\": %u, "
                "\"dims\": [%u, %u, %u], \"groups\": %u, \"passes\": [%u, %u, %u], "
                "\"solid_voxels\": %llu, \"repeat\": %d, \"cold_ms\": %.3f, \"median_ms\": {",
                path.c_str(), grid_options.resolution, gpu::MethodName(options.method),
                last.backend.c_str(), mesh->positions.size(), (unsigned long long)last.triangles_in,
                unsigned(last.components), grid->dims.x, grid->dims.y, grid->dims.z, last.groups,
                last.passes[0], last.passes[1], last.passes[2],
                (unsigned long long)last.solid_voxels, repeat, cold_ms);
    bool first = true;
    for (const auto& [stage, values] : stages) {
      std::printf("%s\"%s\": %.3f", first ? "" : ", ", stage.c_str(), Median(values));
      first = false;
    }
    std::printf("}}\n");
  } else {
    std::printf("%s at %u (%ux%ux%u), %s on %s: %u groups, passes %u/%u/%u, %llu solid\n",
                path.c_str(), grid_options.resolution, grid->dims.x, grid->dims.y, grid->dims.z,
                gpu::MethodName(options.method), last.backend.c_str(), last.groups, last.passes[0],
                last.passes[1], last.passes[2], (unsigned long long)last.solid_voxels);
    std::printf("  cold %.2f ms; median of %d warm runs:", cold_ms, repeat);
    for (const auto& [stage, values] : stages) std::printf(" %s %.2f", stage.c_str(), Median(values));
    std::printf(" (ms)\n");
  }
  return 0;
}
