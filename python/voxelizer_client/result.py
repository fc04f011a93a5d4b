"""What voxelize() returns."""

from dataclasses import dataclass, field

import numpy as np

from ._proto import pb


@dataclass(frozen=True)
class VoxelizeStats:
    """The job as the server reports it: parts after grouping, draws over all three axes,
    triangles received and left out as degenerate, solid voxels, milliseconds per stage
    ("upload", "decode", "queue", "prep", "draw", ..., "total"), the job id its log lines
    carry, for the winding vote the winding numbers evaluated and the voxels they decided
    (0 when no column leaked, and for the other votes), and the bytes the engine read back
    from the device (0 on the CPU backend)."""
    job_id: str
    groups: int
    passes: int
    triangles: int
    dropped_triangles: int
    solid_voxels: int
    stage_ms: dict[str, float] = field(default_factory=dict)
    winding_evaluations: int = 0
    winding_voxels: int = 0
    readback_bytes: int = 0


@dataclass(frozen=True)
class VoxelizeResult:
    """``volume``: numpy bool array of shape (nx, ny, nz), C order, ``volume[x, y, z]`` true
    for a solid voxel. Voxel (x, y, z) spans ``origin + (x, y, z) * voxel_size`` to
    ``origin + (x + 1, y + 1, z + 1) * voxel_size`` in mesh units: ``origin`` is the min corner
    of voxel (0, 0, 0), its center ``origin + 0.5 * voxel_size``. ``header`` and ``summary``
    are the server's messages as received."""
    volume: np.ndarray
    origin: tuple[float, float, float]
    voxel_size: float
    stats: VoxelizeStats
    header: pb.VolumeHeader
    summary: pb.VolumeSummary

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.volume.shape

    def voxel_centers(self, indices: np.ndarray) -> np.ndarray:
        """World positions of the centers of voxels ``indices`` (shape (..., 3) of x, y, z),
        e.g. ``result.voxel_centers(np.argwhere(result.volume))``."""
        return np.asarray(self.origin) + (np.asarray(indices) + 0.5) * self.voxel_size


def make_result(header: pb.VolumeHeader, summary: pb.VolumeSummary,
                volume: np.ndarray) -> VoxelizeResult:
    stats = VoxelizeStats(
        job_id=header.job_id, groups=header.groups, passes=header.passes,
        triangles=header.triangles, dropped_triangles=header.dropped_triangles,
        solid_voxels=summary.solid_voxels, stage_ms=dict(summary.stage_ms),
        winding_evaluations=summary.winding_evaluations, winding_voxels=summary.winding_voxels,
        readback_bytes=summary.readback_bytes)
    o = header.origin
    return VoxelizeResult(volume=volume, origin=(o.x, o.y, o.z), voxel_size=header.voxel_size,
                          stats=stats, header=header, summary=summary)
