"""Building blocks, each registered by name for the YAML builder."""

from uadlib.nn.activation import activation_factory, make_activation
from uadlib.nn.anchor_head import AnchorDetect
from uadlib.nn.attention import CBAM, CBAMC3, ChannelAttention, SpatialAttention
from uadlib.nn.block import C3, SPP, SPPF, Bottleneck, C2f
from uadlib.nn.conv import Concat, Conv, DWConv, Focus
from uadlib.nn.dcn import DeformConv2d, ModulatedDeformConv2d, deform_conv2d
from uadlib.nn.dcn_block import C2fDCNv2, DCNBottleneck, DCNv2
from uadlib.nn.dyhead import DyDetect, DyHeadBlock, DyHeadTower, DyOBB
from uadlib.nn.head import DFL, OBB, Detect
from uadlib.nn.lw_head import LwDetect
from uadlib.nn.ugdconv import UGDConv1, UGDConv2

__all__ = [
    "CBAM",
    "CBAMC3",
    "DCNv2",
    "DFL",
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
    "DCNBottleneck",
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
    "SpatialAttention",
    "UGDConv1",
    "UGDConv2",
    "activation_factory",
    "deform_conv2d",
    "make_activation",
]
