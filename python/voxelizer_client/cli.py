"""python3 -m voxelizer_client: voxelize one mesh through a server into .npy/.npz, or ask a
server for its info. Exit status 0 on success, 1 when the call fails, 2 on a usage error."""

import argparse
import json
import sys
from collections.abc import Sequence

from google.protobuf import json_format

from .channel import Security, read_token_file
from .client import DEFAULT_TARGET, VoxelizerClient
from .errors import VoxelizerError
from .npy_output import FORMATS, write_volume
from .options import GROUPINGS, METHODS, MODES, VOTES
from .result import VoxelizeResult


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python3 -m voxelizer_client",
        description="Voxelize a mesh through a voxelizer-server (.drc sent as it is; OBJ, PLY "
                    "and binary STL encoded with draco_encoder, positions exact), or print the "
                    "server's info.",
        epilog="example: python3 -m voxelizer_client bunny.obj -r 128 --server localhost:50051 "
               "-o bunny.npy")
    p.add_argument("mesh", nargs="?", help="mesh file (.drc, .obj, .ply, .stl)")
    p.add_argument("-o", "--output", action="append", default=[], metavar="OUT",
                   help=".npy (uint8 0/1, shape (nx, ny, nz), C order) or .npz (volume, origin, "
                        "voxel_size); repeatable")
    p.add_argument("--server", default=DEFAULT_TARGET, metavar="TARGET",
                   help=f"gRPC target (default {DEFAULT_TARGET})")
    p.add_argument("--info", action="store_true", help="print the server's GetServerInfo as JSON")
    grid = p.add_argument_group("grid")
    size = grid.add_mutually_exclusive_group()
    size.add_argument("-r", "--resolution", type=int, metavar="N",
                      help="voxels along the longest side of the box")
    size.add_argument("--voxel-size", type=float, metavar="S", help="voxel edge in mesh units")
    grid.add_argument("--bounds", type=float, nargs=6, metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                      help="voxelize this box instead of the mesh's bounds")
    grid.add_argument("--padding", type=int, default=0, metavar="P",
                      help="empty voxels added on every side (default 0)")
    grid.add_argument("--cubic", action="store_true", help="make the grid a cube")
    method = p.add_argument_group("method (as the voxelize command's)")
    method.add_argument("--mode", choices=MODES, default="solid")
    method.add_argument("--method", choices=METHODS, default="grouped")
    method.add_argument("--vote", choices=VOTES, default="leak-aware",
                        help="leak-aware (default): a part whose column crosses it an odd number "
                             "of times abstains; winding: leak-aware, and where a column leaks the "
                             "mesh's winding number decides (slower); plain: 2 of 3 axes")
    method.add_argument("--grouping", choices=GROUPINGS, default="adaptive")
    method.add_argument("--no-batching", action="store_true",
                        help="one pass per part instead of sharing passes")
    method.add_argument("--label", default="", help="free text the server logs with the job")
    call = p.add_argument_group("call")
    call.add_argument("--deadline", type=float, metavar="SECONDS", help="bound on the call")
    call.add_argument("--json", action="store_true",
                      help="print the result's grid and stats as one JSON object on stdout")
    call.add_argument("--quiet", action="store_true", help="no summary line on stderr")
    security = p.add_argument_group("security")
    security.add_argument("--tls", action="store_true",
                          help="use TLS, verifying the server against the default roots")
    security.add_argument("--tls-ca", metavar="FILE", help="use TLS, verifying against these PEM CAs")
    security.add_argument("--tls-cert", metavar="FILE", help="mutual TLS: PEM client certificate")
    security.add_argument("--tls-key", metavar="FILE", help="its PEM private key")
    security.add_argument("--tls-server-name", metavar="NAME",
                          help="verify the server's certificate for this name")
    token = security.add_mutually_exclusive_group()
    token.add_argument("--auth-token-file", metavar="FILE",
                       help='send its first token as "authorization: Bearer <token>"')
    token.add_argument("--token", help="the token itself (visible to other local users in the "
                                       "process list: prefer --auth-token-file)")
    return p


def _summary(result: VoxelizeResult, outputs: Sequence[str]) -> dict:
    nx, ny, nz = result.shape
    return {"dims": [nx, ny, nz], "origin": list(result.origin),
            "voxel_size": result.voxel_size, "solid_voxels": result.stats.solid_voxels,
            "groups": result.stats.groups, "passes": result.stats.passes,
            "triangles": result.stats.triangles, "job_id": result.stats.job_id,
            "winding_evaluations": result.stats.winding_evaluations,
            "winding_voxels": result.stats.winding_voxels,
            "readback_bytes": result.stats.readback_bytes,
            "stage_ms": result.stats.stage_ms, "outputs": list(outputs)}


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if not args.info:
        if args.mesh is None:
            parser.error("a mesh file is needed (or --info)")
        if args.resolution is None and args.voxel_size is None:
            parser.error("one of -r/--resolution and --voxel-size is needed")
    for output in args.output:
        if not output.lower().endswith(FORMATS):
            parser.error(f"-o {output}: the format comes from the extension: {', '.join(FORMATS)}")
    if (args.tls_cert is None) != (args.tls_key is None):
        parser.error("--tls-cert and --tls-key go together: give both or neither")
    try:
        token = read_token_file(args.auth_token_file) if args.auth_token_file else args.token
    except (OSError, ValueError) as error:
        parser.error(f"--auth-token-file: {error}")
    security = Security(tls=args.tls, root_certificates=args.tls_ca,
                        certificate_chain=args.tls_cert, private_key=args.tls_key,
                        server_name=args.tls_server_name, token=token)
    try:
        with VoxelizerClient(args.server, security) as client:
            if args.info:
                info = client.server_info(args.deadline)
                print(json.dumps(json_format.MessageToDict(
                    info, preserving_proto_field_name=True), indent=2))
                return 0
            bounds = (args.bounds[:3], args.bounds[3:]) if args.bounds else None
            result = client.voxelize(
                args.mesh, args.resolution, voxel_size=args.voxel_size, bounds=bounds,
                padding=args.padding, mode=args.mode, method=args.method, vote=args.vote,
                grouping=args.grouping, cubic=args.cubic, batching=not args.no_batching,
                label=args.label, timeout=args.deadline)
        for output in args.output:
            write_volume(output, result)
    except VoxelizerError as error:
        print(f"{args.mesh or args.server}: {error}", file=sys.stderr)
        return 1
    except (OSError, ValueError) as error:
        print(f"{args.mesh}: {error}", file=sys.stderr)
        return 1
    summary = _summary(result, args.output)
    if args.json:
        print(json.dumps(summary))
    if not args.quiet:
        nx, ny, nz = result.shape
        print(f"{args.mesh}: {nx}x{ny}x{nz}, {result.stats.solid_voxels} solid, "
              f"{result.stats.groups} groups, {result.stats.passes} passes, "
              f"{result.stats.stage_ms.get('total', 0.0):.0f} ms"
              + (f" -> {', '.join(args.output)}" if args.output else ""), file=sys.stderr)
    return 0
