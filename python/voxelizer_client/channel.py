"""Channels to a voxelizer-server: plaintext or TLS (optionally mutual), set up as the C++
client's (client/lib/voxelizer_client.cc MakeVoxelizerChannel), and the bearer token's
metadata."""

import os
from dataclasses import dataclass
from pathlib import Path

import grpc

# The server never splits a slab, and one 4096^2 slab of many runs exceeds gRPC's default
# 4 MiB receive limit.
MAX_REPLY_MESSAGE_BYTES = 256 << 20

Pem = str | os.PathLike[str] | bytes


@dataclass(frozen=True)
class Security:
    """How to reach the server. TLS is used when ``tls`` is set or any PEM is given;
    ``root_certificates`` None then means gRPC's default roots. ``certificate_chain`` and
    ``private_key`` (mutual TLS) go together. Each PEM is a path or the PEM bytes.
    ``server_name`` overrides the name the server's certificate is checked for. ``token`` is
    sent on every call as ``authorization: Bearer <token>``, over TLS or plaintext alike."""
    tls: bool = False
    root_certificates: Pem | None = None
    certificate_chain: Pem | None = None
    private_key: Pem | None = None
    server_name: str | None = None
    token: str | None = None

    @property
    def uses_tls(self) -> bool:
        return self.tls or any(p is not None for p in (
            self.root_certificates, self.certificate_chain, self.private_key, self.server_name))


def _pem(value: Pem | None, what: str) -> bytes | None:
    if value is None or isinstance(value, bytes):
        return value
    try:
        return Path(value).read_bytes()
    except OSError as error:
        raise ValueError(f"{what} {value}: cannot be read: {error.strerror}") from None


def make_channel(target: str, security: Security = Security()) -> grpc.Channel:
    """A channel to ``target`` (gRPC target syntax; ``dns:///name:port`` spreads calls
    round-robin over every address). Raises ValueError for a PEM file that cannot be read or a
    certificate without its key."""
    if (security.certificate_chain is None) != (security.private_key is None):
        raise ValueError("certificate_chain and private_key go together: give both or neither")
    options = [
        ("grpc.max_receive_message_length", MAX_REPLY_MESSAGE_BYTES),
        ("grpc.lb_policy_name", "round_robin"),
        # Reconnect attempts at most ~1 s apart, so a restarted server is found again soon.
        ("grpc.initial_reconnect_backoff_ms", 200),
        ("grpc.min_reconnect_backoff_ms", 200),
        ("grpc.max_reconnect_backoff_ms", 1000),
    ]
    if not security.uses_tls:
        return grpc.insecure_channel(target, options=options)
    if security.server_name:
        options.append(("grpc.ssl_target_name_override", security.server_name))
    credentials = grpc.ssl_channel_credentials(
        root_certificates=_pem(security.root_certificates, "root_certificates"),
        private_key=_pem(security.private_key, "private_key"),
        certificate_chain=_pem(security.certificate_chain, "certificate_chain"))
    return grpc.secure_channel(target, credentials, options=options)


def call_metadata(security: Security) -> list[tuple[str, str]]:
    """Metadata rather than gRPC call credentials: those are refused on plaintext channels,
    and a token over plaintext is legitimate behind a TLS-terminating proxy or on loopback."""
    return [("authorization", f"Bearer {security.token}")] if security.token else []


def read_token_file(path: str | os.PathLike[str]) -> str:
    """The first token of a token file in the server's format (one per line, '#' comments and
    blank lines ignored). Raises ValueError when there is none or a line holds whitespace."""
    tokens = []
    for line in Path(path).read_text().splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        if any(c.isspace() for c in line):
            raise ValueError(f"{path}: a token line holds whitespace (a pasted 'Bearer x'?)")
        tokens.append(line)
    if not tokens:
        raise ValueError(f"{path}: no token")
    return tokens[0]
