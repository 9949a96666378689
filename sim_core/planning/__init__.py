"""Reference well paths in {I} (x north, y east, z down; m) and the reference for the controllers.

Builders (SPEC §6, thesis §6.4): `spline_path` (cubic spline), `circle_path_from_kickoff`
(vertical/straight lead-in then the circumcircle of the three targets). `build_path(method, …)`
dispatches through the registry `PATH_BUILDERS`; another module adds a method with
`register_path_builder("nmpc", fn)` where fn(kickoff_i, targets_i, samples=501, **kw) returns a
`ReferencePath`. `nmpc_path` (one optimal-control solve over the directional section) is there
as "nmpc".
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from sim_core.model import bent_angle_for_dls, dls_for_bent_angle
from sim_core.planning.angle_reference import tool_face_reference
from sim_core.planning.circle import (
    Circle,
    circle_path,
    circle_path_from_kickoff,
    circle_through,
)
from sim_core.planning.nmpc_path import nmpc_path
from sim_core.planning.path import ReferencePath
from sim_core.planning.spline import spline_path
from sim_core.planning.tracker import ReferenceTracker, TrackPoint

PathBuilder = Callable[..., ReferencePath]

#: method name → builder(kickoff_i, targets_i, samples=501, **kw) -> ReferencePath.
PATH_BUILDERS: dict[str, PathBuilder] = {
    "spline": spline_path,
    "circle": circle_path_from_kickoff,
    "nmpc": nmpc_path,
}


def register_path_builder(name: str, builder: PathBuilder, replace: bool = False) -> None:
    """Add `builder` to PATH_BUILDERS under `name` (ValueError if taken, unless `replace`)."""
    if name in PATH_BUILDERS and not replace:
        raise ValueError(f"path method {name!r} is already registered")
    PATH_BUILDERS[name] = builder


def build_path(
    method: str,
    kickoff_i: np.ndarray,
    targets_i: np.ndarray,
    samples: int = 501,
    **kw: Any,
) -> ReferencePath:
    """Reference path by `method` (a key of PATH_BUILDERS) from the kick-off through the targets.

    kickoff_i: (3,), targets_i: (n, 3), in {I}, m. Extra keywords go to the builder.
    """
    try:
        builder = PATH_BUILDERS[method]
    except KeyError:
        allowed = ", ".join(sorted(PATH_BUILDERS))
        raise ValueError(f"unknown path method {method!r}; allowed: {allowed}") from None
    return builder(kickoff_i, targets_i, samples=samples, **kw)


__all__ = [
    "PATH_BUILDERS",
    "Circle",
    "PathBuilder",
    "ReferencePath",
    "ReferenceTracker",
    "TrackPoint",
    "bent_angle_for_dls",
    "build_path",
    "circle_path",
    "circle_path_from_kickoff",
    "circle_through",
    "dls_for_bent_angle",
    "register_path_builder",
    "spline_path",
    "tool_face_reference",
]
