"""Post-processing: from predicted segments to executable strokes.

:mod:`~paintnet.postprocess.concatenate` links segments into strokes (paper §IV-C);
:mod:`~paintnet.postprocess.modifiers` holds optional, composable stroke modifiers;
:mod:`~paintnet.postprocess.join_files` does both on files (``paintnet join``).
"""

from paintnet.postprocess.concatenate import (
    DEFAULT_TAU,
    join_program,
    join_segment_chains,
    join_segments,
    segments_from_program,
)
from paintnet.postprocess.join_files import join_normalization, join_trajectory_file
from paintnet.postprocess.modifiers import (
    approach_retract_poses,
    build_modifiers,
    compose,
    drop_short_strokes,
    gun_off_travel_mm,
    order_strokes,
    resample_strokes,
    smooth_strokes,
)

__all__ = [
    "DEFAULT_TAU",
    "approach_retract_poses",
    "build_modifiers",
    "compose",
    "drop_short_strokes",
    "gun_off_travel_mm",
    "join_normalization",
    "join_program",
    "join_segment_chains",
    "join_segments",
    "join_trajectory_file",
    "order_strokes",
    "resample_strokes",
    "segments_from_program",
    "smooth_strokes",
]
