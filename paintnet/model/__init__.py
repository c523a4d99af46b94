"""PaintNet's learned planner: PointNet++ SSG encoder, segment head, fast neighbourhood ops.

Public API lives in :mod:`paintnet.model.build`; trained models are read by
:mod:`paintnet.model.runs` (the one loader) from :mod:`paintnet.model.checkpoint` files.
"""
