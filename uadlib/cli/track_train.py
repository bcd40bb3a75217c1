"""uad-track-train: train paper 001's action-decision tracker (supervised pre-training, then REINFORCE).

    uad-track-train [CONFIG.yaml] [--epochs N] [--episodes N] [--sequences N] [--name NAME]
    uad-track-train --resume runs/track-train/NAME [--episodes N]     continue (or lengthen) a run
    uad-track-train --export runs/track-train/NAME                     write weights/best.onnx only

runs/track-train/NAME gets weights/last.pt, weights/best.pt, results.csv, rewards.csv, reward.png
(the reward of every episode, Fig. 10), weights/best.onnx and, with evaluation sequences, eval.json
and eval.csv (mean IoU, success, recall, FPS, actions per frame; near / far split at 5 m).
"""

from __future__ import annotations

import argparse
import sys

from uadlib.cli.args import (
    OneLineParser,
    add_run_folder_arguments,
    add_verbosity_arguments,
    apply_verbosity,
    guarded,
    needs_training_packages,
    non_negative_int,
    positive_int,
)

PROG = "uad-track-train"


def build_parser() -> argparse.ArgumentParser:
    ap = OneLineParser(prog=PROG, description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?", help="training YAML (keys of uadlib.engine.action.config)")
    ap.add_argument("--epochs", type=non_negative_int, help="supervised epochs")
    ap.add_argument("--episodes", type=non_negative_int, help="REINFORCE episodes")
    ap.add_argument("--sequences", type=positive_int, help="training sequences (rendered, or the first N of --data)")
    ap.add_argument("--eval-sequences", type=non_negative_int, help="evaluation sequences rendered (0: no evaluation)")
    ap.add_argument("--data", help="folder of training sequences (written by uad-synth pursuit-sequences)")
    ap.add_argument("--eval-data", help="folder of evaluation sequences")
    ap.add_argument("--seed", type=non_negative_int, help="training seed")
    ap.add_argument("--threads", type=positive_int, default=None, help="torch intra-op threads")
    ap.add_argument("--no-export", action="store_true", help="write no ONNX file at the end (and evaluate nothing)")
    ap.add_argument("--resume", metavar="RUN", help="continue the run in this folder (or its weights/last.pt)")
    ap.add_argument("--export", metavar="RUN", help="export RUN/weights/best.pt to best.onnx and stop")
    add_run_folder_arguments(ap, "runs/track-train")
    add_verbosity_arguments(ap, quiet="no progress lines")
    return ap


def _overrides(args) -> dict:
    keys = {
        "epochs": args.epochs,
        "episodes": args.episodes,
        "sequences": args.sequences,
        "eval_sequences": args.eval_sequences,
        "data": args.data,
        "eval_data": args.eval_data,
        "seed": args.seed,
    }
    out = {k: v for k, v in keys.items() if v is not None}
    if args.no_export:
        out["export"] = False
    return out


def _main(args) -> int:
    from uadlib.engine import action

    log = (lambda _m: None) if args.quiet else (lambda m: print(m, flush=True))
    if args.export:
        print(action.export_run(args.export, threads=args.threads))
        return 0
    result = action.train(
        args.config,
        _overrides(args),
        resume=args.resume,
        project=args.project,
        name=args.name,
        exist_ok=args.exist_ok,
        threads=args.threads,
        log=log,
    )
    for group, row in result.evaluation.items():
        log(f"{group:>4}: " + " ".join(f"{k} {v:.3g}" for k, v in row.items()))
    print(result.run_dir)
    return 0


@needs_training_packages(PROG)
@guarded(PROG, interrupted="continue with --resume RUN (weights/last.pt holds the last saved step)")
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    apply_verbosity(args)
    from uadlib.core.files import RunDirLocked

    try:
        return _main(args)
    except (ValueError, FileNotFoundError, RunDirLocked) as e:
        print(f"{PROG}: {str(e).splitlines()[0] if str(e) else type(e).__name__}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
