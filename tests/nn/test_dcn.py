"""Deformable convolution: parity with a naive loop written from the formula, gradients, ONNX."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from torch.utils.flop_counter import FlopCounterMode

from uadlib.nn import dcn
from uadlib.nn.dcn import (
    DeformConv2d,
    ModulatedDeformConv2d,
    deform_conv2d,
    deform_conv2d_extra_flops,
    gather,
    gather_inference,
    grid_sample,
)

SAMPLINGS = ("gather", "grid_sample")


def naive_deform_conv2d(x, offset, weight, bias, stride, padding, dilation, mask):
    """y(p) = sum_k w_k * x(p0 + p_k + dp_k) * m_k, one output pixel, group and tap at a time.

    The fractional sample is Dai et al.'s bilinear kernel summed over every pixel q of the image,
    x(p) = sum_q g(q_y, p_y) g(q_x, p_x) x(q) with g(a, b) = max(0, 1 - |a - b|): pixels outside the
    image are simply not in the sum, which is the zero padding of the definition.
    """
    b_sz, c_in, h, w = x.shape
    c_out, cpg, kh, kw = weight.shape
    groups, taps = c_in // cpg, kh * kw
    g_off = offset.shape[1] // (2 * taps)
    cg = c_in // g_off
    ho, wo = offset.shape[2:]
    qy = torch.arange(h, dtype=x.dtype).view(h, 1)
    qx = torch.arange(w, dtype=x.dtype).view(1, w)
    images = []
    for b in range(b_sz):
        pixels = []
        for i in range(ho):
            for j in range(wo):
                samples = []  # (C_in, K) sampled values of this output pixel
                for g in range(g_off):
                    taps_g = []
                    for ki in range(kh):
                        for kj in range(kw):
                            k = ki * kw + kj
                            py = i * stride[0] - padding[0] + ki * dilation[0] + offset[b, 2 * (g * taps + k), i, j]
                            px = j * stride[1] - padding[1] + kj * dilation[1] + offset[b, 2 * (g * taps + k) + 1, i, j]
                            kernel = torch.relu(1 - (qy - py).abs()) * torch.relu(1 - (qx - px).abs())
                            value = (x[b, g * cg : (g + 1) * cg] * kernel).sum((1, 2))
                            if mask is not None:
                                value = value * mask[b, g * taps + k, i, j]
                            taps_g.append(value)
                    samples.append(torch.stack(taps_g, 1))
                s = torch.cat(samples, 0).view(groups, cpg, taps)
                wg = weight.reshape(groups, c_out // groups, cpg, taps)
                pixels.append(torch.einsum("gck,gock->go", s, wg).reshape(c_out))
        images.append(torch.stack(pixels, 1).view(c_out, ho, wo))
    out = torch.stack(images)
    return out if bias is None else out + bias.view(1, -1, 1, 1)


def _out_hw(h, w, k, s, p, d):
    return tuple((n + 2 * pp - dd * (kk - 1) - 1) // ss + 1 for n, kk, ss, pp, dd in zip((h, w), k, s, p, d))


def _case(
    b=2, c_in=4, c_out=3, hw=(5, 6), k=(3, 3), s=(1, 1), p=(1, 1), d=(1, 1), groups=1, g_off=1, spread=1.5, seed=0
):
    """Random float64 inputs; offsets have fractional parts in [0.1, 0.9] so no sample sits on a
    kink of the bilinear kernel (integer coordinates), where one-sided derivatives differ."""
    gen = torch.Generator().manual_seed(seed)
    ho, wo = _out_hw(*hw, k, s, p, d)
    taps = k[0] * k[1]
    x = torch.randn(b, c_in, *hw, generator=gen, dtype=torch.float64)
    whole = torch.randint(-int(spread) - 1, int(spread) + 1, (b, 2 * g_off * taps, ho, wo), generator=gen)
    frac = 0.1 + 0.8 * torch.rand(b, 2 * g_off * taps, ho, wo, generator=gen, dtype=torch.float64)
    offset = whole.double() + frac
    mask = torch.rand(b, g_off * taps, ho, wo, generator=gen, dtype=torch.float64)
    weight = torch.randn(c_out, c_in // groups, *k, generator=gen, dtype=torch.float64)
    bias = torch.randn(c_out, generator=gen, dtype=torch.float64)
    return dict(x=x, offset=offset, mask=mask, weight=weight, bias=bias, stride=s, padding=p, dilation=d)


CASES = {
    "fractional": dict(),
    "outside": dict(spread=4.0),  # most samples partly or entirely outside the 5x6 image
    "stride2": dict(s=(2, 2), hw=(7, 6)),
    "pad0_valid": dict(p=(0, 0), hw=(6, 7)),
    "dilation2": dict(d=(2, 2), p=(2, 2)),
    "groups2": dict(c_in=4, c_out=6, groups=2),
    "offset_groups2": dict(c_in=4, c_out=3, g_off=2),
    "groups2_offset_groups2_stride2": dict(c_in=4, c_out=4, groups=2, g_off=2, s=(2, 1), hw=(7, 5)),
    "kernel2x3": dict(k=(2, 3), p=(0, 1)),
    "kernel1x3_dil": dict(k=(1, 3), p=(0, 2), d=(1, 2), b=1),
}


def _grads(fn, case):
    leaves = {n: case[n].clone().requires_grad_() for n in ("x", "offset", "mask", "weight", "bias")}
    out = fn(leaves)
    # A random cotangent so every output element matters with a distinct weight.
    cot = torch.randn(out.shape, generator=torch.Generator().manual_seed(1), dtype=out.dtype)
    (out * cot).sum().backward()
    return out.detach(), {n: t.grad for n, t in leaves.items()}


@pytest.mark.parametrize("sampling", SAMPLINGS)
@pytest.mark.parametrize("name", list(CASES))
def test_matches_naive_values_and_gradients(name, sampling):
    case = _case(**CASES[name])
    geo = dict(stride=case["stride"], padding=case["padding"], dilation=case["dilation"])
    ref_out, ref_grad = _grads(
        lambda t: naive_deform_conv2d(t["x"], t["offset"], t["weight"], t["bias"], mask=t["mask"], **geo), case
    )
    out, grad = _grads(
        lambda t: deform_conv2d(t["x"], t["offset"], t["weight"], t["bias"], mask=t["mask"], sampling=sampling, **geo),
        case,
    )
    torch.testing.assert_close(out, ref_out, rtol=1e-10, atol=1e-10)
    for n in ref_grad:
        torch.testing.assert_close(grad[n], ref_grad[n], rtol=1e-9, atol=1e-9, msg=lambda m, n=n: f"grad {n}: {m}")


def test_outside_case_really_samples_outside():
    """Guard for the "outside" case: it must contain partial and entirely-outside samples."""
    case = _case(**CASES["outside"])
    h, w = case["x"].shape[2:]
    ho, wo = case["offset"].shape[2:]
    base = torch.arange(ho).view(-1, 1) - 1 + torch.arange(3).repeat_interleave(3).view(-1, 1, 1)
    y = case["offset"][:, 0::2] + base.double()
    assert (y <= -1).any() and (y >= h).any() and ((y > -1) & (y < 0)).any()
    assert case["offset"][:, 1::2].abs().max() > w / 2


@pytest.mark.parametrize("name", ["fractional", "offset_groups2", "groups2_offset_groups2_stride2"])
def test_chunked_gather_matches_unchunked(monkeypatch, name):
    """Tiny chunks force row bands and image grouping; results must not change.  x requires grad,
    so this is the differentiable gather (the inference path's chunks: tests/nn/test_nn_fast_paths.py)."""
    case = _case(**CASES[name])
    geo = dict(stride=case["stride"], padding=case["padding"], dilation=case["dilation"])
    args = (case["x"].requires_grad_(), case["offset"], case["weight"], case["bias"])
    whole = deform_conv2d(*args, mask=case["mask"], sampling="gather", **geo)
    for chunk in (7, 200, 1000):  # one row per band; several rows; several whole images
        monkeypatch.setattr(gather, "_CHUNK_POINTS", chunk)
        torch.testing.assert_close(deform_conv2d(*args, mask=case["mask"], sampling="gather", **geo), whole)


def _gradcheck(sampling: str, fast: bool) -> bool:
    case = _case(b=1, c_in=2, c_out=2, hw=(4, 4), spread=2.0, seed=3)
    geo = dict(stride=(1, 1), padding=(1, 1), dilation=(1, 1))
    inputs = [case[n].clone().requires_grad_() for n in ("x", "offset", "mask", "weight", "bias")]

    def fn(x, offset, mask, weight, bias):
        return deform_conv2d(x, offset, weight, bias, mask=mask, sampling=sampling, **geo)

    return torch.autograd.gradcheck(fn, inputs, eps=1e-6, atol=1e-7, fast_mode=fast)


@pytest.mark.parametrize("sampling", SAMPLINGS)
def test_gradcheck(sampling):
    """Analytical against numerical gradients along random directions of every input (gradcheck's fast
    mode: one Jacobian-vector product each way instead of the whole Jacobian)."""
    assert _gradcheck(sampling, fast=True)


@pytest.mark.slow
@pytest.mark.parametrize("sampling", SAMPLINGS)
def test_gradcheck_full_jacobian(sampling):
    assert _gradcheck(sampling, fast=False)


@pytest.mark.parametrize("sampling", SAMPLINGS)
@pytest.mark.parametrize(
    "geo",
    [
        dict(stride=1, padding=1, dilation=1, groups=1),
        dict(stride=2, padding=1, dilation=1, groups=1),
        dict(stride=1, padding=2, dilation=2, groups=2),
        dict(stride=(2, 1), padding=(0, 1), dilation=1, groups=4),
    ],
)
def test_zero_offsets_unit_mask_is_conv2d(sampling, geo):
    gen = torch.Generator().manual_seed(4)
    x = torch.randn(2, 8, 9, 11, generator=gen, dtype=torch.float64)
    weight = torch.randn(4, 8 // geo["groups"], 3, 3, generator=gen, dtype=torch.float64)
    bias = torch.randn(4, generator=gen, dtype=torch.float64)
    ref = F.conv2d(x, weight, bias, geo["stride"], geo["padding"], geo["dilation"], geo["groups"])
    ho, wo = ref.shape[2:]
    for g_off in (1, 2):
        offset = torch.zeros(2, 2 * g_off * 9, ho, wo, dtype=torch.float64)
        mask = torch.ones(2, g_off * 9, ho, wo, dtype=torch.float64)
        out = deform_conv2d(
            x, offset, weight, bias, geo["stride"], geo["padding"], geo["dilation"], mask, sampling=sampling
        )
        torch.testing.assert_close(out, ref, rtol=1e-12, atol=1e-12)


def test_integer_offset_is_a_shifted_conv():
    """Every tap moved by (dy, dx) = (1, -2) equals a plain conv of the zero-extended input read one
    row lower and two columns further left (padding rows included: they are sampled, not zero)."""
    gen = torch.Generator().manual_seed(5)
    x = torch.randn(1, 3, 8, 8, generator=gen, dtype=torch.float64)
    weight = torch.randn(2, 3, 3, 3, generator=gen, dtype=torch.float64)
    offset = torch.zeros(1, 18, 8, 8, dtype=torch.float64)
    offset[:, 0::2], offset[:, 1::2] = 1.0, -2.0
    xz = F.pad(x, (3, 3, 3, 3))  # xz[r + 3, c + 3] = x(r, c), zero elsewhere
    # Output (i, j), tap (a, b) reads x(i - 1 + a + 1, j - 1 + b - 2) = xz[i + a + 3, j + b].
    ref = F.conv2d(xz[:, :, 3:13, 0:10], weight)
    for sampling in SAMPLINGS:
        torch.testing.assert_close(deform_conv2d(x, offset, weight, padding=1, sampling=sampling), ref)


def test_dcnv1_equals_unit_mask_and_module_layout():
    torch.manual_seed(6)
    v1 = DeformConv2d(4, 6, 3, padding=1, offset_groups=2, bias=True).double()
    v2 = ModulatedDeformConv2d(4, 6, 3, padding=1, offset_groups=2, bias=True).double()
    v2.load_state_dict(v1.state_dict())
    x = torch.randn(2, 4, 6, 5, dtype=torch.float64)
    offset = torch.randn(2, 36, 6, 5, dtype=torch.float64) * 2
    ones = torch.ones(2, 18, 6, 5, dtype=torch.float64)
    torch.testing.assert_close(v1(x, offset), v2(x, offset, ones), rtol=1e-12, atol=1e-12)
    ref = naive_deform_conv2d(x, offset, v1.weight, v1.bias, (1, 1), (1, 1), (1, 1), None)
    torch.testing.assert_close(v1(x, offset), ref, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("kwargs", [dict(), dict(groups=2, bias=True), dict(kernel_size=(1, 3), bias=True)])
def test_module_weight_is_initialised_like_conv2d(kwargs):
    kernel = kwargs.pop("kernel_size", 3)
    torch.manual_seed(7)
    conv = torch.nn.Conv2d(8, 4, kernel, **{"bias": False, **kwargs})
    torch.manual_seed(7)
    dconv = ModulatedDeformConv2d(8, 4, kernel, **kwargs)
    assert dconv.weight.shape == conv.weight.shape
    torch.testing.assert_close(dconv.weight, conv.weight, rtol=0, atol=0)
    assert (dconv.bias is None) == (conv.bias is None)
    if conv.bias is not None:
        torch.testing.assert_close(dconv.bias, conv.bias, rtol=0, atol=0)


def test_module_matches_functional_and_torchvision_weight_layout():
    torch.manual_seed(8)
    m = ModulatedDeformConv2d(4, 6, (3, 3), stride=2, padding=1, dilation=1, groups=2, offset_groups=2, bias=True)
    x = torch.randn(1, 4, 9, 9)
    offset, mask = torch.randn(1, 36, 5, 5), torch.rand(1, 18, 5, 5)
    out = m(x, offset, mask)
    assert out.shape == (1, 6, 5, 5)
    torch.testing.assert_close(out, deform_conv2d(x, offset, m.weight, m.bias, 2, 1, 1, mask))
    out.sum().backward()
    assert m.weight.grad is not None and m.bias.grad is not None


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: ModulatedDeformConv2d(6, 4, 3, groups=4), "divisible"),
        (lambda: ModulatedDeformConv2d(6, 4, 3, offset_groups=4), "offset_groups"),
        (lambda: ModulatedDeformConv2d(6, 4, 0), "kernel_size"),
        (lambda: ModulatedDeformConv2d(6, 4, 3, stride=0), "stride"),
        (lambda: ModulatedDeformConv2d(6, 4, 3, sampling="loop"), "sampling"),
    ],
)
def test_constructor_errors(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_forward_shape_errors_name_expected_and_got():
    m = ModulatedDeformConv2d(4, 4, 3, padding=1, offset_groups=2)
    x = torch.randn(2, 4, 6, 6)
    good_off, good_mask = torch.zeros(2, 36, 6, 6), torch.ones(2, 18, 6, 6)
    with pytest.raises(ValueError, match=r"offset.*\(2, 36, 6, 6\).*\(2, 18, 6, 6\)"):
        m(x, torch.zeros(2, 18, 6, 6), good_mask)
    with pytest.raises(ValueError, match=r"offset.*\(2, 36, 6, 6\).*\(2, 36, 5, 6\)"):
        m(x, torch.zeros(2, 36, 5, 6), good_mask)
    with pytest.raises(ValueError, match=r"mask.*\(2, 18, 6, 6\).*\(2, 9, 6, 6\)"):
        m(x, good_off, torch.ones(2, 9, 6, 6))
    with pytest.raises(ValueError, match="channels"):
        m(torch.randn(2, 3, 6, 6), good_off, good_mask)
    with pytest.raises(ValueError, match="dtype|float64"):
        m(x, good_off.double(), good_mask)
    with pytest.raises(ValueError, match="too small"):
        deform_conv2d(torch.randn(1, 4, 2, 2), torch.zeros(1, 18, 1, 1), torch.randn(4, 4, 3, 3))
    with pytest.raises(ValueError, match="offset"):
        deform_conv2d(x, torch.zeros(2, 17, 6, 6), torch.randn(4, 4, 3, 3), padding=1)


def test_single_row_and_column_inputs():
    """An axis of size 1 has no second neighbour; both strategies must still match the formula."""
    case = _case(b=1, c_in=2, c_out=2, hw=(1, 5), k=(1, 3), p=(0, 1), seed=10)
    geo = dict(stride=case["stride"], padding=case["padding"], dilation=case["dilation"])
    ref = naive_deform_conv2d(case["x"], case["offset"], case["weight"], case["bias"], mask=case["mask"], **geo)
    for sampling in SAMPLINGS:
        out = deform_conv2d(
            case["x"], case["offset"], case["weight"], case["bias"], mask=case["mask"], sampling=sampling, **geo
        )
        torch.testing.assert_close(out, ref, rtol=1e-10, atol=1e-10)
    case = _case(b=1, c_in=2, c_out=2, hw=(4, 1), k=(3, 1), p=(1, 0), seed=11)
    ref = naive_deform_conv2d(case["x"], case["offset"], case["weight"], None, (1, 1), (1, 0), (1, 1), None)
    torch.testing.assert_close(deform_conv2d(case["x"], case["offset"], case["weight"], padding=(1, 0)), ref)


def test_auto_sampling_dispatch(monkeypatch):
    """auto: the inference gather without autograd; grid_sample when autograd records, unless >= 64
    channels per group (then the differentiable gather)."""
    calls = []
    for module, name in (
        (gather, "_conv_gather"),
        (gather_inference, "_conv_gather_inference"),
        (grid_sample, "_conv_grid_sample"),
    ):
        real = getattr(module, name)
        monkeypatch.setattr(module, name, lambda *a, _real=real, _name=name: calls.append(_name) or _real(*a))
    m = ModulatedDeformConv2d(2, 2, 3, padding=1)
    x, offset, mask = torch.randn(1, 2, 4, 4), torch.zeros(1, 18, 4, 4), torch.ones(1, 9, 4, 4)
    with torch.no_grad():
        m(x, offset, mask)
    m(x, offset, mask)  # the weight requires grad
    m.sampling = "gather"
    m(x, offset, mask)
    wide = ModulatedDeformConv2d(64, 2, 3, padding=1)  # >= 64 channels per offset group: gather trains faster
    wide(torch.randn(1, 64, 4, 4), offset, mask)
    assert calls == ["_conv_gather_inference", "_conv_grid_sample", "_conv_gather", "_conv_gather"]


def test_nan_offsets_propagate_without_index_errors():
    x, weight = torch.randn(1, 2, 5, 5), torch.randn(3, 2, 3, 3)
    offset = torch.zeros(1, 18, 5, 5)
    offset[0, 4, 2, 2] = float("nan")
    offset[0, 6, 1, 1] = float("inf")
    out = deform_conv2d(x, offset, weight, padding=1, sampling="gather")
    assert torch.isnan(out[0, :, 2, 2]).all()
    assert torch.isfinite(out[0, :, 1, 1]).all()  # +inf: that tap samples entirely outside, zero
    assert torch.isfinite(out).sum() == out.numel() - 3


def test_empty_batch():
    m = ModulatedDeformConv2d(4, 5, 3, padding=1)
    out = m(torch.randn(0, 4, 6, 6), torch.zeros(0, 18, 6, 6), torch.ones(0, 9, 6, 6))
    assert out.shape == (0, 5, 6, 6)


def test_extra_flops_counting_convention():
    # B=2, C_in=4, G=2 offset groups, 3x3 kernel, 5x6 output: 2*2*9*30 = 1080 sampling points and
    # 2*4*9*30 = 2160 sampled values.  Per point: 2 adds (position) + 4 (fractions and complements)
    # + 4 (corner weights) + 2 (mask folded into the row factors) = 12; DCNv1 has no mask: 10.
    # Per sampled value: the bilinear blend, 4 multiplies + 3 adds = 7.
    assert deform_conv2d_extra_flops((2, 4, 5, 6), (5, 6), 3, offset_groups=2, modulated=True) == 1080 * 12 + 2160 * 7
    assert deform_conv2d_extra_flops((2, 4, 5, 6), (5, 6), (3, 3), offset_groups=2, modulated=False) == (
        1080 * 10 + 2160 * 7
    )
    v2 = ModulatedDeformConv2d(4, 8, 3, padding=1, offset_groups=2)
    v1 = DeformConv2d(4, 8, 3, padding=1, offset_groups=2)
    assert v2.extra_flops((2, 4, 5, 6), (5, 6)) == 1080 * 12 + 2160 * 7
    assert v1.extra_flops((2, 4, 5, 6), (5, 6)) == 1080 * 10 + 2160 * 7


@pytest.mark.parametrize("sampling", SAMPLINGS)
@pytest.mark.parametrize("stride, groups", [(1, 1), (2, 1), (1, 2)])
def test_flop_counter_sees_the_conv_equivalent_matmul(sampling, stride, groups):
    """FlopCounterMode sees exactly the FLOPs of nn.Conv2d of the same shape ("same" padding); under
    no_grad "gather" is the inference path (padded-table gather, then a strided conv)."""
    m = ModulatedDeformConv2d(8, 16, 3, stride=stride, padding=1, groups=groups, sampling=sampling)
    conv = torch.nn.Conv2d(8, 16, 3, stride=stride, padding=1, groups=groups, bias=False)
    x = torch.randn(2, 8, 12, 12)
    ho = 12 // stride
    with torch.no_grad(), FlopCounterMode(display=False) as counter_conv:
        conv(x)
    with torch.no_grad(), FlopCounterMode(display=False) as counter:
        m(x, torch.randn(2, 18, ho, ho), torch.rand(2, 9, ho, ho))
    expected = 2 * 2 * 16 * (8 // groups) * 9 * ho * ho
    assert counter_conv.get_total_flops() == expected
    assert counter.get_total_flops() == expected


class _Wrapped(torch.nn.Module):
    """The usual DCNv2 block: offsets and mask predicted by a plain conv of the same input."""

    def __init__(self, c: int = 8, offset_groups: int = 1):
        super().__init__()
        self.pred = torch.nn.Conv2d(c, 3 * offset_groups * 9, 3, padding=1)
        self.dcn = ModulatedDeformConv2d(c, c, 3, padding=1, offset_groups=offset_groups, bias=True)
        self.split = 2 * offset_groups * 9
        torch.nn.init.normal_(self.pred.weight, std=0.3)  # non-trivial offsets for the test

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        p = self.pred(x)
        return self.dcn(x, p[:, : self.split], p[:, self.split :].sigmoid())


@pytest.mark.filterwarnings("ignore::torch.jit.TracerWarning")
@pytest.mark.parametrize(
    "sampling, offset_groups, expected_op, atol",
    [
        ("auto", 1, "GridSample", 1e-4),  # the default export path
        ("auto", 2, "GridSample", 1e-4),
        ("gather", 1, "Gather", 1e-5),  # exact index arithmetic: only float32 summation-order differences
    ],
)
def test_onnx_export_standard_ops_and_onnxruntime_parity(tmp_path, sampling, offset_groups, expected_op, atol):
    onnx = pytest.importorskip("onnx")
    ort = pytest.importorskip("onnxruntime")
    torch.manual_seed(9)
    model = _Wrapped(8, offset_groups).eval()
    model.dcn.sampling = sampling
    x = torch.randn(1, 8, 12, 10)
    path = tmp_path / "dcn.onnx"
    torch.onnx.export(model, (x,), str(path), dynamo=False, opset_version=17, input_names=["x"])
    graph = onnx.load(str(path)).graph
    ops = {node.op_type for node in graph.node}
    assert all(node.domain in ("", "ai.onnx") for node in graph.node)
    for op in ops:  # every node is an operator of the standard ai.onnx opset 17 (raises otherwise)
        onnx.defs.get_schema(op, 17, "")
    assert expected_op in ops and not {"ATen", "PythonOp"} & ops
    assert ("GridSample" in ops) == (expected_op == "GridSample")
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    got = session.run(None, {"x": x.numpy()})[0]
    model.dcn.sampling = "auto"
    with torch.no_grad():
        ref = model(x).numpy()  # eager inference path (gather with embedding_bag)
    np.testing.assert_allclose(got, ref, atol=atol, rtol=0)
    assert np.abs(ref).max() > 0.1


# --- The DeformConv export path (standard ONNX DeformConv, opset 19) -------------------------------


class _Functional(torch.nn.Module):
    """deform_conv2d on given offsets/mask (float32 copies of a CASES entry), as a module to export."""

    def __init__(self, case, modulated: bool):
        super().__init__()
        self.case = {k: (v.float() if isinstance(v, torch.Tensor) else v) for k, v in case.items()}
        self.modulated = modulated

    def forward(self, x):
        c = self.case
        mask = c["mask"] if self.modulated else None
        return dcn.onnx_deform_conv2d(
            x, c["offset"], c["weight"], c["bias"], c["stride"], c["padding"], c["dilation"], mask
        )


def _ort_run(path, inputs):
    ort = pytest.importorskip("onnxruntime")
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    return session.run(None, {i.name: v for i, v in zip(session.get_inputs(), inputs)})[0]


@pytest.mark.filterwarnings("ignore::torch.jit.TracerWarning")
@pytest.mark.parametrize("modulated", [True, False])
@pytest.mark.parametrize(
    "name",
    [
        "fractional",
        "outside",
        "stride2",
        "dilation2",
        "groups2",
        "offset_groups2",
        "groups2_offset_groups2_stride2",
        "kernel2x3",
    ],
)
def test_deformconv_export_matches_the_formula_in_onnxruntime(tmp_path, name, modulated):
    onnx = pytest.importorskip("onnx")
    case = _case(**CASES[name])
    module = _Functional(case, modulated)
    x = case["x"].float()
    path = tmp_path / "dc.onnx"
    torch.onnx.export(module, (x,), str(path), dynamo=False, opset_version=19, input_names=["x"])
    proto = onnx.load(str(path))
    onnx.checker.check_model(proto, full_check=True)
    ops = [n.op_type for n in proto.graph.node]
    assert ops.count("DeformConv") == 1 and "GridSample" not in ops
    assert all(n.domain in ("", "ai.onnx") for n in proto.graph.node)
    got = _ort_run(path, [x.numpy()])
    mask = case["mask"] if modulated else None
    want = naive_deform_conv2d(
        case["x"], case["offset"], case["weight"], case["bias"], case["stride"], case["padding"], case["dilation"], mask
    )
    np.testing.assert_allclose(got, want.numpy(), atol=1e-4 * max(1.0, float(want.abs().max())), rtol=0)


@pytest.mark.filterwarnings("ignore::torch.jit.TracerWarning")
@pytest.mark.parametrize("offset_groups", [1, 2])
def test_module_export_op_switch(tmp_path, offset_groups):
    onnx = pytest.importorskip("onnx")
    torch.manual_seed(9)
    model = _Wrapped(8, offset_groups).eval()
    x = torch.randn(1, 8, 12, 10)
    with torch.no_grad():
        ref = model(x).numpy()
    assert model.dcn.onnx_op == "GridSample"  # the default: plain torch.onnx.export keeps GridSample
    with dcn.onnx_export_op(model, "DeformConv") as switched:
        assert switched == 1 and model.dcn.onnx_op == "DeformConv"
        with torch.no_grad():  # eager results do not depend on the export form
            torch.testing.assert_close(model(x).numpy(), ref)
        path = tmp_path / "m.onnx"
        torch.onnx.export(model, (x,), str(path), dynamo=False, opset_version=19, input_names=["x"])
    assert model.dcn.onnx_op == "GridSample"  # restored
    ops = {n.op_type for n in onnx.load(str(path)).graph.node}
    assert "DeformConv" in ops and "GridSample" not in ops
    np.testing.assert_allclose(_ort_run(path, [x.numpy()]), ref, atol=1e-4, rtol=0)
    assert np.abs(ref).max() > 0.1


def test_export_op_switch_rejects_unknown_ops():
    with pytest.raises(ValueError, match="op must be one of"):
        with dcn.onnx_export_op(_Wrapped(8), "Gather"):
            pass


@pytest.mark.filterwarnings("ignore::torch.jit.TracerWarning")
def test_half_precision_export_samples_in_float32(tmp_path):
    """A float16 graph keeps the deformable conv (inputs cast up, output cast back) in float32."""
    onnx = pytest.importorskip("onnx")
    torch.manual_seed(9)
    model = _Wrapped(8).eval()
    x = torch.randn(1, 8, 12, 10)
    with torch.no_grad():
        ref = model(x).numpy()

    class Half(torch.nn.Module):
        def __init__(self, inner):
            super().__init__()
            self.inner = inner.half()

        def forward(self, x):
            return self.inner(x.half()).float()

    graph = Half(model)
    for op, opset in (("DeformConv", 19), ("GridSample", 17)):
        path = tmp_path / f"{op}.onnx"
        with dcn.onnx_export_op(graph, op):
            torch.onnx.export(graph, (x,), str(path), dynamo=False, opset_version=opset, input_names=["x"])
        proto = onnx.load(str(path))
        node = next(n for n in proto.graph.node if n.op_type == op)
        inferred = onnx.shape_inference.infer_shapes(proto).graph.value_info
        types = {vi.name: vi.type.tensor_type.elem_type for vi in inferred}
        assert types[node.input[0]] == onnx.TensorProto.FLOAT  # sampled in float32
        np.testing.assert_allclose(_ort_run(path, [x.numpy()]), ref, atol=2e-2, rtol=0)
