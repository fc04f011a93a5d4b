"""Python client of the voxelizer service (proto/voxelizer/v1/voxelizer.proto).

    import voxelizer_client as vc
    result = vc.voxelize("bunny.obj", 128, target="localhost:50051")
    result.volume        # numpy bool (nx, ny, nz), volume[x, y, z]
    result.origin, result.voxel_size, result.stats

docs/python.md has the details: building, TLS and tokens, errors, the command line
(python3 -m voxelizer_client).
"""

from .channel import Security
from .client import DEFAULT_TARGET, VoxelizerClient, server_info, voxelize
from .errors import CorruptStreamError, MeshEncodeError, VoxelizerError
from .reply_decoder import ClientLimits, ReplyDecoder
from .result import VoxelizeResult, VoxelizeStats

__all__ = [
    "ClientLimits", "CorruptStreamError", "DEFAULT_TARGET", "MeshEncodeError", "ReplyDecoder",
    "Security", "VoxelizeResult", "VoxelizeStats", "VoxelizerClient", "VoxelizerError",
    "server_info", "voxelize",
]
