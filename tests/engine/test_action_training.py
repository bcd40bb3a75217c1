"""Action-decision training: the supervised stage learns, REINFORCE raises the reward, runs resume exactly."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
import torch

from uadlib.engine.action import ActionTrainConfigError, load_config, make_config, read_action_checkpoint, train_actions
from uadlib.engine.action.data import FramePool, Jitter, supervised_batch
from uadlib.engine.action.loop import build_net, make_optimizer, reinforce_update, supervised_epoch
from uadlib.track.actions import STOP, action_labels

TINY_NET = {"patch_size": 64, "channels": [8, 16, 16], "fc": 32, "history": 4}


@dataclass
class Seq:
    frames: np.ndarray
    boxes: np.ndarray
    distances: np.ndarray
    name: str = "toy"


def toy_sequence(seed: int = 0, n: int = 12, size=(96, 72), side=(24, 18), speed: float = 1.0) -> Seq:
    """A textured rectangle gliding over a blocky background: a stand-in for a pursuit sequence.
    At ``speed`` 1 it moves about half its width per frame."""
    rng = np.random.default_rng(seed)
    w, h = size
    bg = np.kron(rng.integers(0, 70, (h // 6 + 1, w // 6 + 1, 3)), np.ones((6, 6, 1)))[:h, :w].astype(np.uint8)
    tex = rng.integers(160, 256, (side[1], side[0], 3)).astype(np.uint8)
    tex[::3] = 30
    t = np.arange(n)
    xs = np.round(w / 2 - side[0] / 2 + 0.25 * w * np.sin(speed * t / n * 2 * np.pi + seed)).astype(int)
    ys = np.round(h / 2 - side[1] / 2 + 0.2 * h * np.cos(speed * t / n * 2 * np.pi + seed)).astype(int)
    frames = np.repeat(bg[None], n, 0)
    for k, (x, y) in enumerate(zip(xs, ys)):
        frames[k, y : y + side[1], x : x + side[0]] = tex
    boxes = np.stack([xs, ys, xs + side[0], ys + side[1]], 1).astype(np.float32)
    return Seq(frames, boxes, np.where(t < n // 2, 3.0, 7.0).astype(np.float32))


def test_supervised_samples_carry_eq2_labels():
    pool = FramePool([toy_sequence()])
    rng = np.random.default_rng(0)
    patches, labels, conf = supervised_batch(pool, rng, Jitter(), 2, 8, 64, 1.5, 0.03)
    assert patches.shape == (16, 3, 64, 64) and labels.shape == (16,) and conf.shape == (16,)
    assert set(conf.tolist()) <= {-1, 0, 1}
    # the same draws, labelled by hand with the public Eq. 2 function
    rng = np.random.default_rng(0)
    k = rng.integers(0, len(pool.present), 2)
    _, gt = pool.frame(*pool.present[k[0]])
    boxes = Jitter().sample(rng, gt, 8)
    np.testing.assert_array_equal(labels[:8].numpy(), action_labels(boxes, gt, 0.03))


@pytest.mark.slow
def test_supervised_loss_falls():
    """The loss on a fixed held-out batch (dropout off) falls after a few short epochs."""
    import torch.nn.functional as F

    torch.manual_seed(0)
    cfg = make_config(
        {"net": {**TINY_NET, "dropout": 0.0}, "batches": 4, "batch_frames": 2, "per_frame": 16, "lr": 3e-3}
    )
    net = build_net(cfg)
    opt = make_optimizer(cfg, net, "sl")
    pool = FramePool([toy_sequence(0), toy_sequence(1)])
    patches, labels, conf = supervised_batch(
        pool, np.random.default_rng(99), Jitter(), 4, 16, 64, cfg.context, cfg.alpha
    )
    hist = torch.zeros(len(labels), 4 * 13)

    def held_out_loss() -> float:
        with torch.no_grad():
            logits, conf_logits = net.eval()(patches, hist)
            return float(F.cross_entropy(logits, labels) + F.cross_entropy(conf_logits, conf, ignore_index=-1))

    before = held_out_loss()
    rng = np.random.default_rng(0)
    for e in range(5):
        supervised_epoch(net, opt, pool, rng, cfg, e)
    assert held_out_loss() < 0.8 * before


@pytest.mark.slow
def test_reinforce_raises_the_mean_reward_on_a_toy_problem():
    """Episodes start close to the target (the target barely moves between frames): the policy must learn
    to stop there rather than wander off. From a fresh network REINFORCE alone raises the reward."""
    torch.manual_seed(0)
    cfg = make_config(
        {
            "net": TINY_NET,
            "rl_lr": 3e-3,
            "rl_frames": 2,
            "rl_per_frame": 16,
            "rl_jitter_xy": 0.03,
            "rl_jitter_scale": 0.03,
            "rl_jitter_aspect": 0.0,
            "max_actions": 8,
        }
    )
    net = build_net(cfg)
    opt = make_optimizer(cfg, net, "rl")
    pool, rng = FramePool([toy_sequence(0, n=24, speed=0.1)]), np.random.default_rng(1)
    rewards = [float(np.mean(reinforce_update(net, opt, pool, rng, cfg)["rewards"])) for _ in range(30)]
    assert np.mean(rewards[-6:]) > np.mean(rewards[:6]) + 0.3
    with torch.no_grad():  # and the learned policy indeed prefers stop on the target
        from uadlib.track.adnet_patch import crop_patches

        frame, gt = pool.frame(0, 3)
        logits, _ = net.eval()(torch.from_numpy(crop_patches(frame, gt[None], 64, cfg.context)), torch.zeros(1, 4 * 13))
    assert int(logits.argmax()) == STOP


def _small_run(tmp_path, name, **kw):
    values = {"net": TINY_NET, "batches": 2, "batch_frames": 2, "per_frame": 8, "rl_frames": 2, "rl_per_frame": 4}
    values.update(kw)
    return make_config({**values, "export": False})


@pytest.mark.slow
def test_a_resumed_run_ends_with_the_weights_of_an_uninterrupted_one(tmp_path):
    seqs = [toy_sequence(0)]
    full = train_actions(_small_run(tmp_path, "a", epochs=2, episodes=16), seqs, tmp_path / "a", log=lambda m: None)
    part = train_actions(_small_run(tmp_path, "b", epochs=1, episodes=0), seqs, tmp_path / "b", log=lambda m: None)
    first = read_action_checkpoint(part.last)
    assert first["train_state"]["epoch"] == 1 and first["train_state"]["episodes"] == 0
    resumed = train_actions(
        _small_run(tmp_path, "b", epochs=2, episodes=16), seqs, tmp_path / "b", resume=True, log=lambda m: None
    )
    a, b = read_action_checkpoint(full.last), read_action_checkpoint(resumed.last)
    assert b["train_state"]["episodes"] == 16 == a["train_state"]["episodes"]
    for key, value in a["model"].items():
        torch.testing.assert_close(b["model"][key], value, rtol=0, atol=0)
    assert a["train_state"]["rewards"] == b["train_state"]["rewards"]
    rows = (tmp_path / "b" / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 + 2  # header, two epochs, two updates of 8 episodes
    # plain data: torch's safe loader reads it, and the run folder has the reward record and plot
    torch.load(resumed.best, weights_only=True)
    assert (tmp_path / "b" / "rewards.csv").read_text().count("\n") == 1 + 16
    assert (tmp_path / "b" / "reward.png").is_file()


def test_bad_configs_name_the_key(tmp_path):
    with pytest.raises(ActionTrainConfigError, match="unknown key 'epoch'.*'epochs'"):
        make_config({"epoch": 3})
    with pytest.raises(ActionTrainConfigError, match="episodes"):
        make_config({"episodes": -1})
    with pytest.raises(ActionTrainConfigError, match="net: .*too small"):
        make_config({"net": {"patch_size": 40}})
    bad = tmp_path / "bad.yaml"
    bad.write_text("epochs: [1\n")
    with pytest.raises(ActionTrainConfigError, match="bad.yaml: not valid YAML"):
        load_config(bad)
    good = tmp_path / "good.yaml"
    good.write_text("epochs: 3\nnet: {patch_size: 64}\n")
    assert load_config(good, {"episodes": 5}).episodes == 5
    assert load_config("adnet-pursuit") != make_config()  # a bare name finds the shipped recipe


def test_the_engine_package_does_not_load_action_training():
    """``import uadlib.engine`` stays clear of the action package and, through it, of the deployment side."""
    import subprocess
    import sys

    code = (
        "import sys, uadlib.engine\n"
        "print(sorted(m for m in sys.modules if m.startswith(('uadlib.engine.action', 'uadlib.track'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=300)
    assert out.stdout.strip() == "[]"
