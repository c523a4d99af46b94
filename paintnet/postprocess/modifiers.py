"""Optional stroke modifiers: pure ``Program -> Program`` functions and :func:`compose`.

Each modifier takes a :class:`~paintnet.program.Program` in mm and returns a new one; none
mutates its input. Bind parameters with :func:`functools.partial` (or use
:func:`build_modifiers`) and chain them with :func:`compose`::

    clean = compose(partial(drop_short_strokes, min_length_mm=50),
                    partial(resample_strokes, spacing_mm=10), order_strokes)

Gun-off moves are **not** poses of a Program: a Program holds only gun-on strokes, so simulation,
metrics and the ``paintnet`` format never see travel moves. Exporters add the approach and retract
moves themselves from :func:`approach_retract_poses` (robot formats do, with an option).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from functools import partial, reduce

import numpy as np

from paintnet.geometry.poses import unit_rows
from paintnet.program import Program

log = logging.getLogger(__name__)

Modifier = Callable[[Program], Program]


def compose(*steps: Modifier) -> Modifier:
    """Apply ``steps`` left to right."""
    return lambda program: reduce(lambda p, f: f(p), steps, program)


def _rebuild(strokes: list[np.ndarray], ids: list[int]) -> Program:
    return Program.from_strokes(strokes, ids) if strokes else Program.empty()


def drop_short_strokes(program: Program, min_length_mm: float) -> Program:
    """Keep strokes whose deposit-point path is at least ``min_length_mm`` long (ids kept)."""
    lengths = program.stroke_path_lengths_mm()
    keep = np.flatnonzero(lengths >= min_length_mm)
    if len(keep) < program.num_strokes:
        log.info(
            "dropped %d stroke(s) shorter than %g mm",
            program.num_strokes - len(keep),
            min_length_mm,
        )
    strokes = program.strokes()
    return _rebuild([strokes[k] for k in keep], [int(program.stroke_ids[k]) for k in keep])


def resample_stroke(stroke: np.ndarray, spacing_mm: float) -> np.ndarray:
    """One stroke resampled uniformly in arc length, poses at most ``spacing_mm`` apart.

    Both end poses are kept; positions and directions are interpolated linearly along the path
    and directions re-normalised. Strokes of zero length are returned unchanged.
    """
    if spacing_mm <= 0:
        raise ValueError(f"spacing_mm must be positive, got {spacing_mm}")
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(stroke[:, :3], axis=0), axis=1))])
    if len(stroke) < 2 or s[-1] <= 0:
        return stroke.copy()
    n = int(np.ceil(s[-1] / spacing_mm)) + 1
    t = np.linspace(0.0, s[-1], n)
    # Repeated arc-length values (standing still) are fine for interp once made increasing.
    keep = np.concatenate([[True], np.diff(s) > 0])
    out = np.stack([np.interp(t, s[keep], stroke[keep, i]) for i in range(6)], axis=1)
    out[:, 3:6] = unit_rows(out[:, 3:6])
    return out


def resample_strokes(program: Program, spacing_mm: float) -> Program:
    """Every stroke resampled to a pose spacing of at most ``spacing_mm`` (see resample_stroke)."""
    return _rebuild(
        [resample_stroke(s, spacing_mm) for s in program.strokes()],
        [int(i) for i in program.stroke_ids],
    )


def smooth_strokes(program: Program, sigma_poses: float = 2.0, keep_ends: bool = True) -> Program:
    """Gaussian smoothing along each stroke (σ in poses); directions re-normalised afterwards.

    The reference smooths directions and leaves them non-unit, which breaks every Euler export;
    here they are re-normalised. ``keep_ends`` pins each stroke's first and last pose so strokes
    do not shrink.
    """
    from scipy.ndimage import gaussian_filter1d

    if sigma_poses <= 0:
        return program
    out = []
    for s in program.strokes():
        if len(s) < 3:
            out.append(s.copy())
            continue
        sm = gaussian_filter1d(s, sigma_poses, axis=0, mode="nearest")
        if keep_ends:
            sm[[0, -1]] = s[[0, -1]]
        sm[:, 3:6] = unit_rows(sm[:, 3:6])
        out.append(sm)
    return _rebuild(out, [int(i) for i in program.stroke_ids])


def gun_off_travel_mm(program: Program) -> float:
    """Total straight-line travel between one stroke's last pose and the next one's first (mm)."""
    strokes = program.strokes()
    return float(
        sum(np.linalg.norm(b[0, :3] - a[-1, :3]) for a, b in zip(strokes[:-1], strokes[1:]))
    )


def order_strokes(
    program: Program, start_mm: np.ndarray | None = None, allow_reverse: bool = True
) -> Program:
    """Reorder (and optionally reverse) strokes with a nearest-neighbour tour of gun-off travel.

    The tour starts with the stroke end nearest ``start_mm`` (default: the first stroke as given)
    and repeatedly goes to the nearest free stroke end. Stroke ids travel with their strokes.
    Distances are between deposit points, which move like the nozzle for a fixed standoff.
    """
    strokes = program.strokes()
    n = len(strokes)
    if n < 2:
        return program
    firsts = np.array([s[0, :3] for s in strokes])
    lasts = np.array([s[-1, :3] for s in strokes])
    free = np.ones(n, dtype=bool)
    if start_mm is None:
        cur, rev = 0, False
    else:
        d0 = np.linalg.norm(firsts - start_mm, axis=1)
        d1 = np.linalg.norm(lasts - start_mm, axis=1) if allow_reverse else np.full(n, np.inf)
        cur, rev = (
            (int(np.argmin(d0)), False) if d0.min() <= d1.min() else (int(np.argmin(d1)), True)
        )
    tour = [(cur, rev)]
    free[cur] = False
    pos = firsts[cur] if rev else lasts[cur]
    for _ in range(n - 1):
        d0 = np.where(free, np.linalg.norm(firsts - pos, axis=1), np.inf)
        d1 = (
            np.where(free, np.linalg.norm(lasts - pos, axis=1), np.inf)
            if allow_reverse
            else d0 + np.inf
        )
        if d0.min() <= d1.min():
            cur, rev = int(np.argmin(d0)), False
        else:
            cur, rev = int(np.argmin(d1)), True
        tour.append((cur, rev))
        free[cur] = False
        pos = firsts[cur] if rev else lasts[cur]
    return _rebuild(
        [strokes[k][::-1].copy() if r else strokes[k] for k, r in tour],
        [int(program.stroke_ids[k]) for k, _ in tour],
    )


def approach_retract_poses(program: Program, clearance_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """Gun-off poses ``(S, 6)`` before and after each stroke, ``clearance_mm`` back along −d.

    Each is the stroke's first (last) pose moved back along its own spray axis, so the gun
    approaches and leaves straight along the spray direction with the nozzle ``standoff +
    clearance`` from the surface. They are returned separately because a Program holds only
    gun-on poses.
    """
    strokes = program.strokes()
    if not strokes:
        return np.zeros((0, 6)), np.zeros((0, 6))
    first = np.array([s[0] for s in strokes])
    last = np.array([s[-1] for s in strokes])
    first[:, :3] -= clearance_mm * first[:, 3:6]
    last[:, :3] -= clearance_mm * last[:, 3:6]
    return first, last


def build_modifiers(
    min_length_mm: float | None = None,
    spacing_mm: float | None = None,
    smooth_sigma_poses: float | None = None,
    order: bool = False,
) -> Modifier:
    """The usual chain, in this order: drop short, resample, smooth, order (each optional)."""
    steps: list[Modifier] = []
    if min_length_mm:
        steps.append(partial(drop_short_strokes, min_length_mm=min_length_mm))
    if spacing_mm:
        steps.append(partial(resample_strokes, spacing_mm=spacing_mm))
    if smooth_sigma_poses:
        steps.append(partial(smooth_strokes, sigma_poses=smooth_sigma_poses))
    if order:
        steps.append(order_strokes)
    return compose(*steps)
