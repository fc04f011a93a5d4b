#!/usr/bin/env python3
"""The include rules of docs/architecture.md, checked over the source tree.

usage: check_include_rules.py SOURCE_ROOT
Prints every include that breaks a rule (file:line, the include, the rule) and exits 1 if there
is one, 0 otherwise. A folder's rules apply to every file below it; the most specific folder
first, and a file obeys the rules of all folders above it too.
"""
import pathlib
import re
import sys

# folder -> (include prefixes it must not use, why). "x/" matches quoted project includes and
# system includes alike, so <grpcpp/...> and "grpcpp/..." are both caught.
RULES = {
    "common": (["io/", "rpc/", "gpu/", "client/", "server/", "tests/", "voxelizer/", "grpc",
                "google/protobuf/", "draco/", "EGL/", "GL/", "epoxy/"],
               "common/ is the vocabulary below everything: it includes nothing of ours above it"),
    "io": (["rpc/", "gpu/", "client/", "server/", "tests/", "voxelizer/", "grpc", "google/protobuf/"],
           "io/ reads and writes files on top of common/ only"),
    "rpc": (["io/", "gpu/", "client/", "server/", "tests/"],
            "rpc/ is what both ends of the wire share: common/ and gRPC only"),
    "gpu": (["client/", "server/", "io/", "rpc/", "tests/", "voxelizer/", "grpc", "google/protobuf/"],
            "the engine knows meshes and grids, not the service, its wire or its files"),
    "gpu/cpu": (["gpu/gl/", "EGL/", "GL/"], "the CPU backend must build and run without GL"),
    "gpu/gl": (["gpu/cpu/"], "the GL backend shares only gpu/'s common engine files with the CPU one"),
    "server": (["client/", "tests/"], "the server never depends on the client"),
    "client": (["server/", "tests/"], "the client talks to the server over the wire only"),
    "client/lib": (["client/cli/", "client/load/"], "the client library embeds without the programs"),
    "client/cli": (["client/load/"], "voxelize does not depend on the load generator"),
}
SOURCE = re.compile(r"\.(cc|h|hpp|cpp)$")
INCLUDE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]')


def folder_rules(relative):
    parts = relative.parts[:-1]
    for depth in range(len(parts), 0, -1):
        folder = "/".join(parts[:depth])
        if folder in RULES:
            yield folder, RULES[folder]


def main(argv):
    if len(argv) != 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    root = pathlib.Path(argv[1])
    broken = 0
    checked = 0
    for folder in sorted({f.split("/")[0] for f in RULES}):
        for path in sorted((root / folder).rglob("*")):
            if not SOURCE.search(path.name):
                continue
            relative = path.relative_to(root)
            checked += 1
            for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                match = INCLUDE.match(line)
                if not match:
                    continue
                included = match.group(1)
                for folder_name, (forbidden, why) in folder_rules(relative):
                    if any(included.startswith(p) for p in forbidden):
                        print(f"{relative}:{number}: includes {included}: {folder_name}/: {why}")
                        broken += 1
    if checked == 0:
        print(f"no source files under {root}", file=sys.stderr)
        return 2
    print(f"include rules: {checked} files checked, {broken} broken")
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
