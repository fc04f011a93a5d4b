"""VoxelizeOptions from Python arguments, with the voxelize command's names for the enums."""

from collections.abc import Sequence

from ._proto import pb

MODES = {"solid": pb.MODE_SOLID, "surface": pb.MODE_SURFACE,
         "solid+surface": pb.MODE_SOLID_AND_SURFACE}
METHODS = {"grouped": pb.METHOD_GROUPED, "traditional": pb.METHOD_TRADITIONAL,
           "x": pb.METHOD_AXIS_X, "y": pb.METHOD_AXIS_Y, "z": pb.METHOD_AXIS_Z}
VOTES = {"winding": pb.VOTE_WINDING, "leak-aware": pb.VOTE_LEAK_AWARE, "plain": pb.VOTE_PLAIN}
GROUPINGS = {"adaptive": pb.GROUPING_ADAPTIVE, "components": pb.GROUPING_COMPONENTS}

Bounds = tuple[Sequence[float], Sequence[float]]


def _choice(kind: str, table: dict[str, int], name: str) -> int:
    try:
        return table[name]
    except KeyError:
        raise ValueError(f"unknown {kind} {name!r}; one of: {', '.join(table)}") from None


def make_options(*, resolution: int | None = None, voxel_size: float | None = None,
                 bounds: Bounds | None = None, padding: int = 0, mode: str = "solid",
                 method: str = "grouped", vote: str = "leak-aware", grouping: str = "adaptive",
                 cubic: bool = False, batching: bool = True,
                 label: str = "") -> pb.VoxelizeOptions:
    """The request's options. Exactly one of ``resolution`` (voxels along the box's longest
    side) and ``voxel_size`` (mesh units) is given, else ValueError. ``bounds`` is
    ((x0, y0, z0), (x1, y1, z1)). Values are not range-checked here: the server checks them and
    answers INVALID_ARGUMENT naming the field, so its limits live in one place."""
    if (resolution is None) == (voxel_size is None):
        raise ValueError("give exactly one of resolution and voxel_size")
    options = pb.VoxelizeOptions(
        padding=padding, mode=_choice("mode", MODES, mode),
        method=_choice("method", METHODS, method), vote=_choice("vote", VOTES, vote),
        grouping=_choice("grouping", GROUPINGS, grouping), cubic=cubic,
        disable_batching=not batching, label=label)
    if resolution is not None:
        options.resolution = resolution
    else:
        options.voxel_size = voxel_size
    if bounds is not None:
        low, high = bounds
        if len(low) != 3 or len(high) != 3:
            raise ValueError("bounds is ((x0, y0, z0), (x1, y1, z1))")
        options.bounds.min.x, options.bounds.min.y, options.bounds.min.z = map(float, low)
        options.bounds.max.x, options.bounds.max.y, options.bounds.max.z = map(float, high)
    return options
