import pytest
import torch
import torch.nn.functional as F
from torch import nn

from uadlib import build_model
from uadlib.profile import count_flops_all, count_flops_conv_modules, measure_latency, model_size_mb, profile


def test_conv_flops_by_hand():
    model = nn.Sequential(
        nn.Conv2d(3, 8, 3, padding=1), nn.Conv2d(8, 8, 3, padding=1, groups=4), nn.Flatten(), nn.Linear(8 * 16 * 16, 10)
    )
    expected = 2 * (16 * 16 * 8 * 3 * 9 + 16 * 16 * 8 * 2 * 9 + 10 * 8 * 16 * 16)
    assert count_flops_conv_modules(model, imgsz=16) * 1e9 == pytest.approx(expected)


def test_transposed_conv_flops_by_hand():
    # a 1x1 conv to 4 channels, then kernel 2, stride 2, groups 2: each of the 4 x 8 x 8 input
    # elements meets 6 / 2 = 3 kernels of 2 x 2 (the output is 6 x 16 x 16)
    model = nn.Sequential(nn.Conv2d(3, 4, 1), nn.ConvTranspose2d(4, 6, 2, stride=2, groups=2))
    expected = 2 * (8 * 8 * 4 * 3) + 2 * (4 * 8 * 8) * 3 * 4
    assert count_flops_conv_modules(model, imgsz=8) * 1e9 == pytest.approx(expected)


def test_all_operator_flops_count_pointwise_and_pooling():
    class Tiny(nn.Module):
        def __init__(self):
            super().__init__()
            self.conv = nn.Conv2d(3, 4, 1, bias=False)
            self.pool = nn.MaxPool2d(3, 1, 1)

        def forward(self, x):
            y = self.conv(x)
            return torch.sigmoid(y) * y + self.pool(y)

    hw = 8 * 8
    conv = 2 * hw * 4 * 3
    pointwise = 3 * hw * 4  # sigmoid, mul, add
    pool = hw * 4 * 9
    got = count_flops_all(Tiny(), imgsz=8)
    assert got["gflops"] * 1e9 == pytest.approx(conv + pointwise + pool)
    assert got["gflops_matmul_conv"] * 1e9 == pytest.approx(conv)


def test_profile_yolov8n_reference_conventions():
    p = profile(build_model("yolov8n.yaml", nc=80))
    assert p["params"] == 3157200
    assert p["gflops_conv"] == pytest.approx(8.86, rel=0.02)
    assert p["gflops"] >= p["gflops_conv"]
    assert p["size_mb_fp16"] == pytest.approx(2 * p["params"] / 1e6, rel=0.05)
    assert p["size_mb_fp32"] == pytest.approx(2 * p["size_mb_fp16"], rel=0.05)
    p1 = profile(build_model("yolov8n.yaml", nc=1))
    assert p1["gflops_conv"] == pytest.approx(8.19, rel=0.02)


def test_model_size_counts_fp16_and_fp32_bytes():
    model = nn.Linear(1000, 1000)
    assert model_size_mb(model, torch.float16) == pytest.approx(2 * 1001000 / 1e6, rel=0.01)
    assert model_size_mb(model, torch.float32) == pytest.approx(4 * 1001000 / 1e6, rel=0.01)


def test_latency_is_a_positive_median_and_leaves_the_model_untouched():
    model = build_model("yolov8n.yaml", nc=1).train()
    threads = torch.get_num_threads()
    ms = measure_latency(model, imgsz=64, runs=3, warmup=1, threads=1)
    assert ms > 0 and model.training and torch.get_num_threads() == threads
    assert any(isinstance(m, nn.BatchNorm2d) for m in model.modules())  # fused a copy only


def test_weighted_bag_sums_count_a_multiply_and_an_add_per_value():
    class Bags(nn.Module):
        def __init__(self):
            super().__init__()
            self.table = nn.Parameter(torch.rand(10, 8))
            self.register_buffer("idx", torch.arange(24).remainder(10).view(6, 4))
            self.register_buffer("w", torch.rand(6, 4))

        def forward(self, x):
            return F.embedding_bag(self.idx, self.table, per_sample_weights=self.w, mode="sum") + x.sum()

    got = count_flops_all(Bags(), imgsz=2)["gflops"] * 1e9
    blend = 6 * 8 * (4 + 3)  # 4 multiplies and 3 adds per output value
    other = 3 * 2 * 2 + 6 * 8  # the sum over the input, the broadcast add
    assert got == pytest.approx(blend + other)
