"""The obstacle world's ideal rig as the stereo package's calibration record.

The rig itself (:class:`uadlib.worlds.obstacles.StereoRig`) lives in the worlds, which import no
application; this is where it meets :mod:`uadlib.stereo`.
"""

from __future__ import annotations

import numpy as np

from uadlib.stereo.calibration import StereoCalibration
from uadlib.worlds.obstacles.rig import StereoRig


def rig_calibration(rig: StereoRig) -> StereoCalibration:
    """``rig`` as a rectified :class:`uadlib.stereo.StereoCalibration`: no distortion, identity
    rectification, ``X_right = X_left - (B, 0, 0)``, and P1, P2, Q as ``cv2.stereoRectify`` writes them."""
    K = rig.K
    B = float(rig.baseline_m)
    P1 = np.hstack([K, np.zeros((3, 1))])
    P2 = P1.copy()
    P2[0, 3] = -rig.fx * B
    Q = np.array(
        [
            [1.0, 0.0, 0.0, -rig.cx],
            [0.0, 1.0, 0.0, -rig.cy],
            [0.0, 0.0, 0.0, rig.fx],
            [0.0, 0.0, 1.0 / B, 0.0],
        ]
    )
    return StereoCalibration(
        image_size=(int(rig.width), int(rig.height)),
        K1=K,
        D1=np.zeros(5),
        K2=K.copy(),
        D2=np.zeros(5),
        R=np.eye(3),
        T=np.array([-B, 0.0, 0.0]),
        R1=np.eye(3),
        R2=np.eye(3),
        P1=P1,
        P2=P2,
        Q=Q,
        rms_left=0.0,
        rms_right=0.0,
        rms_stereo=0.0,
    )
