"""The voxel-mapping mission of :mod:`uadlib.mapping` (see docs/mapping.md): ``world`` (the buildings,
the stereo camera and the radar), ``loop`` (the mission: detect, map, avoid, fly) and ``plots``."""
