"""What the CPU offers reduced precision: its model name and the instruction-set flags that speed bf16 and int8.

Read from ``/proc/cpuinfo`` (Linux); elsewhere the flags are unknown and read as absent, so the
automatic choice stays at fp32. Every speed figure uadlib prints names these flags, since machines
of one kind do not all have the same CPU.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

# The flags that decide reduced-precision speed: AVX-512, its bf16 and VNNI (int8 dot products), and AMX.
FLAGS = ("avx2", "avx512f", "avx512_bf16", "avx512_vnni", "avx_vnni", "amx_bf16", "amx_int8")


@dataclass(frozen=True)
class CpuInfo:
    model: str
    flags: frozenset[str]

    @property
    def native_bf16(self) -> bool:
        """bf16 arithmetic in hardware (AVX-512 BF16 or AMX): where OpenVINO's bf16 is faster than fp32."""
        return bool({"avx512_bf16", "amx_bf16"} & self.flags)

    @property
    def int8_dot(self) -> bool:
        """int8 dot-product instructions (VNNI or AMX): where int8 kernels beat fp32 ones."""
        return bool({"avx512_vnni", "avx_vnni", "amx_int8"} & self.flags)

    def describe(self) -> str:
        """``MODEL (avx2 yes, avx512f no, ...)``: the line benchmarks and docs print beside their figures."""
        marks = ", ".join(f"{f} {'yes' if f in self.flags else 'no'}" for f in FLAGS)
        return f"{self.model} ({marks})"


def parse_cpuinfo(text: str) -> CpuInfo:
    """The first processor's model name and flags (the subset :data:`FLAGS`) from /proc/cpuinfo's text."""
    model, flags = "unknown CPU", frozenset[str]()
    for line in text.splitlines():
        key, _, value = line.partition(":")
        key = key.strip()
        if key == "model name" and model == "unknown CPU":
            model = value.strip()
        elif key == "flags" and not flags:
            flags = frozenset(value.split()) & frozenset(FLAGS)
    return CpuInfo(model, flags)


@lru_cache(maxsize=1)
def cpu_info() -> CpuInfo:
    try:
        return parse_cpuinfo(Path("/proc/cpuinfo").read_text())
    except OSError:
        return CpuInfo("unknown CPU", frozenset())
