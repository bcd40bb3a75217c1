"""Building blocks, each registered by name for the YAML builder."""

from uadlib.nn import transposed as _transposed  # noqa: F401  (registers nn.ConvTranspose2d)
from uadlib.nn import v6_rep as _v6_rep  # noqa: F401  (registers BiC)
from uadlib.nn.activation import activation_factory, make_activation
from uadlib.nn.anchor_head import AnchorDetect
from uadlib.nn.attention import CBAM, CBAMC3, ChannelAttention, SpatialAttention
from uadlib.nn.attention_zoo import GAM, CoordAtt, ShuffleAttention
from uadlib.nn.block import C3, SPP, SPPF, Bottleneck, C2f
from uadlib.nn.c3k2 import C3k, C3k2
from uadlib.nn.conv import Concat, Conv, DWConv, Focus
from uadlib.nn.dcn import DeformConv2d, ModulatedDeformConv2d, deform_conv2d
from uadlib.nn.dcn_block import C2fDCNv2, DCNBottleneck, DCNv2
from uadlib.nn.dyhead import DyDetect, DyHeadBlock, DyHeadTower, DyOBB
from uadlib.nn.elan_tiny import MP, SP, IDetect
from uadlib.nn.gelan import ELAN1, SPPELAN, AConv, ADown, DDetect, RepBottleneck, RepConv, RepCSP, RepNCSPELAN4
from uadlib.nn.gold_yolo import (
    AdvPoolFusion,
    ChannelSlice,
    EffiDeHead,
    HighIFM,
    InjectionMultiSum,
    LowIFM,
    PyramidPoolAgg,
    RepBlock,
    RepVGGBlock,
    SimCSPSPPF,
    SimFusion3in,
    SimFusion4in,
)
from uadlib.nn.head import DFL, OBB, Detect
from uadlib.nn.head10 import V10Detect
from uadlib.nn.head11 import Detect11
from uadlib.nn.lw_head import LwDetect
from uadlib.nn.obb_heads import LADHOBB, LSCDOBB, LSDECDOBB, DEConv
from uadlib.nn.psa import C2PSA, Attention, PSABlock
from uadlib.nn.ugdconv import UGDConv1, UGDConv2
from uadlib.nn.v10 import CIB, PSA, C2fCIB, RepVGGDW, SCDown

__all__ = [
    "AdvPoolFusion",
    "ChannelSlice",
    "EffiDeHead",
    "HighIFM",
    "InjectionMultiSum",
    "LowIFM",
    "PyramidPoolAgg",
    "RepBlock",
    "RepVGGBlock",
    "SimCSPSPPF",
    "SimFusion3in",
    "SimFusion4in",
    "IDetect",
    "MP",
    "SP",
    "C2PSA",
    "ELAN1",
    "SPPELAN",
    "AConv",
    "ADown",
    "Attention",
    "C3k",
    "DDetect",
    "C3k2",
    "Detect11",
    "CIB",
    "C2fCIB",
    "PSA",
    "RepVGGDW",
    "SCDown",
    "V10Detect",
    "PSABlock",
    "RepBottleneck",
    "RepCSP",
    "RepConv",
    "RepNCSPELAN4",
    "CBAM",
    "CBAMC3",
    "DCNv2",
    "DFL",
    "GAM",
    "LADHOBB",
    "LSCDOBB",
    "LSDECDOBB",
    "OBB",
    "SPP",
    "SPPF",
    "AnchorDetect",
    "Bottleneck",
    "C2f",
    "C2fDCNv2",
    "C3",
    "ChannelAttention",
    "Concat",
    "Conv",
    "CoordAtt",
    "DCNBottleneck",
    "DEConv",
    "DWConv",
    "DeformConv2d",
    "Detect",
    "DyDetect",
    "DyHeadBlock",
    "DyHeadTower",
    "DyOBB",
    "Focus",
    "LwDetect",
    "ModulatedDeformConv2d",
    "ShuffleAttention",
    "SpatialAttention",
    "UGDConv1",
    "UGDConv2",
    "activation_factory",
    "deform_conv2d",
    "make_activation",
]
