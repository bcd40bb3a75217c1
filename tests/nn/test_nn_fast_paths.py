"""Inference fast paths: the no-grad deformable conv against a naive formula and the autograd path.

The reference here is written independently of tests/nn/test_dcn.py: every sample is the explicit
four-neighbour bilinear interpolation of Dai et al. (Eqs. 3-4), each neighbour contributing only
when it lies inside the image (zero padding), evaluated with Python floats one point at a time.
"""

from __future__ import annotations

import math

import pytest
import torch
import torch.nn.functional as F

from uadlib.nn import C2fDCNv2, DCNv2
from uadlib.nn.dcn import deform_conv2d
from uadlib.nn.dcn import gather_inference as dcn


def _sample(img: torch.Tensor, y: float, x: float) -> torch.Tensor:
    """Bilinear value of img (C, H, W) at (y, x); neighbours outside the image count as zero."""
    h, w = img.shape[1:]
    out = torch.zeros(img.shape[0], dtype=img.dtype)
    if not (math.isfinite(y) and math.isfinite(x)):
        return out + float("nan") if math.isnan(y) or math.isnan(x) else out
    y0, x0 = math.floor(y), math.floor(x)
    for yy, wy in ((y0, 1 - (y - y0)), (y0 + 1, y - y0)):
        for xx, wx in ((x0, 1 - (x - x0)), (x0 + 1, x - x0)):
            if 0 <= yy < h and 0 <= xx < w:
                out = out + wy * wx * img[:, yy, xx]
    return out


def reference(x, offset, weight, bias, stride, padding, dilation, mask):
    """y(p) = sum_k w_k x(p0 + p_k + dp_k) m_k, built as an explicit im2col matrix, then one einsum."""
    b_sz, c_in, _, _ = x.shape
    c_out, cpg, kh, kw = weight.shape
    groups, taps = c_in // cpg, kh * kw
    g_off = offset.shape[1] // (2 * taps)
    cg = c_in // g_off
    ho, wo = offset.shape[2:]
    col = torch.zeros(b_sz, c_in, taps, ho, wo, dtype=x.dtype)
    for b in range(b_sz):
        for g in range(g_off):
            for k in range(taps):
                a, c = divmod(k, kw)
                for i in range(ho):
                    for j in range(wo):
                        dy = float(offset[b, 2 * (g * taps + k), i, j])
                        dx = float(offset[b, 2 * (g * taps + k) + 1, i, j])
                        y = i * stride[0] - padding[0] + a * dilation[0] + dy
                        xx = j * stride[1] - padding[1] + c * dilation[1] + dx
                        m = 1.0 if mask is None else mask[b, g * taps + k, i, j]
                        col[b, g * cg : (g + 1) * cg, k, i, j] = _sample(x[b, g * cg : (g + 1) * cg], y, xx) * m
    col = col.view(b_sz, groups, cpg, taps, ho, wo)
    out = torch.einsum("bgckij,gock->bgoij", col, weight.view(groups, c_out // groups, cpg, taps))
    out = out.reshape(b_sz, c_out, ho, wo)
    return out if bias is None else out + bias.view(1, -1, 1, 1)


def _out(n, k, s, p, d):
    return (n + 2 * p - d * (k - 1) - 1) // s + 1


def _inputs(
    b=2,
    c_in=4,
    c_out=3,
    hw=(6, 5),
    k=(3, 3),
    s=(1, 1),
    p=(1, 1),
    d=(1, 1),
    groups=1,
    g_off=1,
    spread=1.5,
    modulated=True,
    dtype=torch.float64,
    seed=0,
):
    gen = torch.Generator().manual_seed(seed)
    ho, wo = _out(hw[0], k[0], s[0], p[0], d[0]), _out(hw[1], k[1], s[1], p[1], d[1])
    taps = k[0] * k[1]
    x = torch.randn(b, c_in, *hw, generator=gen, dtype=dtype)
    offset = (torch.rand(b, 2 * g_off * taps, ho, wo, generator=gen, dtype=dtype) * 2 - 1) * spread
    mask = torch.rand(b, g_off * taps, ho, wo, generator=gen, dtype=dtype) if modulated else None
    weight = torch.randn(c_out, c_in // groups, *k, generator=gen, dtype=dtype)
    bias = torch.randn(c_out, generator=gen, dtype=dtype)
    return dict(x=x, offset=offset, weight=weight, bias=bias, stride=s, padding=p, dilation=d, mask=mask)


CASES = {
    "fractional": dict(),
    "outside": dict(spread=6.0),  # samples partly and entirely outside the 6x5 image, on every side
    "stride2": dict(s=(2, 2), hw=(7, 6)),
    "pad0": dict(p=(0, 0), hw=(6, 7)),
    "dilation2": dict(d=(2, 2), p=(2, 2)),
    "groups2": dict(c_in=4, c_out=6, groups=2),
    "offset_groups2": dict(c_in=4, g_off=2),
    "groups2_offset_groups2_stride21": dict(c_in=4, c_out=4, groups=2, g_off=2, s=(2, 1), hw=(7, 5)),
    "kernel2x3": dict(k=(2, 3), p=(0, 1)),
    "kernel1x3_dilated": dict(k=(1, 3), p=(0, 2), d=(1, 2), b=1),
    "dcnv1": dict(modulated=False),
    "single_row": dict(hw=(1, 5), k=(1, 3), p=(0, 1), b=1),
    "single_column": dict(hw=(4, 1), k=(3, 1), p=(1, 0), b=3),
}


def _fast(case):
    """The inference path, called directly (no dispatch involved)."""
    x, w = case["x"], case["weight"]
    groups, g_off = x.shape[1] // w.shape[1], case["offset"].shape[1] // (2 * w.shape[2] * w.shape[3])
    ho, wo = case["offset"].shape[2:]
    with torch.no_grad():
        return dcn._conv_gather_inference(
            x,
            case["offset"],
            w,
            case["bias"],
            case["mask"],
            case["stride"],
            case["padding"],
            case["dilation"],
            groups,
            g_off,
            (ho, wo),
        )


def _geo(case):
    return {k: case[k] for k in ("stride", "padding", "dilation")}


@pytest.mark.parametrize("name", list(CASES))
def test_inference_path_matches_formula_float64(name):
    case = _inputs(**CASES[name])
    ref = reference(case["x"], case["offset"], case["weight"], case["bias"], mask=case["mask"], **_geo(case))
    torch.testing.assert_close(_fast(case), ref, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("name", ["fractional", "outside", "groups2_offset_groups2_stride21", "dcnv1"])
def test_inference_path_float32_matches_autograd_paths(name):
    """Float32: the fast path agrees with both differentiable strategies (<= 1e-5 of the output scale)."""
    case = _inputs(**CASES[name], dtype=torch.float32)
    fast = _fast(case)
    ref64 = reference(
        *(case[k].double() for k in ("x", "offset", "weight", "bias")),
        mask=None if case["mask"] is None else case["mask"].double(),
        **_geo(case),
    )
    scale = ref64.abs().max()
    assert (fast.double() - ref64).abs().max() <= 1e-5 * scale
    for sampling in ("gather", "grid_sample"):
        leaves = {k: case[k].clone().requires_grad_() for k in ("x", "offset", "weight")}
        slow = deform_conv2d(
            leaves["x"],
            leaves["offset"],
            leaves["weight"],
            case["bias"],
            mask=case["mask"],
            sampling=sampling,
            **_geo(case),
        )
        assert (fast - slow.detach()).abs().max() <= 1e-5 * scale, sampling


def test_fraction_is_exact_far_from_the_origin():
    """Offsets are split into integer and fraction before the tap position is added, so the
    fraction keeps float32 precision at any column: on a +-1 pattern the sample is
    (-1)^j0 (1 - 2 t) and a rounding of the absolute coordinate (ulp 2.4e-4 at 4000) would show."""
    w = 4096
    x = (1.0 - 2.0 * (torch.arange(w) % 2)).float().view(1, 1, 1, w)
    offset = torch.zeros(1, 2, 1, w)
    offset[0, 1] = 0.3 + (torch.arange(w) % 3).float()  # dx: fraction 0.3, integer part 0..2
    weight = torch.ones(1, 1, 1, 1)
    with torch.no_grad():
        out = deform_conv2d(x, offset, weight, mask=torch.ones(1, 1, 1, w))
    j0 = (torch.arange(w) + (torch.arange(w) % 3)).double()
    expected = torch.where(j0 + 1 < w, (1 - 2 * (j0 % 2)) * (1 - 2 * 0.3), (1 - 2 * (j0 % 2)) * 0.7)
    expected = torch.where(j0 < w, expected, torch.zeros_like(expected))
    assert (out.view(-1).double() - expected).abs().max() < 1e-6


@pytest.mark.parametrize("name", ["fractional", "offset_groups2", "groups2_offset_groups2_stride21"])
def test_chunking_does_not_change_the_result(monkeypatch, name):
    case = _inputs(**CASES[name], b=3)
    whole = _fast(case)
    for chunk in (5, 60, 200, 10**6):  # sub-row bands, row bands, several images, everything at once
        monkeypatch.setattr(dcn, "_FAST_CHUNK_POINTS", chunk)
        torch.testing.assert_close(_fast(case), whole, rtol=1e-12, atol=1e-12)


def test_nan_and_inf_offsets():
    x, weight = torch.randn(1, 2, 5, 5), torch.randn(3, 2, 3, 3)
    offset = torch.zeros(1, 18, 5, 5)
    offset[0, 4, 2, 2] = float("nan")
    offset[0, 6, 1, 1] = float("inf")
    offset[0, 7, 3, 3] = -float("inf")
    with torch.no_grad():
        out = deform_conv2d(x, offset, weight, padding=1, mask=torch.rand(1, 9, 5, 5))
    assert torch.isnan(out[0, :, 2, 2]).all()
    assert torch.isfinite(out).sum() == out.numel() - 3  # +-inf: that tap is entirely outside, zero


def test_dispatch_and_autograd_semantics(monkeypatch):
    """The fast path runs only without autograd and outside ONNX export, for float32/float64; with
    autograd the differentiable strategies run and gradients are unchanged."""
    calls = []
    real = dcn._conv_gather_inference
    monkeypatch.setattr(dcn, "_conv_gather_inference", lambda *a: calls.append(1) or real(*a))
    case = _inputs(dtype=torch.float32)
    args = (case["x"], case["offset"], case["weight"], case["bias"])
    with torch.no_grad():
        deform_conv2d(*args, mask=case["mask"], padding=1)
        deform_conv2d(*args, mask=case["mask"], padding=1, sampling="grid_sample")  # explicit choice kept
    with torch.inference_mode():
        deform_conv2d(*args, mask=case["mask"], padding=1)
    assert len(calls) == 2
    leaves = [t.clone().requires_grad_() for t in args[:3]]
    out = deform_conv2d(*leaves, case["bias"], mask=case["mask"], padding=1)
    assert len(calls) == 2 and out.grad_fn is not None
    out.sum().backward()
    assert all(t.grad is not None and torch.isfinite(t.grad).all() for t in leaves)
    with torch.no_grad():  # half precision keeps the general gather
        deform_conv2d(*(t.bfloat16() for t in args), mask=case["mask"].bfloat16(), padding=1)
    assert len(calls) == 2


def test_output_is_channels_last_and_input_untouched():
    case = _inputs(dtype=torch.float32)
    before = {k: case[k].clone() for k in ("x", "offset", "mask")}
    out = _fast(case)
    assert out.is_contiguous(memory_format=torch.channels_last)
    for k, v in before.items():
        assert torch.equal(case[k], v), f"{k} was modified"


def _randomise(module: torch.nn.Module, seed: int = 0) -> torch.nn.Module:
    """Non-zero offset predictors and BN statistics, so a block exercises real deformations."""
    gen = torch.Generator().manual_seed(seed)
    for m in module.modules():
        if isinstance(m, DCNv2):
            m.conv_offset.weight.data.normal_(0, 0.3, generator=gen)
            m.conv_offset.bias.data.normal_(0, 1.0, generator=gen)
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.normal_(0, 0.2, generator=gen)
            m.running_var.uniform_(0.5, 1.5, generator=gen)
    return module


@pytest.mark.parametrize("dtype, tol", [(torch.float64, 1e-10), (torch.float32, 1e-5)])
def test_c2f_dcnv2_block_inference_matches_autograd_path(dtype, tol):
    """Block level (C2f-DCNv2, fused and unfused): the inference path against the same block with
    autograd recording (grid_sample below 64 channels), relative to the output scale."""
    torch.manual_seed(0)
    block = _randomise(C2fDCNv2(16, 16, 2, True)).to(dtype).eval()
    x = torch.randn(2, 16, 12, 11, dtype=dtype)
    for fused in (False, True):
        if fused:  # fold every BatchNorm, as DetectionModel.fuse() does
            for m in block.modules():
                if m is not block and callable(getattr(m, "fuse", None)):
                    m.fuse()
        with torch.no_grad():
            fast = block(x)
        slow = block(x.clone().requires_grad_()).detach()
        assert (fast - slow).abs().max() <= tol * slow.abs().max()


def test_dcnv2_block_train_mode_uses_autograd_path():
    blk = _randomise(DCNv2(8, 8, 3)).train()
    x = torch.randn(1, 8, 6, 6, requires_grad=True)
    blk(x).sum().backward()
    assert x.grad is not None and blk.conv.weight.grad is not None and blk.conv_offset.weight.grad is not None


def test_plain_conv_identity_on_the_inference_path():
    """Zero offsets and unit mask: exactly F.conv2d (float64), for stride, dilation and groups."""
    gen = torch.Generator().manual_seed(3)
    x = torch.randn(2, 8, 9, 11, generator=gen, dtype=torch.float64)
    for stride, padding, dilation, groups in ((1, 1, 1, 1), (2, 1, 1, 1), (1, 2, 2, 2), ((2, 1), (0, 1), 1, 4)):
        weight = torch.randn(4, 8 // groups, 3, 3, generator=gen, dtype=torch.float64)
        ref = F.conv2d(x, weight, None, stride, padding, dilation, groups)
        ho, wo = ref.shape[2:]
        with torch.no_grad():
            out = deform_conv2d(
                x,
                torch.zeros(2, 18, ho, wo, dtype=torch.float64),
                weight,
                None,
                stride,
                padding,
                dilation,
                torch.ones(2, 9, ho, wo, dtype=torch.float64),
            )
        torch.testing.assert_close(out, ref, rtol=1e-12, atol=1e-12)
