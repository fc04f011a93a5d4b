"""The exceptions voxelizer_client raises.

Every failure of a call is a VoxelizerError with a gRPC status code saying what to do (as the
service's contract does): UNAVAILABLE and RESOURCE_EXHAUSTED with a ``retry_pushback`` are worth
retrying, INVALID_ARGUMENT means fix the request (``details`` names the field). Bad arguments
to the Python functions themselves (an unknown mode name, neither resolution nor voxel_size)
are ValueError/TypeError, raised before anything is sent.
"""

import grpc


class VoxelizerError(Exception):
    """A call that failed: the server's status, or this client's refusal of its reply.

    ``code`` is a grpc.StatusCode; ``details`` the message as the server (or this client) wrote
    it; ``retry_pushback`` the seconds the server asked to wait before retrying (its
    ``grpc-retry-pushback-ms`` trailer), None when it did not ask, i.e. when a retry cannot
    succeed or the code is not RESOURCE_EXHAUSTED.
    """

    def __init__(self, code: grpc.StatusCode, details: str,
                 retry_pushback: float | None = None) -> None:
        super().__init__(f"{code.name}: {details}")
        self.code = code
        self.details = details
        self.retry_pushback = retry_pushback


class CorruptStreamError(VoxelizerError):
    """A reply that breaks the stream's grammar or fails its check (crc32, solid count, slab
    coverage): a server bug or corruption in transit, never the request's fault. Code INTERNAL,
    as the C++ client reports it."""

    def __init__(self, details: str) -> None:
        super().__init__(grpc.StatusCode.INTERNAL, details)


class MeshEncodeError(VoxelizerError):
    """The mesh file could not be turned into Draco bytes; nothing was sent. Code
    INVALID_ARGUMENT when draco_encoder refuses the file, FAILED_PRECONDITION when the program
    is not installed."""

    def __init__(self, details: str,
                 code: grpc.StatusCode = grpc.StatusCode.INVALID_ARGUMENT) -> None:
        super().__init__(code, details)
