"""Channels: the walls, clamps and reference state of the elastica's vessel (issue 8).

Built in: :class:`CircularChannel` (the paper's), :class:`EllipticChannel`, :class:`CentrelineChannel`
(a centreline and a half-width profile, from callables, an arc with a narrowing, or sampled
points) and :class:`ParametricChannel` (a user's own walls). :func:`load_channel` reads a TOML file::

    kind = "elliptic"
    psi_deg = 150
    eta = 0.8
    aspect = 1.1
"""

from __future__ import annotations

import os
import sys

from .base import Channel, ChannelError, ClampPose, channel_from_dict
from .circular import CircularChannel
from .curves import CentrelineChannel, CurveChannel, EllipticChannel, ParametricChannel
from .walls import ArcWall, CurveWall, Wall, WallCurve, WallGeometry

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "ArcWall",
    "CentrelineChannel",
    "Channel",
    "ChannelError",
    "CircularChannel",
    "ClampPose",
    "CurveChannel",
    "CurveWall",
    "EllipticChannel",
    "ParametricChannel",
    "Wall",
    "WallCurve",
    "WallGeometry",
    "channel_from_dict",
    "load_channel",
]


def load_channel(path: str | os.PathLike) -> Channel:
    """Read a channel from a TOML file (``kind`` = circular, elliptic or centreline; docs/guide.md,
    "Channels")."""
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise ChannelError(f"channel file {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ChannelError(f"channel file {str(path)!r} is not valid TOML: {exc}") from None
    try:
        return channel_from_dict(data)
    except ValueError as exc:
        raise ChannelError(f"channel file {str(path)!r}: {exc}") from None
