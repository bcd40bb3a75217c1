# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 04 · Visual obstacle avoidance (paper 000, Sec. 3.3)
#
# One stereo frame through the whole avoidance pipeline, then a closed-loop flight:
#
# 1. a stereo pair rendered by the simulator's obstacle world (`uadlib.worlds.obstacles`, exact
#    ground truth), its SGBM depth (`uadlib.stereo`), and the detections of the shipped
#    UAD-YOLOv8 exported to ONNX and run by `uadlib.runtime` (no torch);
# 2. Algorithm 2's distance of every detection against the true range, the centre region, the safe
#    area and Algorithm 1's command (`uadlib.avoid`), drawn as paper 000's Fig. 12 shows them;
# 3. a flight through a seeded obstacle course in which every frame is perceived and decided the
#    same way and the commands fly the drone (`uadlib.sim.flight`), plotted from above.
#
# See docs/avoid.md and docs/flight.md. About a minute on two CPU cores.

# %%
import math
import os
import time

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Image, display

from uadlib.avoid import AvoidanceConfig
from uadlib.avoid.overlay import draw_decision
from uadlib.avoid.pipeline import AvoidancePipeline
from uadlib.core.resources import shipped_path
from uadlib.export import export_detector
from uadlib.runtime import Detector
from uadlib.sim import (
    FlightConfig,
    FlightPerception,
    TruthDepth,
    TruthDetector,
    image_perception,
    make_course,
    plot_flight,
    simulate_flight,
)
from uadlib.sim.flight.calibration import rig_calibration
from uadlib.worlds.obstacles import Pose, StereoRig, car, person, pole, render_stereo, tree

# %% [markdown]
# ## The detector: the shipped checkpoint, exported at the flight camera's 240 × 320
#
# Exporting is the one torch step here (`uadlib.export`); everything after it runs on numpy,
# OpenCV and onnxruntime only.

# %%
os.makedirs("export", exist_ok=True)
onnx_path = export_detector(
    shipped_path("weights", "uad-yolov8-flight.pt"), "export/uad-yolov8-240x320.onnx", imgsz=(240, 320)
)
detector = Detector(onnx_path, conf=0.25, threads=1).warmup()
print(onnx_path, detector.names)

# %% [markdown]
# ## A stereo pair and its depth
#
# The default rig scaled to 320 × 240 (`StereoRig().scaled(320, 240)`); a pole 4 m ahead just
# right of the flight line, a person, a tree and a car further out.

# %%
rig = StereoRig().scaled(320, 240)
print(rig)
obstacles = [pole(0.25, 4.0), person(-1.2, 6.0), tree(2.8, 9.0), car(-4.5, 12.0)]
frame = render_stereo(obstacles, rig, Pose(altitude=1.5))
calibration = rig_calibration(rig)
pipeline = AvoidancePipeline(detector, calibration, AvoidanceConfig())
outcome = pipeline(frame.left, frame.right)
print({k: round(v, 1) for k, v in outcome.timings.items()}, "ms per stage")

# %%
fig, ax = plt.subplots(2, 2, figsize=(11, 7.5))
ax[0, 0].imshow(frame.left[..., ::-1])
ax[0, 0].set_title("left")
ax[0, 1].imshow(frame.right[..., ::-1])
ax[0, 1].set_title("right")
far = 20.0
true_depth = np.where(np.isfinite(frame.depth), frame.depth, np.nan)
im = ax[1, 0].imshow(np.clip(true_depth, 0, far), cmap="turbo_r", vmin=0, vmax=far)
ax[1, 0].set_title("true depth (m)")
ax[1, 1].imshow(np.clip(outcome.depth, 0, far), cmap="turbo_r", vmin=0, vmax=far)
ax[1, 1].set_title(f"SGBM depth (m), {np.isfinite(outcome.depth).mean():.0%} of pixels matched")
fig.colorbar(im, ax=ax[1].tolist(), fraction=0.03)
for a in ax.flat:
    a.axis("off")

# %% [markdown]
# ## Algorithm 2's distances and Algorithm 1's decision
#
# Each detection is matched to the true box it overlaps most; its true range is the rendered depth
# of the obstacle (`frame.ranges`).


# %%
def iou(a, b):
    x1, y1 = np.maximum(a[:2], b[:2])
    x2, y2 = np.minimum(a[2:], b[2:])
    inter = max(x2 - x1, 0) * max(y2 - y1, 0)
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


command = outcome.command
print(f"{'class':7s} {'conf':>5s} {'Alg. 2 (m)':>10s} {'true (m)':>9s} {'error':>7s} {'overlap S':>9s}")
for d, dist, s in zip(outcome.detections, command.distances, command.overlaps):
    ious = [iou(np.asarray(d.xyxy), np.asarray(b)) for b in frame.boxes]
    k = int(np.argmax(ious)) if ious else -1
    truth = float(frame.ranges[k]) if k >= 0 and ious[k] > 0.3 else math.nan
    print(f"{d.name:7s} {d.conf:5.2f} {dist:10.2f} {truth:9.2f} {(dist - truth) / truth:+7.1%} {s:9.2f}")
print()
print("command:", command.to_dict())

# %%
overlay = draw_decision(outcome.left, outcome.detections, command)
plt.figure(figsize=(8, 6))
plt.imshow(overlay[..., ::-1])
plt.title("detections with distances, centre region (red), safe area (green), command")
plt.axis("off")
plt.show()

# %% [markdown]
# ## A closed-loop flight
#
# Course 2 (a 36 m preset path at 2 m altitude through seeded poles, trees, people and maybe a
# wall). Each 0.2 s step renders the pair at the drone's pose, runs SGBM and the ONNX detector,
# decides with Algorithm 1 and flies the command. For comparison the same course is flown with
# the ground-truth boxes and depth (`TruthDetector`, `TruthDepth`): the perception stand-ins of
# docs/flight.md.

# %%
course = make_course(2)
config = FlightConfig(rig=rig)
flights, avoid_frames = {}, {}


def keep_avoid_frames(step, frame, detections, depth, command, state):
    """The hook of simulate_flight: keep the frames where Algorithm 1 chose to avoid."""
    if command.action == "avoid" and len(avoid_frames) < 2:
        avoid_frames[step] = draw_decision(frame.left, detections, command)


for label, perception in {
    "UAD-YOLOv8 (ONNX) + SGBM": image_perception(detector, onnx_path.name),
    "ground truth boxes + depth": FlightPerception(TruthDetector(), TruthDepth()),
}.items():
    t0 = time.perf_counter()
    hook = keep_avoid_frames if label.startswith("UAD") else None
    flights[label] = simulate_flight(course, perception, config, on_step=hook)
    s = flights[label].summary()
    print(f"{label}: {time.perf_counter() - t0:.1f} s wall")
    print("   ", {k: (round(v, 3) if isinstance(v, float) else v) for k, v in s.items()})

# %%
actions = flights["UAD-YOLOv8 (ONNX) + SGBM"].actions
print({a: actions.count(a) for a in sorted(set(actions))})
plot_flight(list(flights.values()), "flight.png", title="course 2: " + " vs ".join(flights))
display(Image("flight.png"))

# %% [markdown]
# Two of the flight's `avoid` decisions, as the detector-driven drone saw them: the safe area
# (green) and its centre, towards which Eqs. 13-15 turn, climb and fly.

# %%
fig, ax = plt.subplots(1, len(avoid_frames), figsize=(12, 4.5), squeeze=False)
for a, (step, image) in zip(ax[0], avoid_frames.items()):
    a.imshow(image[..., ::-1])
    a.set_title(f"step {step}", fontsize=9)
    a.axis("off")
fig.tight_layout()
