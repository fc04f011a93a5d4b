// Requests a server must refuse, for soak and load runs that mix them with valid ones: each is
// made from a valid upload and says which status the server must answer. Anything else (a
// crash, a hang, another code) is a finding.
#pragma once

#include <string>
#include <vector>

#include "common/status.h"
#include "voxelizer/v1/voxelizer.pb.h"

namespace voxel::client {

struct InvalidRequest {
  std::string name;                   // what is wrong, for reports
  std::string draco;                  // the upload sent
  voxelizer::v1::VoxelizeOptions options;
  StatusCode expected;
};

// `draco`, `options`: a valid upload and its options. Deterministic: the same arguments give
// the same requests. Kinds: truncated upload, random bytes, no mesh bytes, a point cloud is not
// among them (it needs an encoder); resolution 0, resolution over any server's limit, both
// resolution and voxel size, inverted bounds, an unknown method.
std::vector<InvalidRequest> MakeInvalidRequests(const std::string& draco,
                                                const voxelizer::v1::VoxelizeOptions& options);

}  // namespace voxel::client
