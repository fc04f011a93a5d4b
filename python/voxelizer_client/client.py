"""Calls to a voxelizer-server: VoxelizerClient holds one channel for many calls;
voxelize() and server_info() make one for a single call."""

from collections.abc import Iterator

import grpc

from ._proto import pb, pb_grpc
from .channel import Pem, Security, call_metadata, make_channel
from .errors import VoxelizerError
from .mesh_encoding import Mesh, draco_bytes
from .options import Bounds, make_options
from .reply_decoder import ClientLimits, ProgressFn, ReplyDecoder
from .result import VoxelizeResult, make_result

DEFAULT_TARGET = "localhost:50051"
CHUNK_BYTES = 1 << 20


def _requests(options: pb.VoxelizeOptions, draco: bytes,
              chunk_bytes: int) -> Iterator[pb.VoxelizeRequest]:
    yield pb.VoxelizeRequest(options=options)
    view = memoryview(draco)
    for offset in range(0, len(view), chunk_bytes):
        yield pb.VoxelizeRequest(mesh_chunk=bytes(view[offset:offset + chunk_bytes]))


def _retry_pushback(error: grpc.Call) -> float | None:
    """gRFC A6's grpc-retry-pushback-ms trailer, in seconds; a negative or malformed value
    means do not retry."""
    for key, value in error.trailing_metadata() or ():
        if key == "grpc-retry-pushback-ms":
            try:
                ms = int(value)
            except ValueError:
                return None
            return min(ms, 60_000) / 1000 if ms >= 0 else None
    return None


def _status_error(error: grpc.RpcError) -> VoxelizerError:
    # Every RpcError a stub raises is also a grpc.Call carrying the status and trailers.
    assert isinstance(error, grpc.Call)
    details = error.details() or ""
    # The service gives every CANCELLED a reason; a bare one is gRPC's own, for a call that
    # reached a server as it shut down: retryable, as the C++ client reports it.
    if error.code() == grpc.StatusCode.CANCELLED and details in ("", "CANCELLED"):
        return VoxelizerError(grpc.StatusCode.UNAVAILABLE,
                              "the server cancelled the call without a reason (it was shutting down); retry",
                              _retry_pushback(error))
    return VoxelizerError(error.code(), details, _retry_pushback(error))


class VoxelizerClient:
    """One channel to ``target`` (gRPC target syntax). Calls may run from several threads at
    once. Use as a context manager, or close()."""

    def __init__(self, target: str = DEFAULT_TARGET, security: Security = Security(),
                 limits: ClientLimits = ClientLimits()) -> None:
        self._channel = make_channel(target, security)
        self._stub = pb_grpc.VoxelizerStub(self._channel)
        self._metadata = call_metadata(security)
        self._limits = limits

    def close(self) -> None:
        self._channel.close()

    def __enter__(self) -> "VoxelizerClient":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def voxelize(self, mesh: Mesh, resolution: int | None = None, *,
                 voxel_size: float | None = None, bounds: Bounds | None = None,
                 padding: int = 0, mode: str = "solid", method: str = "grouped",
                 vote: str = "leak-aware", grouping: str = "adaptive", cubic: bool = False,
                 batching: bool = True, label: str = "", timeout: float | None = None,
                 progress: ProgressFn | None = None, chunk_bytes: int = CHUNK_BYTES,
                 draco_encoder: str = "draco_encoder") -> VoxelizeResult:
        """Voxelizes ``mesh`` (see mesh_encoding.draco_bytes: a path, or Draco bytes).

        Options are those of the ``voxelize`` command (options.make_options). ``timeout``:
        seconds for the whole call, None for none. ``progress(stage, fraction)``: each Progress
        the server sends ("queued", "voxelizing"), then ("download", fraction of the slabs).
        The volume is returned only once its crc32 and solid count match the summary.

        Raises VoxelizerError with the server's status code and message (INVALID_ARGUMENT for
        a bad option or mesh, UNAUTHENTICATED, UNAVAILABLE, ...), CorruptStreamError for a reply
        that fails its checks, MeshEncodeError / FileNotFoundError for a mesh file that cannot
        be encoded, ValueError for bad arguments.
        """
        if chunk_bytes <= 0:
            raise ValueError("chunk_bytes must be > 0")
        options = make_options(resolution=resolution, voxel_size=voxel_size, bounds=bounds,
                               padding=padding, mode=mode, method=method, vote=vote,
                               grouping=grouping, cubic=cubic, batching=batching, label=label)
        draco = draco_bytes(mesh, draco_encoder)
        decoder = ReplyDecoder(self._limits, progress)
        call = self._stub.Voxelize(_requests(options, draco, chunk_bytes), timeout=timeout,
                                   metadata=self._metadata)
        try:
            for response in call:
                decoder.add(response)
        except grpc.RpcError as error:
            raise _status_error(error) from None
        except BaseException:
            # A broken reply (or an exception from the progress callback) ends the call here;
            # cancelling frees the server's worker rather than letting it stream on.
            call.cancel()
            raise
        reply = decoder.finish()
        return make_result(reply.header, reply.summary, reply.volume)

    def server_info(self, timeout: float | None = None) -> pb.ServerInfo:
        """The server's GetServerInfo: version, devices, workers, queue, limits, outcomes.
        Raises VoxelizerError."""
        try:
            return self._stub.GetServerInfo(pb.GetServerInfoRequest(), timeout=timeout,
                                            metadata=self._metadata)
        except grpc.RpcError as error:
            raise _status_error(error) from None


def voxelize(mesh: Mesh, resolution: int | None = None, *, voxel_size: float | None = None,
             target: str = DEFAULT_TARGET, bounds: Bounds | None = None, padding: int = 0,
             mode: str = "solid", method: str = "grouped", vote: str = "leak-aware",
             grouping: str = "adaptive", cubic: bool = False, batching: bool = True,
             label: str = "", timeout: float | None = None, tls: bool = False,
             root_certificates: Pem | None = None, certificate_chain: Pem | None = None,
             private_key: Pem | None = None, server_name: str | None = None,
             token: str | None = None, progress: ProgressFn | None = None,
             limits: ClientLimits = ClientLimits(),
             draco_encoder: str = "draco_encoder") -> VoxelizeResult:
    """VoxelizerClient.voxelize over a channel made for this one call; see there for the
    options and errors, and channel.Security for the TLS and token arguments."""
    security = Security(tls=tls, root_certificates=root_certificates,
                        certificate_chain=certificate_chain, private_key=private_key,
                        server_name=server_name, token=token)
    with VoxelizerClient(target, security, limits) as client:
        return client.voxelize(mesh, resolution, voxel_size=voxel_size, bounds=bounds,
                               padding=padding, mode=mode, method=method, vote=vote,
                               grouping=grouping, cubic=cubic, batching=batching, label=label,
                               timeout=timeout, progress=progress, draco_encoder=draco_encoder)


def server_info(target: str = DEFAULT_TARGET, *, tls: bool = False,
                root_certificates: Pem | None = None, certificate_chain: Pem | None = None,
                private_key: Pem | None = None, server_name: str | None = None,
                token: str | None = None, timeout: float | None = None) -> pb.ServerInfo:
    """One GetServerInfo call; see VoxelizerClient.server_info."""
    security = Security(tls=tls, root_certificates=root_certificates,
                        certificate_chain=certificate_chain, private_key=private_key,
                        server_name=server_name, token=token)
    with VoxelizerClient(target, security) as client:
        return client.server_info(timeout)
