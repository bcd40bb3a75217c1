"""The drone-pursuit world of paper 001 (see docs/sim-pursuit.md): a target quad-rotor flying smooth
random manoeuvres over the obstacle world's scenery, seen by a follower's camera.

``world`` (the world and its camera), ``target`` (the target drone's model and renderer), ``motion``
(the scripted manoeuvres and the commanded follower) and ``sequences`` (recorded pursuits on disk).
"""

from uadlib.worlds.pursuit.sequences import (
    PursuitSequence,
    load_sequences,
    make_pursuit_sequence,
    read_sequence,
    write_sequence,
    write_sequences,
)
from uadlib.worlds.pursuit.world import PursuitWorld

__all__ = [
    "PursuitSequence",
    "PursuitWorld",
    "load_sequences",
    "make_pursuit_sequence",
    "read_sequence",
    "write_sequence",
    "write_sequences",
]
