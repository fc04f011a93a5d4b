"""Volumes written as NumPy files, in the layout of the voxelize command's .npy and .npz.

.npy: uint8, 0 = empty and 1 = solid, shape (nx, ny, nz), C order, so array[x, y, z] is voxel
(x, y, z). .npz (compressed): that array as "volume", "origin" (float64 (3,), the min corner of
voxel (0, 0, 0)) and "voxel_size" (float64 scalar). Files are written to a temporary name in
the same folder and renamed, so a failed write leaves no half-written file.
"""

import os
import tempfile
from pathlib import Path

import numpy as np

from .result import VoxelizeResult

FORMATS = (".npy", ".npz")


def write_volume(path: str | os.PathLike[str], result: VoxelizeResult) -> None:
    """Raises ValueError for an extension other than .npy/.npz, OSError when writing fails."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"{path}: the output format comes from the extension, one of "
                         f"{', '.join(FORMATS)}")
    volume = result.volume.astype(np.uint8)
    fd, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as file:
            if suffix == ".npy":
                np.save(file, volume)
            else:
                np.savez_compressed(file, volume=volume,
                                    origin=np.asarray(result.origin, dtype=np.float64),
                                    voxel_size=np.float64(result.voxel_size))
        os.replace(temporary, path)
    except BaseException:
        os.unlink(temporary)
        raise
