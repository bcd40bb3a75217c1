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
# # 08 · Drone pursuit (paper 001)
#
# A follower drone keeps a target drone in view. `uadlib.track.SearchAreaTracker` predicts the
# target with a particle filter, crops the frame around the prediction (the search area proposal)
# and lets the detector look at that crop only; `VisualServo` turns the tracked box into a
# high-level command (Eqs. 4-7). Here the detector is a **ground-truth stand-in**
# (`uadlib.sim.pursuit.loop.TruthBoxDetector`: the true box with edge jitter, random misses and a
# resolution limit), so the figures show how the tracker and the loop behave, not how a trained
# detector would. A minute or so on two CPU cores.

# %%
import time

import matplotlib.pyplot as plt
import numpy as np

from uadlib.sim.pursuit.loop import TruthBoxDetector, iou_xyxy, simulate_pursuit
from uadlib.track import SearchAreaTracker, VisualServo, box_size, draw_particles
from uadlib.worlds.pursuit import PursuitWorld, make_pursuit_sequence

# %% [markdown]
# ## A pursuit sequence
#
# `make_pursuit_sequence(seed)` renders consecutive frames of a seeded world seen by a scripted
# follower (its own smooth motion), with the true box and distance of the target in every frame.

# %%
t0 = time.perf_counter()
seq = make_pursuit_sequence(seed=0, n_frames=60, image_size=(640, 480))
widths = seq.boxes[:, 2] - seq.boxes[:, 0]
print(
    f"{len(seq)} frames of {seq.frames.shape[2]}x{seq.frames.shape[1]} in {time.perf_counter() - t0:.1f} s; "
    f"target {seq.distances.min():.1f}-{seq.distances.max():.1f} m away, "
    f"box {np.nanmin(widths):.0f}-{np.nanmax(widths):.0f} px wide"
)


# %% [markdown]
# ## Tracking it with the search area proposal
#
# The stand-in reads the truth from anything with `target_box()`; this small adapter serves the
# sequence's boxes frame by frame. The tracker starts from the first true box (the paper's
# initialisation), and the servo takes its reference size from it.


# %%
class SequenceTruth:
    """The sequence's true box of the current frame, for the ground-truth stand-in."""

    def __init__(self, boxes: np.ndarray):
        self.boxes, self.index = boxes, 0

    def target_box(self):
        box = self.boxes[self.index]
        return None if np.isnan(box).any() else box


truth = SequenceTruth(seq.boxes)
tracker = SearchAreaTracker(TruthBoxDetector(truth, seed=0))
tracker.reset(seq.boxes[0])
servo = VisualServo()
servo.reset(seq.boxes[0])
size = (seq.frames.shape[2], seq.frames.shape[1])
tracked, crops, commands, drawn = np.full((len(seq), 4), np.nan), [], [], {}
for k, frame in enumerate(seq.frames):
    truth.index = k
    state = tracker.update(frame)
    if not state.lost:
        tracked[k] = state.xyxy
    crops.append(state.crop)
    commands.append(servo(None if state.lost else state.xyxy, size))
    if k in (1, 30, 59):
        drawn[k] = draw_particles(frame, tracker, state)
ious = iou_xyxy(tracked, seq.boxes)
crop_side = np.array([max(c[2] - c[0], c[3] - c[1]) for c in crops])
print(
    f"mean IoU {ious.mean():.3f}, lost in {np.isnan(tracked).any(1).sum()} of {len(seq)} frames; "
    f"search area {crop_side[1:].mean():.0f} px on average against a {size[0]} px frame"
)

# %%
fig, ax = plt.subplots(1, len(drawn), figsize=(15, 4))
for a, (k, image) in zip(ax, drawn.items()):
    a.imshow(image[..., ::-1])
    a.set_title(f"frame {k}: {commands[k].action}", fontsize=9)
    a.axis("off")
fig.suptitle("particles (coloured by weight), search area and box; the search area enlarged top left")
fig.tight_layout()

# %% [markdown]
# ## The servo's command
#
# Velocities in the camera frame (`vx` right, `vy` down, `vz` forward, m/s; `yaw_rate` rad/s) from
# the box's offset from the image centre and its size against the reference.

# %%
velocity = np.array([c.velocity() for c in commands])
fig, ax = plt.subplots(1, 2, figsize=(13, 3.5))
for i, name in enumerate(["vx", "vy", "vz", "yaw_rate"]):
    ax[0].plot(velocity[:, i], label=name)
ax[0].set_xlabel("frame")
ax[0].set_title("servo command")
ax[0].legend(fontsize=8)
ax[1].plot(ious, label="IoU with the truth")
ax[1].plot(
    np.sqrt([box_size(b) if np.isfinite(b).all() else np.nan for b in seq.boxes]) / crop_side,
    label="sqrt(box size) / search-area side",
)
ax[1].set_xlabel("frame")
ax[1].legend(fontsize=8)
fig.tight_layout()
print({a: [c.action for c in commands].count(a) for a in sorted({c.action for c in commands})})

# %% [markdown]
# ## The closed loop
#
# `simulate_pursuit` flies the follower by the servo's commands, so each frame is seen from where
# the previous command took the camera. With the stand-in detector the frames need not be
# rendered (`render=False`). The measure the loop is held to: the share of locked frames with the
# target's true centre in the central third of the image.

# %%
t0 = time.perf_counter()
world = PursuitWorld(0)
run = simulate_pursuit(world, SearchAreaTracker(TruthBoxDetector(world, seed=0)), n_frames=150, render=False)
print(f"{run.frames} frames in {time.perf_counter() - t0:.1f} s:", run.summary())

# %%
w, h = run.image_size
centre = (run.truth[:, :2] + run.truth[:, 2:]) / 2
fig, ax = plt.subplots(1, 2, figsize=(12, 4))
ax[0].plot(centre[:, 0] / w - 0.5, label="target centre x / width - 0.5")
ax[0].plot(centre[:, 1] / h - 0.5, label="target centre y / height - 0.5")
ax[0].axhspan(-1 / 6, 1 / 6, color="0.9", label="central third")
ax[0].set_xlabel("frame")
ax[0].legend(fontsize=8)
ax[1].plot(run.distances)
ax[1].set_xlabel("frame")
ax[1].set_ylabel("distance to the target (m)")
fig.tight_layout()
