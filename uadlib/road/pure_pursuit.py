"""Pure-pursuit path tracking (the geometric tracker paper 002 pairs with MPC).

The rear axle aims at the goal point g on the path a look-ahead distance l_d away and steers onto
the circular arc through g tangent to its heading: with α the angle between the heading and the line
to g, that arc has curvature κ = 2 sin α / l_d, so the front-wheel angle is δ = atan(2 L sin α / l_d).
The look-ahead grows with speed, l_d = clip(l_0 + k_v·v, l_min, l_max): short at low speed for tight
tracking, long at high speed to damp the lateral response.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uadlib.road.bicycle import BicycleParams
from uadlib.road.path import ReferencePath


@dataclass(frozen=True)
class PurePursuitConfig:
    """Look-ahead law l_d = clip(base + gain·v, min_lookahead, max_lookahead), metres."""

    base: float = 4.0
    gain: float = 0.8
    min_lookahead: float = 3.0
    max_lookahead: float = 40.0

    def __post_init__(self) -> None:
        if not 0 < self.min_lookahead <= self.max_lookahead:
            raise ValueError("PurePursuitConfig needs 0 < min_lookahead <= max_lookahead")
        if self.gain < 0:
            raise ValueError(f"PurePursuitConfig.gain must be non-negative, got {self.gain}")


class PurePursuit:
    """Pure-pursuit steering (paper 002's local-planning tracker), δ = atan(2 L sin α / l_d), for a
    rear-axle referenced bicycle."""

    def __init__(self, params: BicycleParams | None = None, config: PurePursuitConfig | None = None) -> None:
        self.params = params or BicycleParams()
        self.config = config or PurePursuitConfig()

    def lookahead(self, speed: float) -> float:
        c = self.config
        return float(np.clip(c.base + c.gain * max(speed, 0.0), c.min_lookahead, c.max_lookahead))

    def steer(self, state: np.ndarray, path: ReferencePath) -> tuple[float, np.ndarray]:
        """(δ, goal point) for state (x, y, ψ, v); δ is saturated at the steering limit."""
        x, y, psi, v = (float(s) for s in state)
        ld = self.lookahead(v)
        s0, _, _ = path.project(np.array([x, y]))
        goal = path.lookahead_point(np.array([x, y]), ld, s0)
        alpha = np.arctan2(goal[1] - y, goal[0] - x) - psi
        # The arc's chord is the actual distance to the goal (l_d unless the path is out of reach).
        chord = max(float(np.hypot(goal[0] - x, goal[1] - y)), 1e-6)
        delta = np.arctan2(2.0 * self.params.wheelbase * np.sin(alpha), chord)
        return float(np.clip(delta, -self.params.max_steer, self.params.max_steer)), goal
