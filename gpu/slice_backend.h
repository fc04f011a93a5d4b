// What the engine asks of a renderer: the parity slicemap of one pass along one axis, and the
// conservative surface. GL (gpu/gl/gl_slice_backend.h) and CPU (gpu/cpu/cpu_slice_backend.h) follow
// the same rules, so their outputs agree voxel for voxel except at near-ties:
//  - Columns: the column of axis a through voxel centers; a triangle covers a column when the
//    column's center lies inside its projection, with vertices snapped to 1/256 voxel (the GL
//    rasterizer's subpixel grid) and GL's fill rule for centers exactly on an edge (left and
//    bottom edges own them).
//  - Crossing depth d (grid units along a) at the column; voxel k is toggled when k + 0.5 >= d.
//    So on every axis a voxel center exactly on a face is inside at min, outside at max.
//  - A closed group's toggles are clipped to its VoxelBox along a; open groups are unclipped.
//  - Open passes also report the parity of all crossings of each column (odd = leak).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include "common/bit_volume.h"
#include "common/grid.h"
#include "common/status.h"
#include "gpu/mesh_prep.h"
#include "gpu/pass_plan.h"

namespace voxel::gpu {

class CancelToken;

// What a whole-solid backend collects of a job from the input mesh while the engine prepares
// it (SliceBackend::StartEarlyCrossings): Collect runs on threads() threads at once, each its own
// `thread`, all but 0 from the start; thread 0 calls Confirm with the prepared mesh's window of
// the grid (null: there is none, e.g. the preparation stopped) and, if that says yes, Collect.
class EarlyCollection {
 public:
  virtual ~EarlyCollection() = default;
  virtual unsigned threads() const = 0;
  virtual void Collect(unsigned thread, const CancelToken& cancel) = 0;
  virtual bool Confirm(const VoxelBox* window) = 0;
};

// Takes each finished row of a solid: row (x, z) of the job's grid, its y bits in
// ceil(ny / 64) words (padding bits zero). Every row once; the rows of one x from one thread.
using SolidRowSink = std::function<void(uint32_t x, uint32_t z, const uint64_t* bits)>;

// The vote RenderSolid applies with all three axes (gpu/voxelizer.h's Vote).
enum class SolidVote { kPlain, kLeakAware, kWinding };

// What the winding vote's refinement did in one job.
struct WindingCounts {
  uint64_t evaluations = 0;  // winding numbers evaluated
  uint64_t voxels = 0;       // voxels it decided (those in some leaking column)
};

// Where a pass's parity goes. Without `entries` all crossings go to `parity` (and, for open
// passes, each column's total crossing parity to `odd`). With `entries` the pass is split by the
// sign of each triangle's normal along the axis, in one draw: front-facing crossings (normal
// along +axis, counter-clockwise in the projection: a ray travelling +axis leaves the surface)
// go to parity/odd, back-facing ones (it enters) to entries/odd_entries. Leak-aware voting
// draws open passes split so. Volumes are ORed into; column masks use MakeColumnMask layout.
struct PassOutput {
  BitVolume* parity = nullptr;
  BitVolume* odd = nullptr;
  BitVolume* entries = nullptr;
  BitVolume* odd_entries = nullptr;
  // The caller guarantees parity and entries are all zero: a backend may build the result in
  // place instead of in scratch memory that it then ORs in (saves passes over the volume).
  bool outputs_zero = false;
};

// One bit per column of axis `axis`, stored as a BitVolume of dims {rows, bits, 1} laid out so
// that the engine can merge it with (x, z) rows of y bits: X -> rows z, bits y; Y -> rows x,
// bits z; Z -> rows x, bits y.
BitVolume MakeColumnMask(int axis, const Grid& grid);

class SliceBackend {
 public:
  virtual ~SliceBackend() = default;
  // "cpu" or "gl: <GL_RENDERER> [egl device N]".
  virtual std::string Name() const = 0;
  // Takes the job's mesh and plan, which the caller keeps alive until End. Called once per job.
  virtual Status Begin(const PreparedMesh& mesh, const Grid& grid, const PassPlan& plan) = 0;
  // Forgets Begin's mesh and plan and StartEarlyCrossings' collection (the job is over): until
  // the next Begin, the Render calls fail FAILED_PRECONDITION instead of reading memory the
  // caller freed. May be called more than once.
  virtual void End() {}
  // Renders the parity of plan.passes[pass] along `axis` into `out` (dims = grid dims; the
  // column masks are used for open passes only and may be null otherwise). Adds the draws it
  // made to *draws.
  virtual Status RenderPass(int axis, uint32_t pass, const PassOutput& out, uint32_t* draws,
                            const CancelToken& cancel) = 0;
  // Optional, for backends that make the whole solid at once (the CPU backend's crossing
  // sweep): the solid of the job's passes along `axes`, voted as `vote` says (with all three
  // axes), with the same voxels as RenderPass per pass plus gpu/vote.h (and the winding
  // refinement, gpu/cpu/crossing_sweep.h),
  // each row handed to `rows` (in order and one at a time when `ordered`). Only the rows of
  // slabs [x_begin, x_end) of the job's grid are made. Only called when RendersWholeSolid().
  // Adds per-stage times to *stage_ms, the passes per axis to draws and the refinement's
  // counts to *winding.
  virtual bool RendersWholeSolid() const { return false; }
  // Optional, for whole-solid backends: the crossings of a solid job of all three axes over the
  // whole grid, collected from the input mesh while the engine prepares it (the CPU's:
  // crossing_sweep.h EarlyCrossings), or null. The engine runs it before Begin; the backend
  // takes what it collected in RenderSolid and forgets it at End.
  virtual EarlyCollection* StartEarlyCrossings(const Mesh& mesh, const Grid& grid,
                                               bool crop_to_mesh) {
    (void)mesh, (void)grid, (void)crop_to_mesh;
    return nullptr;
  }
  virtual Status RenderSolid(const std::array<bool, 3>& axes, SolidVote vote,
                             const SolidRowSink& rows, bool ordered, uint32_t x_begin,
                             uint32_t x_end, std::array<uint32_t, 3>* draws,
                             std::map<std::string, double>* stage_ms, WindingCounts* winding,
                             const CancelToken& cancel) {
    (void)axes, (void)vote, (void)rows, (void)ordered, (void)x_begin, (void)x_end,
        (void)draws, (void)stage_ms, (void)winding, (void)cancel;
    return Internal("RenderSolid is not implemented by this backend");
  }
  // Whether crossings are taken at 1/65536 subpixels from double positions (GridPositionsExact)
  // rather than as GL takes them (1/256, float): the CPU backend's exact mode. What a caller
  // that rasterizes beside the backend (the winding refinement) must match.
  virtual bool ExactGeometry() const { return false; }
  // ORs every voxel whose box a triangle touches (exact triangle/box overlap) into *surface.
  virtual Status RenderSurface(BitVolume* surface, const CancelToken& cancel) = 0;
  // Time of the last calls split into drawing and reading back (GL); CPU reports all as draw.
  virtual double TakeReadbackMs() { return 0.0; }
  // Bytes read from the device to the host since Begin (0 for the CPU).
  virtual uint64_t TakeReadbackBytes() { return 0; }
  // What the backend keeps between jobs (buffers, targets, scratch volumes) so that the next
  // job does not allocate and fault them in again, and a bound on it: Trim frees what would
  // keep more than `keep_bytes` (the next job allocates it again).
  virtual uint64_t KeptBytes() const { return 0; }
  virtual void Trim(uint64_t keep_bytes) { (void)keep_bytes; }
};

}  // namespace voxel::gpu
