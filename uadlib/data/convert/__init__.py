"""Converters from common annotation formats into YOLO / YOLO-OBB dataset folders + data.yaml.

=====================  =======================================  ===================
function               input                                    output
=====================  =======================================  ===================
``convert_voc``        VOC XML (bndbox, robndbox, polygon)      YOLO or YOLO-OBB
``convert_coco``       COCO detection JSON                      YOLO
``convert_dota``       DOTA ``labelTxt`` (pixel quadrilaterals) YOLO-OBB
``convert_kitti``      KITTI ``label_2``                        YOLO
``convert_visdrone``   VisDrone-DET ``annotations``             YOLO
=====================  =======================================  ===================

All return the written ``data.yaml``; none downloads anything.
"""

from .coco import convert_coco
from .common import Object
from .dota import DOTA_V1_NAMES, convert_dota
from .kitti import KITTI_NAMES, convert_kitti, convert_visdrone
from .voc import convert_voc

__all__ = [
    "DOTA_V1_NAMES",
    "KITTI_NAMES",
    "Object",
    "convert_coco",
    "convert_dota",
    "convert_kitti",
    "convert_visdrone",
    "convert_voc",
]
