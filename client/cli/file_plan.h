// Which files a `voxelize` run works on and where each one's outputs go, decided before any
// work starts: folders are searched recursively, outputs named after their input.
#pragma once

#include <string>
#include <vector>

#include "io/volume_formats.h"
#include "common/status.h"

namespace voxel::client {

struct PlannedOutput {
  std::string path;
  io::VolumeFormat format;
};

struct PlannedFile {
  std::string input;
  std::vector<PlannedOutput> outputs;
  // Set when the file cannot be worked on at all (an unsupported format found in a folder, a
  // missing input): the run reports it as a failure without trying it.
  Status refused;
  bool skipped = false;  // --skip-existing and every output exists
};

struct PlanRequest {
  std::vector<std::string> inputs;       // files and folders
  std::vector<std::string> outputs;      // explicit outputs (one input), or empty
  std::string out_dir;                   // else outputs go here
  std::vector<io::VolumeFormat> formats;     // one per explicit output, or the formats for out_dir
  bool skip_existing = false;
};

// Files in a folder are listed in name order, so runs (and their reports) are reproducible.
// Hidden files and folders (".name") are left out. Two inputs that would write the same output
// are an error (INVALID_ARGUMENT naming both), as is a missing out_dir that cannot be created.
StatusOr<std::vector<PlannedFile>> PlanFiles(const PlanRequest& request);

}  // namespace voxel::client
