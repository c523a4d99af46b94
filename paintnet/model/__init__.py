"""PaintNet's learned planner: PointNet++ SSG encoder, segment head, fast neighbourhood ops.

Public API lives in :mod:`paintnet.model.build`.
"""
