"""The checkpoint file, re-exported for users of ``paintnet.train.checkpoint``.

The format lives in :mod:`paintnet.model.checkpoint`, below both the trainer and the predictor.
"""

from paintnet.model.checkpoint import BEST, FORMAT, LAST, load_checkpoint, save_checkpoint

__all__ = ["BEST", "FORMAT", "LAST", "load_checkpoint", "save_checkpoint"]
