"""Channels: the walls, clamps and reference state of the elastica's vessel (issue 8).

Built in: :class:`CircularChannel` (the paper's), :class:`EllipticChannel`, :class:`CentrelineChannel`
(a centreline and a half-width profile, from callables, an arc with a narrowing, sampled points, or
arcs and straight lines: :meth:`CentrelineChannel.from_segments`) and :class:`ParametricChannel` (a
user's own walls). The walls are named by their side of the running direction A -> B,
``Wall.LEFT`` and ``Wall.RIGHT`` (the same members as ``Wall.OUTER`` and ``Wall.INNER``, the names
of the paper's circle). :func:`load_channel` reads a TOML file::

    kind = "elliptic"
    psi_deg = 150
    eta = 0.8
    aspect = 1.1
"""

from __future__ import annotations

import os

from ..files.datafile import DataFileError, read_toml
from .base import Channel, ChannelError, ClampPose, channel_from_dict
from .circular import CircularChannel
from .curves import CentrelineChannel, CurveChannel, EllipticChannel, ParametricChannel
from .reference import CentrelineReference, ClampedCurve
from .segments import SegmentPath, SegmentWall
from .walls import ArcWall, CurveWall, Wall, WallCurve, WallGeometry

__all__ = [
    "ArcWall",
    "CentrelineChannel",
    "CentrelineReference",
    "ClampedCurve",
    "Channel",
    "ChannelError",
    "CircularChannel",
    "ClampPose",
    "CurveChannel",
    "CurveWall",
    "EllipticChannel",
    "ParametricChannel",
    "SegmentPath",
    "SegmentWall",
    "Wall",
    "WallCurve",
    "WallGeometry",
    "channel_from_dict",
    "load_channel",
    "MAX_CHANNEL_FILE_BYTES",
]


#: largest channel file read [bytes] (a centreline of the most points a description may have,
#: :data:`~elastica_nlp.channels.fields.MAX_ROWS`, takes about 0.5 MB)
MAX_CHANNEL_FILE_BYTES = 4 * 2**20


def load_channel(path: str | os.PathLike) -> Channel:
    """Read a channel from a TOML file (``kind`` = circular, elliptic or centreline; docs/guide.md,
    "Channels").

    The file is data (:mod:`elastica_nlp.files.datafile`): at most :data:`MAX_CHANNEL_FILE_BYTES`, strict
    TOML (integers of at most 20 digits, nesting at most 32 deep), its values checked for their
    types and shapes (:mod:`elastica_nlp.channels.fields`) before the channel is built.

    Raises
    ------
    ChannelError
        One line naming the file and what is wrong with it (the key, or the line and column of
        a TOML syntax error); nothing is written.
    """
    try:
        data = read_toml(path, "channel file", max_bytes=MAX_CHANNEL_FILE_BYTES)
    except DataFileError as exc:
        raise ChannelError(str(exc)) from None
    try:
        return channel_from_dict(data)
    except ValueError as exc:
        # a constructor's message (scipy's can run over several lines) on the file's line
        raise ChannelError(f"channel file {os.fspath(path)!r}: {' '.join(str(exc).split())}") from None
