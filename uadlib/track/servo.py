"""Visual servoing of the pursuit (paper 001, Sec. 2.3, Eqs. 4-7): the high-level commands of each frame.

The errors, in image coordinates (u right, v down) of a W x H frame:

- Eqs. 4-6: ``E(t) = s(t) - s*(t)`` with ``s(t) = (u_c + Du, v_c + Dv)`` the target's box centre and
  ``s*(t) = (u_c, v_c)`` the image centre, so ``E = (Du, Dv)``. They are used normalised,
  ``eu = Du / (W / 2)`` and ``ev = Dv / (H / 2)``, so one dead-band means the same on both axes.
- The forward motion (the text after Eq. 7): the box size against a reference size taken at
  initialisation, ``es = ln(size / reference)`` with ``size = sqrt(w h)``; negative when the target is
  smaller (farther) than the reference.

Eq. 7, ``argmin E(t)`` over the command set ``S_c = {hover, left, right, up, down, forward,
backward}``: each command is given the change it makes to the error within one control period
(``right`` lowers ``eu`` by ``step_u``, ``forward`` raises ``es`` by ``step_s`` ...), and the command
whose predicted error has the smallest weighted squared norm wins. Errors inside their dead-band
count as zero, so a target near the centre at about the reference size gives ``hover`` (it is first
in the set and wins ties).

Choices the paper leaves open, and what this module takes (all in :class:`ServoConfig`;
docs/tracking.md has the table):

- One command per frame or one per axis: ``mode="per_axis"`` (default) minimises over the
  combinations of at most one command per axis, which, the objective being a sum over the axes, is
  the argmin on each axis; ``mode="single"`` picks one of the seven.
- What ``left``/``right`` do: ``lateral="yaw"`` (default) turns, which centres a far target as fast
  as a near one; ``"strafe"`` moves sideways, which shifts a target at 12 m a twelfth as many pixels
  as one at 1 m.
- The speed of a command: ``proportional=True`` scales the full speed by the dead-banded error
  (full at ``saturate_*``); full-speed steps overshoot.
- The size measure (``sqrt(w h)``, insensitive to the aspect changes of a turning drone), the
  normalisation, the log-ratio size error and its dead-band (the paper: "a defined tolerance").
- Rate limits: the change of each velocity component per command is bounded (``max_accel`` in
  m/s^2, ``max_yaw_accel`` in rad/s^2, over ``dt``), as an on-board controller smooths steps.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

SERVO_ACTIONS = ("hover", "left", "right", "up", "down", "forward", "backward")

# Predicted change of (eu, ev, es) per command, in units of the config's steps (Eq. 7's candidates).
_EFFECT = np.array(
    [[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
    np.float64,
)


@dataclass(frozen=True)
class Command:
    """A high-level command and the velocity request the follower's controller receives.

    Velocities in the camera's frame: ``vx`` right, ``vy`` down, ``vz`` forward (m/s) and
    ``yaw_rate`` (rad/s, positive turns right). ``errors`` are (eu, ev, es) that chose it.
    """

    action: str = "hover"
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    yaw_rate: float = 0.0
    errors: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def velocity(self) -> np.ndarray:
        """(4,) vx, vy, vz, yaw_rate."""
        return np.array([self.vx, self.vy, self.vz, self.yaw_rate], np.float64)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["errors"] = [round(float(v), 5) for v in self.errors]
        return {k: (round(float(v), 5) if isinstance(v, float) else v) for k, v in d.items()}


@dataclass(frozen=True)
class ServoConfig:
    """Settings of :func:`visual_servo_command`.

    Attributes:
        mode: ``"per_axis"`` (default): Eq. 7's argmin over the combinations of one command per axis
            (left/right, up/down, forward/backward, each or none), which, the cost being a sum over
            the axes, is the argmin on each axis alone; ``"single"``: one command of the seven per frame.
        proportional: scale each chosen command's speed with its dead-banded error, reaching the full
            speed at ``saturate_*`` (else every command asks for its full speed).
        deadband_u, deadband_v: normalised centre errors up to these count as centred.
        deadband_s: log size ratio up to this counts as at the reference size (0.2: about +-20 %).
        saturate_u, saturate_v, saturate_s: dead-banded errors at which a proportional command is at
            full speed.
        step_u, step_v, step_s: the error change one command is expected to make (Eq. 7's model).
        weight_u, weight_v, weight_s: weights of the three errors in the minimised norm (in
            ``"single"`` mode they set which error is served first).
        lateral: ``"yaw"`` (left/right turn) or ``"strafe"`` (left/right move sideways).
        yaw_rate: rad/s of a full left/right turn.
        lateral_speed, vertical_speed, forward_speed, backward_speed: m/s of the full moves.
        max_accel: bound on the change of vx, vy, vz per second (m/s^2); None: no limit.
        max_yaw_accel: bound on the change of the yaw rate per second (rad/s^2); None: no limit.
        dt: seconds between commands (the frame period).
        control: where a tracking run's commands come from: ``"servo"`` (Eqs. 4-7 on the box, this
            module) or ``"actions"`` (the action-decision tracker's moves, the paper's path for that
            tracker; :func:`uadlib.track.controls.make_controller` builds either). The speeds and rate
            limits above serve both.
    """

    mode: str = "per_axis"
    proportional: bool = True
    deadband_u: float = 0.05
    deadband_v: float = 0.05
    deadband_s: float = 0.2
    saturate_u: float = 0.2
    saturate_v: float = 0.2
    saturate_s: float = 1.0
    step_u: float = 0.1
    step_v: float = 0.1
    step_s: float = 0.1
    weight_u: float = 1.0
    weight_v: float = 1.0
    weight_s: float = 1.0
    lateral: str = "yaw"
    yaw_rate: float = 2.0
    lateral_speed: float = 4.0
    vertical_speed: float = 4.0
    forward_speed: float = 3.0
    backward_speed: float = 3.0
    max_accel: float | None = 30.0
    max_yaw_accel: float | None = 15.0
    dt: float = 1 / 30
    control: str = "servo"

    def __post_init__(self) -> None:
        if self.control not in ("servo", "actions"):
            raise ValueError(f"ServoConfig.control must be 'servo' or 'actions', got {self.control!r}")
        if self.mode not in ("per_axis", "single"):
            raise ValueError(f"ServoConfig.mode must be 'per_axis' or 'single', got {self.mode!r}")
        if self.lateral not in ("yaw", "strafe"):
            raise ValueError(f"ServoConfig.lateral must be 'yaw' or 'strafe', got {self.lateral!r}")
        for name in ("deadband_u", "deadband_v", "deadband_s", "weight_u", "weight_v", "weight_s"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ValueError(f"ServoConfig.{name} must be finite and >= 0, got {getattr(self, name)}")
        positive = ("step_u", "step_v", "step_s", "dt", "yaw_rate", "lateral_speed", "vertical_speed")
        for name in (*positive, "saturate_u", "saturate_v", "saturate_s", "forward_speed", "backward_speed"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ValueError(f"ServoConfig.{name} must be > 0, got {getattr(self, name)}")
        for name in ("max_accel", "max_yaw_accel"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"ServoConfig.{name} must be > 0 or None, got {value}")


def box_size(xyxy) -> float:
    """sqrt(w h) of an xyxy box (px): the size compared with the reference."""
    b = np.asarray(xyxy, np.float64).reshape(4)
    return float(np.sqrt(max(b[2] - b[0], 0.0) * max(b[3] - b[1], 0.0)))


def servo_errors(box_xyxy, image_size: tuple[int, int], reference_size: float) -> np.ndarray:
    """(3,) eu = Du / (W/2), ev = Dv / (H/2), es = ln(size / reference) of a box in a W x H image."""
    b = np.asarray(box_xyxy, np.float64).reshape(4)
    w, h = float(image_size[0]), float(image_size[1])
    du = (b[0] + b[2]) / 2 - w / 2  # Eqs. 4-6: E = s - s* = (Du, Dv)
    dv = (b[1] + b[3]) / 2 - h / 2
    size = max(box_size(b), 1e-6)
    return np.array([du / (w / 2), dv / (h / 2), np.log(size / float(reference_size))])


def _deadzone(e: np.ndarray, band: np.ndarray) -> np.ndarray:
    return np.sign(e) * np.maximum(np.abs(e) - band, 0.0)


def _arrays(config: ServoConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    c = config
    return (
        np.array([c.step_u, c.step_v, c.step_s]),
        np.array([c.deadband_u, c.deadband_v, c.deadband_s]),
        np.array([c.weight_u, c.weight_v, c.weight_s]),
    )


def command_costs(errors, config: ServoConfig) -> np.ndarray:
    """(7,) Eq. 7's objective for each command of SERVO_ACTIONS: the weighted squared norm of the
    dead-banded error predicted after it."""
    steps, band, weight = _arrays(config)
    predicted = np.asarray(errors, np.float64)[None, :] + _EFFECT * steps  # (7, 3)
    return (_deadzone(predicted, band) ** 2 * weight).sum(1)


def choose_action(errors, config: ServoConfig) -> str:
    """Eq. 7 over the seven commands: the one with the smallest predicted error (hover wins ties)."""
    return SERVO_ACTIONS[int(np.argmin(command_costs(errors, config)))]  # argmin returns the first minimum


def choose_actions(errors, config: ServoConfig) -> tuple[str, ...]:
    """Eq. 7 over the combinations of at most one command per axis: the commands chosen (none: hover).

    The objective is a sum over the axes, so the combination that minimises it takes on each axis the
    command (or none) that minimises that axis's term; ties keep the axis still.
    """
    if config.mode == "single":
        action = choose_action(errors, config)
        return () if action == "hover" else (action,)
    steps, band, weight = _arrays(config)
    e = np.asarray(errors, np.float64)
    moves = np.array([0.0, 1.0, -1.0])  # none, the command that raises the error, the one that lowers it
    cost = _deadzone(e[None, :] + moves[:, None] * steps[None, :], band) ** 2 * weight  # (3 moves, 3 axes)
    pick = np.argmin(cost, axis=0)
    raise_, lower = ("left", "up", "forward"), ("right", "down", "backward")  # as _EFFECT's signs
    return tuple((raise_ if k == 1 else lower)[axis] for axis, k in enumerate(pick) if k)


_AXIS = {"left": 0, "right": 0, "up": 1, "down": 1, "forward": 2, "backward": 2}


def action_velocity(action: str, config: ServoConfig, errors=None) -> np.ndarray:
    """(4,) vx, vy, vz, yaw_rate requested by one high-level command.

    With ``config.proportional`` and ``errors`` given, the speed is the full one times the command's
    dead-banded error over ``saturate_*`` (at most 1).
    """
    c = config
    v = np.zeros(4)
    if action in ("left", "right"):
        sign = 1.0 if action == "right" else -1.0
        if c.lateral == "yaw":
            v[3] = sign * c.yaw_rate
        else:
            v[0] = sign * c.lateral_speed
    elif action in ("up", "down"):
        v[1] = (1.0 if action == "down" else -1.0) * c.vertical_speed
    elif action == "forward":
        v[2] = c.forward_speed
    elif action == "backward":
        v[2] = -c.backward_speed
    elif action != "hover":
        raise ValueError(f"unknown action {action!r}; expected one of {', '.join(SERVO_ACTIONS)}")
    if c.proportional and errors is not None and action != "hover":
        axis = _AXIS[action]
        _, band, _ = _arrays(c)
        saturate = (c.saturate_u, c.saturate_v, c.saturate_s)[axis]
        v *= min(1.0, abs(float(_deadzone(np.asarray(errors, np.float64), band)[axis])) / saturate)
    return v


def rate_limit(request: np.ndarray, previous: np.ndarray | None, config: ServoConfig) -> np.ndarray:
    """Bound the change from ``previous`` (4,) to ``request`` (4,) by the config's accelerations over dt."""
    if previous is None:
        previous = np.zeros(4)
    inf = np.inf
    lin = inf if config.max_accel is None else config.max_accel * config.dt
    ang = inf if config.max_yaw_accel is None else config.max_yaw_accel * config.dt
    limit = np.array([lin, lin, lin, ang])
    return previous + np.clip(request - previous, -limit, limit)


def visual_servo_command(
    box_xyxy, image_size: tuple[int, int], reference_size, config: ServoConfig | None = None, previous=None
) -> Command:
    """The command for one frame: Eqs. 4-7 on ``box_xyxy`` (None: the target is not seen -> hover).

    Args:
        box_xyxy: the tracked box in frame pixels, or None.
        image_size: (width, height) of the frame.
        reference_size: the box size sqrt(w h) taken at initialisation (a number), or a reference
            box (4,) xyxy whose size is taken.
        config: dead-bands, steps, speeds and rate limits.
        previous: the previous :class:`Command` (or its (4,) velocity), for the rate limits; None
            starts from rest.
    """
    config = config or ServoConfig()
    ref = float(reference_size) if np.ndim(reference_size) == 0 else box_size(reference_size)
    if not ref > 0:
        raise ValueError(f"reference_size must be > 0 px, got {reference_size}")
    errors = np.zeros(3) if box_xyxy is None else servo_errors(box_xyxy, image_size, ref)
    actions = () if box_xyxy is None else choose_actions(errors, config)
    request = sum((action_velocity(a, config, errors) for a in actions), np.zeros(4))
    prev = previous.velocity() if isinstance(previous, Command) else previous
    v = rate_limit(request, None if prev is None else np.asarray(prev, np.float64), config)
    name = "+".join(actions) or "hover"
    return Command(
        name, float(v[0]), float(v[1]), float(v[2]), float(v[3]), (float(errors[0]), float(errors[1]), float(errors[2]))
    )


class VisualServo:
    """The servo with its state: the reference size (from the first box) and the previous command."""

    def __init__(self, config: ServoConfig | None = None, reference_size: float | None = None):
        self.config = config or ServoConfig()
        if self.config.control != "servo":  # the actions path needs the tracker: make_controller builds it
            raise ValueError(
                f"ServoConfig.control {self.config.control!r} is not the visual servo; "
                "build the controller with uadlib.track.controls.make_controller"
            )
        self.reference_size = reference_size
        self.previous: Command | None = None

    def reset(self, box_xyxy=None, reference_size: float | None = None) -> None:
        """Forget the previous command; take the reference size from ``reference_size`` or the box."""
        self.previous = None
        self.reference_size = reference_size
        if reference_size is None and box_xyxy is not None:
            self.reference_size = box_size(box_xyxy)

    def __call__(self, box_xyxy, image_size: tuple[int, int]) -> Command:
        if self.reference_size is None and box_xyxy is not None:
            self.reference_size = box_size(box_xyxy)  # initialisation: the first box seen
        ref = self.reference_size if self.reference_size else 1.0
        self.previous = visual_servo_command(box_xyxy, image_size, ref, self.config, self.previous)
        return self.previous
