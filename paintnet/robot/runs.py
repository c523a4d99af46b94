"""Face-runs: a stroke cut where it turns a corner, so each piece can run from another station.

The synthetic experts (and many real programs) wrap one stroke round several faces of a part; no
single robot base reaches every face, but a cell runs each face from the station (robot or
positioner angle) that faces it, with an air move between. A run ends where the spray direction
has turned more than ``corner_deg`` from the run's first direction; a curved surface is cut into
arcs of at most that turn. Runs never cross strokes. After the stations are chosen, consecutive
runs of one stroke on the same station are joined again (:func:`pieces`), so a stroke is cut only
where the cell really hands it over (or where its wrist would flip at the corner).
"""

from __future__ import annotations

import math

import numpy as np

from paintnet.program import Program


def face_runs(program: Program, corner_deg: float = 50.0, turn_deg: float = 60.0) -> np.ndarray:
    """``(N,)`` run index of every pose: 0-based, contiguous, non-decreasing, within strokes.

    A run ends where the spray direction has turned more than ``corner_deg`` (a corner) or the
    direction of travel more than ``turn_deg`` (the turn at the end of a raster pass) since the
    run began, so one raster pass of a wide face can run from the side nearer to it."""
    d = program.poses[:, 3:6]
    p = program.poses[:, :3]
    cos_max = math.cos(math.radians(corner_deg))
    cos_turn = math.cos(math.radians(turn_deg))
    run = np.zeros(program.num_poses, dtype=np.int64)
    k = -1
    for s, n in zip(program.stroke_starts, program.stroke_lengths):
        k += 1
        ref, travel = d[s], None
        for i in range(int(s), int(s + n)):
            step = p[i] - p[i - 1] if i > s else np.zeros(3)
            length = float(np.linalg.norm(step))
            t = step / length if length > 1e-9 else None
            if i > s and (
                float(d[i] @ ref) < cos_max
                or (travel is not None and t is not None and float(t @ travel) < cos_turn)
            ):
                k += 1
                ref, travel = d[i], None
            elif travel is None and t is not None and i > s + 1:
                travel = t
            run[i] = k
    return run


def run_program(program: Program, run: np.ndarray) -> Program:
    """The program with every run as its own stroke (same poses, same order)."""
    return Program(program.poses, run, np.arange(int(run[-1]) + 1 if len(run) else 0))


def run_stroke(program: Program, run: np.ndarray) -> np.ndarray:
    """``(R,)`` the original stroke of each run."""
    out = np.zeros(int(run[-1]) + 1 if len(run) else 0, dtype=np.int64)
    out[run] = program.stroke_index
    return out


def pieces(
    program: Program, run: np.ndarray, run_station: np.ndarray, cut: set[int] | None = None
) -> np.ndarray:
    """``(N,)`` piece index of every pose: runs of one stroke joined while their station stays
    the same, and cut before every run in ``cut`` (a corner where the wrist would flip)."""
    cut = cut or set()
    st = run_station[run]
    new = np.ones(program.num_poses, dtype=bool)
    if program.num_poses > 1:
        same_stroke = program.stroke_index[1:] == program.stroke_index[:-1]
        same_station = st[1:] == st[:-1]
        run_change = run[1:] != run[:-1]
        cut_here = run_change & np.isin(run[1:], np.fromiter(cut, np.int64, len(cut)))
        new[1:] = ~(same_stroke & same_station & ~cut_here)
    return np.cumsum(new) - 1
