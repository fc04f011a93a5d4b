#include "io/vdb_writer.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Prune.h>

#include <algorithm>
#include <bit>
#include <mutex>

#include "io/atomic_file.h"
#include "io/volume_formats.h"

namespace voxel::io {
namespace {

constexpr uint32_t kLeafDim = openvdb::FloatTree::LeafNodeType::DIM;  // 8
static_assert(kLeafDim == 8, "a row word is split into 64 / 8 leaf blocks along y");

// One 8-voxel-wide band of x and z, each row word (64 y) splits into eight leaf blocks.
// All-solid blocks become level-1 tiles (a leaf's extent), mixed blocks leaves; nothing dense.
void AddBand(const BitVolume& volume, uint32_t x0, uint32_t z0, openvdb::FloatTree& tree) {
  const glm::uvec3 d = volume.dims();
  const uint32_t nx = std::min(kLeafDim, d.x - x0);
  const uint32_t nz = std::min(kLeafDim, d.z - z0);
  const bool whole_band = nx == kLeafDim && nz == kLeafDim;
  const uint64_t* rows[kLeafDim][kLeafDim];
  for (uint32_t dx = 0; dx < nx; ++dx)
    for (uint32_t dz = 0; dz < nz; ++dz) rows[dx][dz] = volume.Row(x0 + dx, z0 + dz);
  for (size_t w = 0; w < volume.row_words(); ++w) {
    uint64_t any = 0, all = ~uint64_t(0);
    for (uint32_t dx = 0; dx < nx; ++dx)
      for (uint32_t dz = 0; dz < nz; ++dz) {
        any |= rows[dx][dz][w];
        all &= rows[dx][dz][w];
      }
    if (any == 0) continue;
    if (!whole_band) all = 0;
    for (uint32_t b = 0; b < 64 / kLeafDim; ++b) {
      const uint32_t shift = b * kLeafDim;
      if (((any >> shift) & 0xff) == 0) continue;
      const openvdb::Coord origin(int(x0), int(w * 64 + shift), int(z0));
      // Padding bits past ny are zero, so a block reaching past the grid is never all solid.
      if (((all >> shift) & 0xff) == 0xff) {
        tree.addTile(/*level=*/1, origin, 1.0f, /*active=*/true);
        continue;
      }
      openvdb::FloatTree::LeafNodeType* leaf = tree.touchLeaf(origin);
      for (uint32_t dx = 0; dx < nx; ++dx)
        for (uint32_t dz = 0; dz < nz; ++dz)
          for (uint32_t bits = uint32_t(rows[dx][dz][w] >> shift) & 0xff; bits != 0; bits &= bits - 1) {
            const uint32_t dy = uint32_t(std::countr_zero(bits));
            leaf->setValueOn((dx << 6) | (dy << 3) | dz, 1.0f);  // LeafNode::coordToOffset
          }
    }
  }
}

openvdb::FloatGrid::Ptr FogGrid(const BitVolume& volume, const Grid& grid, const VolumeMetadata& metadata,
                                const std::string& name) {
  openvdb::FloatGrid::Ptr vdb = openvdb::FloatGrid::create(0.0f);
  const glm::uvec3 d = volume.dims();
  for (uint32_t x0 = 0; x0 < d.x; x0 += kLeafDim)
    for (uint32_t z0 = 0; z0 < d.z; z0 += kLeafDim) AddBand(volume, x0, z0, vdb->tree());
  openvdb::tools::prune(vdb->tree());

  openvdb::math::Transform::Ptr transform = openvdb::math::Transform::createLinearTransform(grid.voxel_size);
  const glm::dvec3 first_center = grid.Center(0, 0, 0);
  transform->postTranslate(openvdb::Vec3d(first_center.x, first_center.y, first_center.z));
  vdb->setTransform(transform);
  vdb->setName(name);
  vdb->setGridClass(openvdb::GRID_FOG_VOLUME);
  vdb->insertMeta("voxelize_source", openvdb::StringMetadata(metadata.source));
  vdb->insertMeta("voxelize_mode", openvdb::StringMetadata(metadata.mode));
  vdb->insertMeta("voxelize_method", openvdb::StringMetadata(metadata.method));
  vdb->insertMeta("voxelize_vote", openvdb::StringMetadata(metadata.vote));
  vdb->insertMeta("voxelize_groups", openvdb::Int64Metadata(metadata.groups));
  vdb->insertMeta("voxelize_solid_voxels", openvdb::Int64Metadata(int64_t(volume.Count())));
  vdb->insertMeta("voxelize_dims", openvdb::Vec3IMetadata(openvdb::Vec3i(int(d.x), int(d.y), int(d.z))));
  return vdb;
}

}  // namespace

Status WriteVdb(const std::string& path, const BitVolume& volume, const Grid& grid,
                const VolumeMetadata& metadata, const BitVolume* surface) {
  RETURN_IF_ERROR(CheckWritableVolume("vdb", path, volume, grid));
  if (surface != nullptr) RETURN_IF_ERROR(CheckWritableVolume("vdb", path, *surface, grid));
  static std::once_flag registered;
  std::call_once(registered, [] { openvdb::initialize(); });  // grid and metadata types
  ASSIGN_OR_RETURN(AtomicFile file, AtomicFile::Create(path));
  try {
    openvdb::GridCPtrVec grids{FogGrid(volume, grid, metadata, metadata.mode == "surface" ? "surface" : "solid")};
    if (surface != nullptr) grids.push_back(FogGrid(*surface, grid, metadata, "surface"));
    openvdb::io::File out(file.temp_path());
    out.write(grids);
    out.close();
  } catch (const std::exception& e) {
    return Internal("vdb " + path + ": " + e.what());
  }
  return file.Commit();
}

}  // namespace voxel::io
