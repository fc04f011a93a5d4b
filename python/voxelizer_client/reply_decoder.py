"""The server's reply stream, checked and decoded into a numpy volume.

The stream's grammar (proto/voxelizer/v1/voxelizer.proto): one header, then VoxelRuns messages
covering slabs x = 0 .. nx-1 once each in increasing x (progress messages anywhere), then one
summary whose solid count and crc32 the decoded volume must match. Runs alternate empty/solid,
starting with empty, in voxel order: x slowest, then z, then y fastest. Decoding is vectorized
(np.repeat per message), so the cost is a few passes over the volume's bytes, not Python per
voxel.
"""

import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass

import grpc
import numpy as np

from ._proto import pb
from .errors import CorruptStreamError, VoxelizerError

ProgressFn = Callable[[str, float], None]


@dataclass(frozen=True)
class ClientLimits:
    """What this client agrees to allocate for a reply, whatever the header says: a guard
    against a buggy or hostile server (one byte per voxel in memory), not the service's limits
    (server_info() has those)."""
    max_dim: int = 16384
    max_voxels: int = 1 << 32


@dataclass
class DecodedReply:
    header: pb.VolumeHeader
    summary: pb.VolumeSummary
    volume: np.ndarray  # bool, shape (nx, ny, nz), C order: volume[x, y, z]


class ReplyDecoder:
    """Feed every reply message to add(), then call finish() once the stream has ended.

    Raises CorruptStreamError at the first message that breaks the grammar (so the caller can
    cancel the call) and from finish() for a missing header or summary or a failed check;
    VoxelizerError(RESOURCE_EXHAUSTED) for a header over ``limits``. ``progress`` is called
    with (stage, fraction) of each Progress message and ("download", fraction of the slabs
    received) after each VoxelRuns.
    """

    def __init__(self, limits: ClientLimits = ClientLimits(),
                 progress: ProgressFn | None = None) -> None:
        self._limits = limits
        self._progress = progress
        self._header: pb.VolumeHeader | None = None
        self._summary: pb.VolumeSummary | None = None
        self._voxels: np.ndarray | None = None  # flat, in voxel order (x, z, y)
        self._next_x = 0
        self._solid = 0

    def add(self, response: pb.VoxelizeResponse) -> None:
        if self._summary is not None:
            raise CorruptStreamError("reply: a message after the summary")
        part = response.WhichOneof("part")
        if part == "header":
            self._add_header(response.header)
        elif part == "runs":
            self._add_runs(response.runs)
        elif part == "summary":
            self._add_summary(response.summary)
        elif part == "progress" and self._progress is not None:
            self._progress(response.progress.stage, response.progress.fraction)
        # A part newer than this client (None) is skipped, as the C++ client does.

    def finish(self) -> DecodedReply:
        if self._header is None:
            raise CorruptStreamError("reply: the stream ended without a header")
        if self._summary is None:
            raise CorruptStreamError("reply: the stream ended without a summary")
        assert self._voxels is not None
        if self._solid != self._summary.solid_voxels:
            raise CorruptStreamError(
                f"solid voxel count mismatch: the summary says {self._summary.solid_voxels}, "
                f"the runs hold {self._solid}")
        # zlib's crc32 of the volume bit-packed in voxel order, first voxel in the least
        # significant bit, the last byte zero-padded (the summary's definition).
        crc = zlib.crc32(np.packbits(self._voxels, bitorder="little"))
        if crc != self._summary.crc32:
            raise CorruptStreamError(f"checksum mismatch: the summary says crc32 "
                                     f"{self._summary.crc32}, the decoded volume has {crc}")
        h = self._header
        # One copy into C order (nx, ny, nz), the layout of the .npy files and of volume[x, y, z].
        volume = np.ascontiguousarray(self._voxels.reshape(h.nx, h.nz, h.ny).transpose(0, 2, 1))
        return DecodedReply(header=h, summary=self._summary, volume=volume)

    def _add_header(self, header: pb.VolumeHeader) -> None:
        if self._header is not None:
            raise CorruptStreamError("reply: a second header")
        nx, ny, nz = header.nx, header.ny, header.nz
        dims = f"{nx}x{ny}x{nz}"
        if 0 in (nx, ny, nz):
            raise CorruptStreamError(f"header: empty grid {dims}")
        if max(nx, ny, nz) > self._limits.max_dim:
            raise VoxelizerError(grpc.StatusCode.RESOURCE_EXHAUSTED,
                                 f"header: grid {dims} has an axis over this client's max_dim "
                                 f"{self._limits.max_dim}")
        if nx * ny * nz > self._limits.max_voxels:
            raise VoxelizerError(grpc.StatusCode.RESOURCE_EXHAUSTED,
                                 f"header: grid {dims} has more voxels than this client's "
                                 f"max_voxels {self._limits.max_voxels}")
        o = header.origin
        if not (math.isfinite(header.voxel_size) and header.voxel_size > 0
                and all(math.isfinite(c) for c in (o.x, o.y, o.z))):
            raise CorruptStreamError("header: voxel_size or origin is not a finite grid")
        self._header = header
        self._voxels = np.zeros(nx * ny * nz, dtype=bool)

    def _add_runs(self, message: pb.VoxelRuns) -> None:
        if self._header is None:
            raise CorruptStreamError("reply: runs before the header")
        assert self._voxels is not None
        nx, ny, nz = self._header.nx, self._header.ny, self._header.nz
        x_begin, x_end = message.x_begin, message.x_end
        slabs = f"slabs [{x_begin}, {x_end})"
        if x_begin < self._next_x:
            raise CorruptStreamError(
                f"reply: {slabs} overlap slabs already received (up to {self._next_x})")
        if x_begin > self._next_x:
            raise CorruptStreamError(f"reply: {slabs} leave out slabs [{self._next_x}, {x_begin})")
        if not x_begin < x_end <= nx:
            raise CorruptStreamError(f"reply: {slabs} is not a non-empty range of the {nx} slabs")
        runs = np.array(message.runs, dtype=np.int64)
        expected = (x_end - x_begin) * ny * nz
        covered = int(runs.sum())
        if covered != expected:
            raise CorruptStreamError(
                f"reply: the runs of {slabs} cover {covered} voxels, not their {expected}")
        solid = np.zeros(runs.size, dtype=bool)
        solid[1::2] = True
        start = x_begin * ny * nz
        self._voxels[start:start + expected] = np.repeat(solid, runs)
        self._solid += int(runs[1::2].sum())
        self._next_x = x_end
        if self._progress is not None:
            self._progress("download", x_end / nx)

    def _add_summary(self, summary: pb.VolumeSummary) -> None:
        if self._header is None:
            raise CorruptStreamError("reply: a summary before the header")
        if self._next_x != self._header.nx:
            raise CorruptStreamError(f"reply: the summary came after slabs [0, {self._next_x}) "
                                     f"of {self._header.nx}")
        self._summary = summary
