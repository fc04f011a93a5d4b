"""The generated protobuf and gRPC modules of proto/voxelizer/v1/voxelizer.proto.

They are made at build time (python/CMakeLists.txt) into ``_generated/`` beside this file, with
protoc's proto path mapped so that their own imports go through this package: no top-level
``voxelizer`` package is needed. The source tree has no generated files, so the package is
imported from the build tree (``PYTHONPATH=build/python``) or from ``cmake --install``'s copy.
"""

try:
    from ._generated.voxelizer.v1 import voxelizer_pb2 as pb
    from ._generated.voxelizer.v1 import voxelizer_pb2_grpc as pb_grpc
except ModuleNotFoundError as error:
    if error.name in ("grpc", "google", "google.protobuf"):
        raise ImportError(
            f"voxelizer_client needs {error.name!r}: on Debian, apt-get install "
            "python3-grpcio python3-protobuf") from error
    raise ImportError(
        "voxelizer_client's generated stubs are missing: build the python_client target and "
        "use build/python (PYTHONPATH), or the copy `cmake --install` puts in dist-packages; "
        "python/ in the source tree holds no generated code") from error

__all__ = ["pb", "pb_grpc"]
