"""The 3-D obstacle world of the avoidance simulator (paper 000): poles, trees, persons, cars and walls
on flat ground, seen by an ideal rectified stereo camera on a UAV. See docs/sim-obstacles.md.

``rig`` (the stereo rig and the camera pose), ``catalogue`` (the obstacle record, its primitives and
the per-kind factories), ``scene`` (random obstacles and environments), ``render`` (the ray caster
and shader), with ``geometry`` (ray-primitive intersection) and ``textures`` (materials, sky, light).
"""

from uadlib.worlds.obstacles.catalogue import KINDS, Obstacle, car, person, pole, tree, wall
from uadlib.worlds.obstacles.render import (
    CameraView,
    StereoFrame,
    instance_boxes,
    render_geometry,
    render_stereo,
    render_view,
)
from uadlib.worlds.obstacles.rig import Pose, StereoRig, project
from uadlib.worlds.obstacles.scene import Environment, random_environment, random_obstacle, random_obstacles

__all__ = [
    "KINDS",
    "CameraView",
    "Environment",
    "Obstacle",
    "Pose",
    "StereoFrame",
    "StereoRig",
    "car",
    "instance_boxes",
    "person",
    "pole",
    "project",
    "random_environment",
    "random_obstacle",
    "random_obstacles",
    "render_geometry",
    "render_stereo",
    "render_view",
    "tree",
    "wall",
]
