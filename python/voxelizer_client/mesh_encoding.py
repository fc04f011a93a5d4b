"""A mesh argument as the Draco bytes the service takes.

``.drc`` files and ``bytes`` are sent as they are. Any other file is encoded by Draco's own
``draco_encoder`` program (Debian package ``draco``), which reads OBJ, PLY and binary STL, with
``-qp 0``: positions are stored as exact floats, not quantized, so the server voxelizes the same
triangles as ``voxelize --local`` on the file (the C++ client's default, ``--quantization-bits
0``). Normals, texture coordinates and generic attributes are left out: the voxelizer reads
positions only.
"""

import os
import subprocess
import tempfile
from pathlib import Path

import grpc

from .errors import MeshEncodeError

Mesh = str | os.PathLike[str] | bytes | bytearray | memoryview

_ENCODER_FLAGS = ["-qp", "0", "--skip", "NORMAL", "--skip", "TEX_COORD", "--skip", "GENERIC"]


def draco_bytes(mesh: Mesh, draco_encoder: str = "draco_encoder") -> bytes:
    """The Draco file for ``mesh``. Raises FileNotFoundError for a missing file, MeshEncodeError
    when draco_encoder is missing or refuses the file (its message included). The bytes of a
    ``.drc`` or of a ``bytes`` argument are not checked here: the server decodes them and
    answers INVALID_ARGUMENT if they are not a Draco mesh."""
    if isinstance(mesh, (bytes, bytearray, memoryview)):
        return bytes(mesh)
    path = Path(mesh)
    if path.suffix.lower() == ".drc":
        return path.read_bytes()
    if not path.is_file():
        raise FileNotFoundError(f"no such mesh file: {path}")
    with tempfile.TemporaryDirectory(prefix="voxelizer-draco-") as work:
        out = Path(work) / "mesh.drc"
        try:
            done = subprocess.run([draco_encoder, "-i", str(path), "-o", str(out), *_ENCODER_FLAGS],
                                  capture_output=True, text=True, errors="replace", check=False)
        except FileNotFoundError:
            raise MeshEncodeError(f"{draco_encoder} not found (Debian package draco); or pass "
                                  "a .drc file or Draco bytes",
                                  grpc.StatusCode.FAILED_PRECONDITION) from None
        if done.returncode != 0 or not out.is_file():
            said = (done.stdout + done.stderr).strip().splitlines()
            reason = next((line for line in said if "fail" in line.lower()),
                          said[-1] if said else f"exit status {done.returncode}")
            raise MeshEncodeError(f"draco_encoder could not encode {path}: {reason}")
        return out.read_bytes()
