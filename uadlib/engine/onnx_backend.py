"""An exported detector behind the validator's model interface, run by :mod:`uadlib.runtime`.

``uad-val X.onnx`` evaluates the deployment pipeline itself: the runtime's session and output
decoding (:meth:`uadlib.runtime.Detector.forward`) and the runtime's numpy NMS (:meth:`postprocess`),
after the letterbox both halves share (:mod:`uadlib.core.letterbox`). Its mAP is the mAP of what a
vehicle runs, not of a torch re-implementation of it.
"""

from __future__ import annotations

import os

import torch

from uadlib.runtime import Detector
from uadlib.runtime.nms import non_max_suppression, non_max_suppression_obb


class OnnxDetector:
    """Callable ``(B, 3, H, W) float tensor in [0, 1] -> (B, 4 + nc [+ 1], A) tensor`` over an ONNX file.

    Class names, task and input size come from the file's metadata (written by ``uad-export``);
    ``postprocess`` is the runtime's NMS with the validator's settings.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        providers: list[str] | None = None,
        backend: str = "auto",
        precision: str = "auto",
        imgsz: int | tuple[int, int] | None = None,
    ):
        # RuntimeInputError (a ValueError) for a bad file; backend, precision, imgsz as runtime.Detector takes them
        self.runtime = Detector(path, providers=providers, backend=backend, precision=precision, imgsz=imgsz)
        if "names" not in self.runtime.metadata:
            raise ValueError(f"{path}: ONNX file lacks uadlib detector metadata; export it with uad-export")
        self.path = str(path)
        self.names = list(self.runtime.names)
        self.nc = self.runtime.nc
        self.task = self.runtime.task
        self.imgsz = self.runtime.imgsz
        self.fixed_batch = self.runtime.fixed_batch
        self.end2end = self.runtime.end2end

    def __call__(self, images: torch.Tensor) -> torch.Tensor:
        return torch.from_numpy(self.runtime.forward(images.detach().float().cpu().numpy()))

    def postprocess(
        self, out: torch.Tensor, conf_thres: float, iou_thres: float, max_det: int, multi_label: bool, agnostic: bool
    ) -> list[torch.Tensor]:
        """The runtime's numpy NMS on the canonical output; one (n, 6) or (n, 7) tensor per image."""
        nms = non_max_suppression_obb if self.task == "obb" else non_max_suppression
        dets = nms(
            out.float().numpy(),
            conf_thres=conf_thres,
            iou_thres=iou_thres,
            max_det=max_det,
            multi_label=multi_label,
            agnostic=agnostic,
        )
        return [torch.from_numpy(d) for d in dets]
