"""The follower's controls from the action-decision tracker's actions (paper 001, Sec. 2.3).

The paper computes the controls of the detector-based tracker by visual servoing (Eqs. 4-7,
:mod:`uadlib.track.servo`) and says of the reinforcement-learning tracker: "these controls are
predicted from the set of generated actions". Its Fig. 9 names the moves that way too: a box moved
left is a move left, and two downscales are "two moves forward". This module is that path:

| box action (:mod:`uadlib.track.actions`) | control | step |
|---|---|---|
| ``left`` / ``left2``, ``right`` / ``right2`` | ``left``, ``right`` | 1 / 2 |
| ``up`` / ``up2``, ``down`` / ``down2`` | ``up``, ``down`` | 1 / 2 |
| ``scale_down`` (the target shrank: it is farther) | ``forward`` | 1 |
| ``scale_up`` (the target grew: it is nearer) | ``backward`` | 1 |
| ``wider``, ``taller``, ``stop`` | none | 0 |

A frame's actions are summed per axis (left/right, up/down, forward/backward), so ``left, left,
right`` is one step left and ``left, right`` none. Each axis with a non-zero sum gives its control,
at the full speed of :class:`~uadlib.track.servo.ServoConfig` (the paper's controls are discrete),
through the servo's rate limits. No actions, or no box, is ``hover``. :class:`ActionControl` is this
path with the servo's interface; :func:`make_controller` builds it or the servo, as
``ServoConfig.control`` says.

The aspect changes map to nothing because a quad-rotor's silhouette widens and narrows as it banks
and yaws, which says nothing about its distance. Unlike the servo, this path reacts to the target's
motion in the image from frame to frame, not to its offset from the image centre: a target that sits
still off-centre gets no control. A re-detection jump of the tracker is not an action either.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uadlib.track.actions import ACTIONS
from uadlib.track.servo import Command, ServoConfig, VisualServo, action_velocity, box_size, rate_limit, servo_errors

# per box action: steps on (u: + right, v: + down, s: + forward)
ACTION_CONTROLS: dict[str, tuple[int, int, int]] = {
    "left": (-1, 0, 0),
    "right": (1, 0, 0),
    "up": (0, -1, 0),
    "down": (0, 1, 0),
    "left2": (-2, 0, 0),
    "right2": (2, 0, 0),
    "up2": (0, -2, 0),
    "down2": (0, 2, 0),
    "scale_up": (0, 0, -1),
    "scale_down": (0, 0, 1),
    "wider": (0, 0, 0),
    "taller": (0, 0, 0),
    "stop": (0, 0, 0),
}
_NEGATIVE, _POSITIVE = ("left", "up", "backward"), ("right", "down", "forward")


def _action_name(action: Any) -> str:
    if isinstance(action, str):
        if action not in ACTION_CONTROLS:
            raise ValueError(f"unknown box action {action!r}; expected one of {', '.join(ACTIONS)}")
        return action
    index = int(action)
    if not 0 <= index < len(ACTIONS):
        raise ValueError(f"box action id {index} out of range 0..{len(ACTIONS) - 1}")
    return ACTIONS[index]


def action_steps(actions) -> np.ndarray:
    """(3,) int: a frame's box actions (names or ids of ``ACTIONS``) summed per axis (right, down, forward)."""
    total = np.zeros(3, np.int64)
    for a in actions:
        total += ACTION_CONTROLS[_action_name(a)]
    return total


def controls_from_actions(actions) -> tuple[str, ...]:
    """The controls (names of ``SERVO_ACTIONS``) a frame's box actions ask for; () is hover."""
    steps = action_steps(actions)
    return tuple((_POSITIVE if s > 0 else _NEGATIVE)[axis] for axis, s in enumerate(steps) if s)


def action_command(
    actions, config: ServoConfig | None = None, previous=None, box_xyxy=None, image_size=None, reference_size=None
) -> Command:
    """The :class:`Command` of one frame from its box actions: full-speed controls, then the servo's rate limits.

    ``box_xyxy`` (with ``image_size`` and ``reference_size``) only fills the command's ``errors``
    (eu, ev, es), for the record; it does not choose the controls.
    """
    config = config or ServoConfig()
    controls = controls_from_actions(actions)
    request = sum((action_velocity(c, config) for c in controls), np.zeros(4))
    prev = previous.velocity() if isinstance(previous, Command) else previous
    v = rate_limit(request, None if prev is None else np.asarray(prev, np.float64), config)
    e = np.zeros(3)
    if box_xyxy is not None and image_size is not None and reference_size:
        e = servo_errors(box_xyxy, image_size, float(reference_size))
    name = "+".join(controls) or "hover"
    return Command(name, float(v[0]), float(v[1]), float(v[2]), float(v[3]), (float(e[0]), float(e[1]), float(e[2])))


class ActionControl:
    """The actions path with the servo's interface (``reset``, ``__call__(box, image_size)``, ``config``,
    ``reference_size``): each call reads ``tracker.last_actions``, the moves of the frame just tracked."""

    def __init__(self, tracker: Any, config: ServoConfig | None = None, reference_size: float | None = None):
        if not hasattr(tracker, "last_actions"):
            raise ValueError(f"control 'actions' needs the action-decision tracker, got {type(tracker).__name__}")
        self.tracker = tracker
        self.config = config or ServoConfig()
        self.reference_size = reference_size
        self.previous: Command | None = None

    def reset(self, box_xyxy=None, reference_size: float | None = None) -> None:
        """Forget the previous command; take the reference size (for the recorded errors) from the box or given."""
        self.previous = None
        self.reference_size = reference_size
        if reference_size is None and box_xyxy is not None:
            self.reference_size = box_size(box_xyxy)

    def __call__(self, box_xyxy, image_size: tuple[int, int]) -> Command:
        if self.reference_size is None and box_xyxy is not None:
            self.reference_size = box_size(box_xyxy)
        # a lost target gets hover, as from the servo, whatever the tracker tried
        actions = () if box_xyxy is None else tuple(self.tracker.last_actions)
        ref = self.reference_size or None
        self.previous = action_command(actions, self.config, self.previous, box_xyxy, image_size, ref)
        return self.previous


def make_controller(
    tracker: Any, config: ServoConfig | None = None, reference_size: float | None = None
) -> VisualServo | ActionControl:
    """The per-frame controller of a tracking run, as ``config.control`` says: ``"servo"`` (Eqs. 4-7 on
    the box, :class:`VisualServo`) or ``"actions"`` (the action-decision tracker's moves, :class:`ActionControl`)."""
    config = config or ServoConfig()
    if config.control == "actions":
        return ActionControl(tracker, config, reference_size)
    return VisualServo(config, reference_size)
