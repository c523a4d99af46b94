"""How much of the plan is its sketch: PCD to the sketch, spray time and strokes by origin.

Issue 22 asks that a plan keep the program it is given; these figures (``plan.json`` ``style``)
say whether it did. The PCD rule is the one the issue's targets are stated in, so a figure in
``plan.json`` can be compared with them directly: it resamples *by index* (not by arc length,
as ``benchmarks/eval_plan.py`` does) and normalises by the part itself (not a run's per-dataset
scale), so it needs no trained run.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from paintnet.errors import InputError
from paintnet.geometry.normalize import make_normalization
from paintnet.program import Program, Timing

PCD_NUM_POSES = 1000

PCD_RULE = (
    "PCD x 1e4 (paintnet.losses.pcd.part_pcd): both programs resampled to pcd_num_poses poses "
    "by index over the whole program (all strokes' poses concatenated, indices "
    "linspace(0, N-1, L) rounded), positions centred on the part's vertex mean and divided by "
    "its largest vertex distance from that mean, unit directions x 0.25; a program against "
    "itself scores 0"
)


def resample_by_index(program: Program, num_poses: int = PCD_NUM_POSES) -> np.ndarray:
    """``(num_poses, 6)`` poses at evenly spread indices of the whole program (repeats allowed
    when it has fewer poses), so long and short programs weigh the same in the PCD."""
    if program.num_poses == 0:
        raise InputError("PCD of an empty program (it has no poses)")
    if num_poses < 1:
        raise ValueError(f"num_poses must be >= 1, got {num_poses}")
    idx = np.linspace(0, program.num_poses - 1, num_poses).round().astype(np.int64)
    return program.poses[idx]


def program_pcd(
    a: Program, b: Program, vertices: np.ndarray, num_poses: int = PCD_NUM_POSES
) -> float:
    """PCD ×10⁴ between two programs of the part with ``vertices`` (mm), by :data:`PCD_RULE`.

    Symmetric; 0 for a program against itself; unchanged when the part and both programs are
    shifted or scaled together. An empty program is an :class:`InputError`.
    """
    from paintnet.losses.pcd import part_pcd  # torch: only when a PCD is asked for

    norm = make_normalization(np.asarray(vertices, dtype=np.float64), "per-mesh")
    pa = norm.poses_to_model(resample_by_index(a, num_poses))
    pb = norm.poses_to_model(resample_by_index(b, num_poses))
    return part_pcd(pa, pb)  # part_pcd already multiplies by 1e4


def sketch_time_share(
    program: Program, timing: Timing, pose_from_sketch: np.ndarray
) -> float | None:
    """Share of the spray time on intervals whose start pose came from the sketch (the gun
    sprays from pose ``i`` to ``i + 1`` as pose ``i`` says); None without spray time."""
    dur = timing.interval_durations_s(program)
    total = float(dur.sum())
    if total <= 0.0:
        return None
    return float(dur[pose_from_sketch[:-1]].sum() / total)


def style_figures(
    program: Program,
    timing: Timing,
    sketch: Program,
    pose_from_sketch: np.ndarray,
    vertices: np.ndarray,
    num_poses: int = PCD_NUM_POSES,
) -> dict[str, Any]:
    """The ``plan.json`` ``style`` block of a final ``program`` planned from ``sketch``.

    ``pose_from_sketch``: ``(N,)`` bool per final pose, True where the pose comes from the
    (edited) sketch. Strokes by origin: ``sketch`` (every pose from the sketch), ``added`` (none:
    the pipeline's added passes, ``strokes.added_passes``) and ``sketch_and_added`` (a sketch
    stroke with poses of other origin: joined with added passes, or bridged between pieces).
    """
    fs = np.asarray(pose_from_sketch, dtype=bool).reshape(-1)
    if len(fs) != program.num_poses:
        raise ValueError(f"{len(fs)} pose origins for {program.num_poses} poses")
    n = program.stroke_lengths
    on = np.bincount(program.stroke_index, fs, program.num_strokes)
    only_sketch = int(((on == n) & (n > 0)).sum())
    only_added = int((on == 0).sum())
    return {
        "sketch_time_share": sketch_time_share(program, timing, fs),
        "pcd_to_sketch": (
            program_pcd(program, sketch, vertices, num_poses) if sketch.num_poses else None
        ),
        "pcd_num_poses": int(num_poses),
        "pcd_rule": PCD_RULE,
        "strokes": {
            "total": program.num_strokes,
            "sketch": only_sketch,
            "sketch_and_added": program.num_strokes - only_sketch - only_added,
            "added": only_added,
        },
    }
