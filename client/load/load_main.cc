// `voxelize-load`: a load generator for the Voxelize RPC in the spirit of ghz. Meshes are read
// and encoded once, before the clock starts; every reply is verified (solid count and crc32).
// Flags are parsed once (load_options.h).

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "client/load/load_generator.h"
#include "client/load/load_options.h"
#include "client/load/load_report.h"
#include "io/mesh_loading.h"
#include "client/lib/upload_encoding.h"

namespace voxel::client {
namespace {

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
  ParsedLoadCli parsed = ParseLoadCli(argc, argv);
  if (!parsed.options) {
    std::fprintf(stderr, "voxelize-load: %s\n(run voxelize-load --help for the options)\n", parsed.error.c_str());
    return 2;
  }
  LoadOptions& cli = *parsed.options;
  if (cli.help) {
    std::fputs(kLoadUsage, stdout);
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
