"""Helpers of the live tests: the programs under test (from the environment python/CMakeLists.txt
sets), a voxelizer-server process on 127.0.0.1, and `voxelize --local` as the reference."""

import json
import os
import signal
import subprocess
import tempfile
import time
import unittest
from pathlib import Path

import numpy as np


def program(variable: str) -> str:
    """The path in environment variable ``variable`` (VOXEL_SERVER, VOXEL_CLI, VOXEL_TEST_DATA);
    the tests are run through ctest, which sets them."""
    value = os.environ.get(variable)
    if not value:
        raise RuntimeError(f"{variable} is not set: run these tests through ctest")
    return value


def data(name: str) -> Path:
    return Path(program("VOXEL_TEST_DATA")) / name


class LiveServer:
    """A voxelizer-server on 127.0.0.1 (one CPU worker) with extra ``flags``; stop() ends it
    with SIGTERM and returns its exit status. Raises RuntimeError, with its log, when it does
    not start."""

    def __init__(self, flags: list[str] = (), start_timeout: float = 30.0) -> None:
        self._work = tempfile.TemporaryDirectory(prefix="voxel-py-server-")
        work = Path(self._work.name)
        port_file = work / "port"
        self.log_path = work / "server.log"
        with open(self.log_path, "wb") as log:
            self._process = subprocess.Popen(
                [program("VOXEL_SERVER"), "--listen", "127.0.0.1:0", "--port-file",
                 str(port_file), "--workers", "1", "--backend", "cpu", "--log-level", "warn",
                 *flags], stdout=log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + start_timeout
        while not (port_file.exists() and port_file.read_text().strip()):
            if self._process.poll() is not None or time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"voxelizer-server did not start with {flags}:\n{self.log()}")
            time.sleep(0.05)
        self.port = int(port_file.read_text())
        self.target = f"127.0.0.1:{self.port}"

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def stop(self) -> int:
        if self._process.poll() is None:
            self._process.send_signal(signal.SIGTERM)
            try:
                self._process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
        status = self._process.returncode
        self._work.cleanup()
        return status


class ServerTestCase(unittest.TestCase):
    """One server for the whole class, stopped however the class ends; the class fails if the
    server does not exit 0 on SIGTERM. Subclasses may set ``server_flags`` or override
    ``make_server_flags`` (called once, after setUpClass has made ``cls.work``)."""
    server_flags: list[str] = []

    @classmethod
    def make_server_flags(cls) -> list[str]:
        return cls.server_flags

    @classmethod
    def setUpClass(cls) -> None:
        work = tempfile.TemporaryDirectory(prefix="voxel-py-test-")
        cls.addClassCleanup(work.cleanup)
        cls.work = Path(work.name)
        cls.server = LiveServer(cls.make_server_flags())
        cls.addClassCleanup(cls._stop_server)

    @classmethod
    def _stop_server(cls) -> None:
        log = cls.server.log()
        status = cls.server.stop()
        if status != 0:
            raise AssertionError(f"voxelizer-server exited {status} after SIGTERM:\n{log}")


def local_voxels(mesh: Path, out_dir: Path, *flags: str) -> tuple[np.ndarray, dict]:
    """``voxelize MESH --local --backend cpu FLAGS -o x.raw``: the volume as bool (nx, ny, nz)
    indexed [x, y, z], and the raw file's JSON sidecar (dims, origin, voxel_size, ...)."""
    raw = Path(tempfile.mkdtemp(dir=out_dir)) / f"{mesh.stem}.raw"
    subprocess.run([program("VOXEL_CLI"), str(mesh), "--local", "--backend", "cpu", "--quiet",
                    "-o", str(raw), *flags], check=True)
    meta = json.loads(Path(f"{raw}.json").read_text())
    nx, ny, nz = meta["dims"]
    # One uint8 per voxel at x + nx * (y + ny * z): x fastest.
    volume = np.fromfile(raw, dtype=np.uint8).reshape(nz, ny, nx).transpose(2, 1, 0)
    return volume.astype(bool), meta
