"""Every registered block: builds from its example through the YAML builder, honours its channel
contract, passes gradients to every parameter, and exports to ONNX."""

import pytest
import torch

import uadlib.models  # noqa: F401  (registers every block)
from uadlib.models.graph import LayerGraph
from uadlib.registry import BLOCKS

NAMES = sorted(BLOCKS)


def _graph(name: str) -> LayerGraph:
    spec = BLOCKS.spec(name)
    inputs = spec.example_inputs
    # one Conv per example input (chained), then the block fed by all of them; heads get a pyramid
    stride = 2 if spec.out == "none" else 1
    rows = [[-1, 1, "Conv", [c, 3, stride if k else 1]] for k, c in enumerate(inputs)]
    src = list(range(len(inputs))) if spec.inputs != "one" and len(inputs) > 1 else -1
    rows.append([src, 2 if spec.repeats else 1, name, list(spec.example)])
    return LayerGraph({"nc": 3, "backbone": rows, "head": []})


@pytest.mark.parametrize("name", NAMES)
def test_block_contract(name):
    torch.manual_seed(0)
    spec = BLOCKS.spec(name)
    graph = _graph(name).train()
    x = torch.randn(2, 3, 32, 32)
    out = graph(x)
    record = graph.layers[-1]
    if spec.out == "none":
        assert isinstance(out, list) and len(out) == len(spec.example_inputs)
        loss = sum(o.float().pow(2).mean() for o in out)
    else:
        assert out.shape[1] == record.out_channels
        if spec.out == "input":
            assert record.out_channels == spec.example_inputs[0]
        if spec.out == "sum":
            assert record.out_channels == sum(spec.example_inputs)
        loss = out.float().pow(2).mean()
    loss.backward()
    block = graph.model[-1]
    for pname, p in block.named_parameters():
        if p.requires_grad:
            assert p.grad is not None, f"{name}: no gradient reaches {pname}"
            assert torch.isfinite(p.grad).all(), f"{name}: non-finite gradient in {pname}"


# the two DyHead towers take 3-4 s each to trace: -m slow (test_export_detector.py exports a small one by default)
SLOW_ONNX = {"DyOBB", "DyDetect"}


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW_ONNX else n for n in NAMES])
def test_block_onnx_round_trip(name, tmp_path):
    onnxruntime = pytest.importorskip("onnxruntime")
    from uadlib.export.onnx import export_onnx

    torch.manual_seed(0)
    graph = _graph(name).eval()
    x = torch.randn(1, 3, 32, 32)
    with torch.no_grad():
        ref = graph(x)
    ref = ref if isinstance(ref, list | tuple) else [ref]
    path = export_onnx(graph, x, tmp_path / f"{name}.onnx")
    sess = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    outs = sess.run(None, {sess.get_inputs()[0].name: x.numpy()})
    assert len(outs) == len(ref)
    for o, r in zip(outs, ref):
        assert torch.allclose(torch.from_numpy(o), r, atol=1e-4, rtol=1e-4), name
