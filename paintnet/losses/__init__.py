"""Training losses and the pose-wise Chamfer used by evaluation (paper eqs. (1)–(2), §V-B).

Public API: :mod:`paintnet.losses.chamfer` (generic masked Chamfer), :mod:`paintnet.losses.paintnet`
(segment Chamfer, attraction, total loss, PCD core), :mod:`paintnet.losses.multipath`
(multi-path regression baseline) and :mod:`paintnet.losses.pcd` (the PCD metric ×10⁴, shared by
validation, evaluation and the experiments).
"""

from paintnet.losses.chamfer import chamfer_terms, nearest_sq_dist
from paintnet.losses.multipath import multipath_loss, strokes_to_fixed
from paintnet.losses.paintnet import attraction_loss, paintnet_loss, pose_chamfer, segment_chamfer

__all__ = [
    "attraction_loss",
    "chamfer_terms",
    "multipath_loss",
    "nearest_sq_dist",
    "paintnet_loss",
    "pose_chamfer",
    "segment_chamfer",
    "strokes_to_fixed",
]
