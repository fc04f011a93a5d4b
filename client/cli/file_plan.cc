#include "client/cli/file_plan.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <system_error>

#include "io/mesh_loading.h"

namespace voxel::client {
namespace {

namespace fs = std::filesystem;

bool Hidden(const fs::path& p) {
  const std::string name = p.filename().string();
  return !name.empty() && name[0] == '.';
}

// (input file, its path relative to the folder it was found in; just the name for files).
using Found = std::pair<std::string, fs::path>;

Status ListFolder(const fs::path& folder, std::vector<Found>* found) {
  std::error_code ec;
  std::vector<Found> here;
  fs::recursive_directory_iterator it(folder, fs::directory_options::skip_permission_denied, ec);
  for (; !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (Hidden(it->path())) {
      if (it->is_directory(ec)) it.disable_recursion_pending();
      continue;
    }
    if (it->is_regular_file(ec)) here.emplace_back(it->path().string(), fs::relative(it->path(), folder));
  }
  if (ec) return InvalidArgument("cannot list " + folder.string() + ": " + ec.message());
  std::sort(here.begin(), here.end());
  found->insert(found->end(), here.begin(), here.end());
  return Status::Ok();
}

bool AllExist(const std::vector<PlannedOutput>& outputs) {
  std::error_code ec;
  return std::all_of(outputs.begin(), outputs.end(),
                     [&](const PlannedOutput& o) { return fs::exists(o.path, ec); });
}

}  // namespace

StatusOr<std::vector<PlannedFile>> PlanFiles(const PlanRequest& request) {
  std::vector<Found> found;
  for (const std::string& input : request.inputs) {
    std::error_code ec;
    if (fs::is_directory(input, ec)) {
      RETURN_IF_ERROR(ListFolder(input, &found));
    } else {
      found.emplace_back(input, fs::path(input).filename());
    }
  }

  if (!request.out_dir.empty()) {
    std::error_code ec;
    fs::create_directories(request.out_dir, ec);
    if (ec) return InvalidArgument("--out-dir " + request.out_dir + ": " + ec.message());
  }

  std::vector<PlannedFile> plan;
  std::map<std::string, std::string> writer_of;  // output path -> the input writing it
  for (size_t i = 0; i < found.size(); ++i) {
    const auto& [input, relative] = found[i];
    PlannedFile file;
    file.input = input;
    std::error_code ec;
    if (!io::IsMeshPath(input)) {
      // A stray file in a folder is reported, not fatal; a named one the user typed likewise.
      file.refused = InvalidArgument("unsupported mesh format '" + relative.extension().string() +
                                     "' (known: " + std::string(io::MeshExtensionsList()) + ")");
    } else if (!fs::is_regular_file(input, ec)) {
      file.refused = NotFound("no such file: " + input);
    }
    if (!request.outputs.empty()) {
      for (size_t k = 0; k < request.outputs.size(); ++k)
        file.outputs.push_back({request.outputs[k], request.formats[k]});
    } else {
      for (io::VolumeFormat format : request.formats) {
        fs::path out = fs::path(request.out_dir) / relative;
        out.replace_extension(std::string(io::FormatExtension(format)));
        file.outputs.push_back({out.string(), format});
      }
    }
    if (file.refused.ok()) {
      for (const PlannedOutput& o : file.outputs) {
        auto [it, inserted] = writer_of.emplace(o.path, input);
        if (!inserted) {
          return InvalidArgument("inputs " + it->second + " and " + input + " would both write " +
                                 o.path + "; give them separate --out-dir runs");
        }
      }
      file.skipped = request.skip_existing && AllExist(file.outputs);
    }
    plan.push_back(std::move(file));
  }
  return plan;
}

}  // namespace voxel::client
