"""Post-processing: from predicted segments to executable strokes.

:mod:`~paintnet.postprocess.concatenate` links segments into strokes (paper §IV-C);
:mod:`~paintnet.postprocess.modifiers` holds optional, composable stroke modifiers.
"""

from paintnet.postprocess.concatenate import (
    DEFAULT_TAU,
    join_program,
    join_segment_chains,
    join_segments,
    segments_from_program,
)

__all__ = [
    "DEFAULT_TAU",
    "join_program",
    "join_segment_chains",
    "join_segments",
    "segments_from_program",
]
