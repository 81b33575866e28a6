"""The transition file format between actors and the learner (one MCAP file per episode).

See :mod:`adp.transport.schema` for the layout, :mod:`adp.transport.writer` for the actor side
and :mod:`adp.transport.reader` for the learner and dashboard side.
"""

from adp.transport.reader import Episode, read_episode, read_info, verify_file
from adp.transport.schema import SCHEMA_VERSION, EpisodeInfo
from adp.transport.writer import EpisodeWriter

__all__ = [
    "SCHEMA_VERSION",
    "Episode",
    "EpisodeInfo",
    "EpisodeWriter",
    "read_episode",
    "read_info",
    "verify_file",
]
