"""The closed-loop road simulation of :mod:`uadlib.road` (see docs/road.md): ``scenarios`` (the road
and its moving obstacles), ``perception`` (the stereo-detection stand-in), ``loop`` (tracker, planner
and MPC driving the kinematic bicycle), ``metrics`` (collision geometry, statistics) and ``plots``."""
