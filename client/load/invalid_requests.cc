#include "client/load/invalid_requests.h"

#include <random>

namespace voxel::client {

namespace v1 = ::voxelizer::v1;

std::vector<InvalidRequest> MakeInvalidRequests(const std::string& draco,
                                                const v1::VoxelizeOptions& options) {
  std::vector<InvalidRequest> out;
  auto add = [&](std::string name, std::string bytes, v1::VoxelizeOptions o) {
    out.push_back({std::move(name), std::move(bytes), std::move(o), StatusCode::kInvalidArgument});
  };
  add("truncated upload", draco.substr(0, draco.size() / 2), options);
  std::mt19937 random(12345);
  std::string noise(4096, '\0');
  for (char& c : noise) c = char(random() & 0xff);
  add("random bytes", noise, options);
  add("no mesh bytes", "", options);

  v1::VoxelizeOptions o = options;
  o.set_resolution(0);
  o.set_voxel_size(0.0);
  add("neither resolution nor voxel size", draco, o);
  o = options;
  o.set_resolution(70000);  // over --max-resolution's own cap of 65535
  add("resolution over the limit", draco, o);
  o = options;
  o.set_voxel_size(0.5);
  add("both resolution and voxel size", draco, o);
  o = options;
  o.mutable_bounds()->mutable_min()->set_x(1.0);
  o.mutable_bounds()->mutable_max()->set_x(-1.0);
  add("inverted bounds", draco, o);
  o = options;
  o.set_method(v1::Method(99));
  add("unknown method", draco, o);
  return out;
}

}  // namespace voxel::client
