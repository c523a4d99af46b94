"""Area pacing: the learned strokes re-spaced so that per-pose timing sprays each stretch of
path for as long as the surface it serves needs.

Under per-pose timing every interval of a program gets the same time, so the gun's pace is set
by how densely the network placed its poses. A set-predicting network (a fixed K* of segments,
trained by Chamfer distance) does not place them by area: on the `cpu` cuboid model the number
of predicted poses aimed along each axis is nearly the same on every part, whatever the size of
its faces, and the faces that got too few poses come out thin (docs/TRAINING.md, "Why the
learned program's PC stays low"). Pacing keeps the paths (every pose lies on the learned
polyline, strokes and their order are kept) and the number of intervals — so the spray time
under per-pose timing is unchanged — and moves the poses along each stroke so that the time
spent on a stretch is proportional to the paintable area it serves:

1. every stroke is sampled every ``spacing_mm`` of its length (the fine poses);
2. every surface sample (a point of the part with its outward normal and the area it stands
   for; :func:`paintnet.predict.pace_surface` draws them) is served by its nearest fine pose in
   a 6-D distance (deposit point, plus ``direction_weight_mm`` × the gap between the spray
   direction and the sample's inward normal, so a pose near an edge does not claim the face it
   does not face), within ``reach_mm``; a pose's weight is the area of the samples it serves;
3. the weights are smoothed along the stroke (σ ``smooth_mm``); each interval's time weight is
   the mean of its two poses' weights, floored at the mean over
   ``max_speedup`` (a stretch that serves nothing — a pass running off the part — is crossed at
   most that much faster than average);
4. the program's intervals are shared among strokes by their total weight (largest remainder,
   at least one each), and each stroke's poses are placed at equal steps of its cumulative
   weight, on its own polyline (directions interpolated and re-normalised).

It needs the part's surface (points, outward unit normals, areas), so it applies to predictions
for meshes, not point clouds. Pure function: arrays in, a new Program out.
"""

from __future__ import annotations

import math

import numpy as np

from paintnet.errors import InputError
from paintnet.geometry.poses import unit_rows
from paintnet.program import Program

PACE_RULES = ("area", "none")
"""``area``: :func:`pace_by_area`; ``none``: the poses where the network put them."""
SPACING_MM = 10.0
DIRECTION_WEIGHT_MM = 200.0
MAX_SPEEDUP = 4.0
SMOOTH_MM = 30.0
"""σ of the Gaussian that smooths the weights along a stroke: a sample goes to one fine pose,
so unsmoothed weights flicker at the scale of the samples' spacing (about 10 mm,
``paintnet.predict.PACE_SAMPLE_MM2``), far below the spray footprint's (100 mm radius) that the
film averages over."""
REACH_FOOTPRINTS = 2.0
"""``reach_mm`` in spray-footprint radii: a sample farther than this from every pose is served
by none (the defaults were chosen on 8 cuboid test parts, docs/TRAINING.md)."""


def serving_weights(
    fine_poses: np.ndarray,
    points_mm: np.ndarray,
    normals: np.ndarray,
    areas_mm2: np.ndarray,
    reach_mm: float,
    direction_weight_mm: float = DIRECTION_WEIGHT_MM,
) -> np.ndarray:
    """``(P,)`` area (mm²) of the surface samples each pose serves (nearest in 6-D, module doc)."""
    from scipy.spatial import cKDTree

    if len(fine_poses) == 0 or len(points_mm) == 0:
        return np.zeros(len(fine_poses))
    w = float(direction_weight_mm)
    gun = np.concatenate([fine_poses[:, :3], w * unit_rows(fine_poses[:, 3:])], axis=1)
    surf = np.concatenate([points_mm, -w * np.asarray(normals, dtype=np.float64)], axis=1)
    dist, idx = cKDTree(gun).query(surf, distance_upper_bound=reach_mm, workers=-1)
    served = np.isfinite(dist)
    return np.bincount(idx[served], weights=areas_mm2[served], minlength=len(fine_poses))


def _arc(stroke: np.ndarray) -> np.ndarray:
    """Arc length (mm) of every pose along the stroke's deposit-point polyline."""
    step = np.linalg.norm(np.diff(stroke[:, :3], axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(step)])


def _interp_poses(q: np.ndarray, arc: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Poses at arc positions ``q`` along ``(arc, poses)`` (linear between poses, so on the
    polyline; directions re-normalised)."""
    out = np.stack([np.interp(q, arc, poses[:, i]) for i in range(6)], axis=1)
    out[:, 3:] = unit_rows(out[:, 3:])
    return out


def _smooth_within(w: np.ndarray, sid: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian smoothing of ``w`` (σ in samples) that never mixes runs of equal ``sid``: a
    normalised convolution (weights and a mask smoothed alike, zero-padded between runs)."""
    from scipy.ndimage import gaussian_filter1d

    if sigma <= 0 or len(w) < 2:
        return w
    pad = int(math.ceil(4 * sigma)) + 1
    new_run = np.concatenate([[False], sid[1:] != sid[:-1]])
    pos = np.arange(len(w)) + pad * np.cumsum(new_run)  # each run shifted past a zero gap
    size = int(pos[-1]) + 1
    num, den = np.zeros(size), np.zeros(size)
    num[pos], den[pos] = w, 1.0
    num = gaussian_filter1d(num, sigma, mode="constant", truncate=4.0)
    den = gaussian_filter1d(den, sigma, mode="constant", truncate=4.0)
    return num[pos] / den[pos]


def _runs(sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For runs of ``sizes`` consecutive items: each item's run and its rank within the run."""
    run = np.repeat(np.arange(len(sizes)), sizes)
    return run, np.arange(int(sizes.sum())) - np.repeat(np.cumsum(sizes) - sizes, sizes)


def _share(weights: np.ndarray, total: int) -> np.ndarray:
    """``total`` integer intervals shared in proportion to ``weights``, at least 1 each."""
    n = len(weights)
    base = np.ones(n, dtype=np.int64)
    rest = total - n
    if rest <= 0:
        return base
    quota = rest * weights / weights.sum()
    k = np.floor(quota).astype(np.int64)
    left = rest - int(k.sum())
    k[np.argsort(-(quota - k), kind="stable")[:left]] += 1
    return base + k


def pace_by_area(
    program: Program,
    points_mm: np.ndarray,
    normals: np.ndarray,
    areas_mm2: np.ndarray,
    reach_mm: float,
    spacing_mm: float = SPACING_MM,
    direction_weight_mm: float = DIRECTION_WEIGHT_MM,
    max_speedup: float = MAX_SPEEDUP,
    smooth_mm: float = SMOOTH_MM,
) -> Program:
    """``program`` with its poses re-spaced along every stroke (module docstring).

    ``points_mm``, ``normals``, ``areas_mm2``: surface samples, their outward unit normals and
    the area each stands for. Strokes of one pose or of zero length are kept as they are; the result
    has the same strokes (ids), end poses and number of intervals as ``program``.
    """
    if not (math.isfinite(smooth_mm) and smooth_mm >= 0):
        raise InputError(f"area pacing: smooth_mm must be >= 0, got {smooth_mm!r}")
    for name, v in (("reach_mm", reach_mm), ("spacing_mm", spacing_mm)):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"area pacing: {name} must be positive, got {v!r}")
    if not (math.isfinite(max_speedup) and max_speedup >= 1):
        raise InputError(f"area pacing: max_speedup must be >= 1, got {max_speedup!r}")
    strokes = program.strokes()
    lengths = program.stroke_path_lengths_mm()
    movable = np.flatnonzero((program.stroke_lengths >= 2) & (lengths > 1e-9))
    if not len(movable):
        return program
    # All movable strokes at once on one arc axis: stroke k spans [offset_k, offset_k + L_k],
    # the strokes a gap apart, so interpolation never mixes two strokes (every query lies
    # inside one stroke's span) and the Python cost does not grow with the stroke count.
    L = lengths[movable]
    gap = float(L.max()) + 1.0
    offset = np.concatenate([[0.0], np.cumsum(L + gap)[:-1]])
    orig = [strokes[k] for k in movable]
    orig_arc = np.concatenate(
        [o + _arc(st) for o, st in zip(offset, orig, strict=True)]
    )  # fmt: skip
    orig_poses = np.concatenate(orig)
    keep = np.concatenate([[True], np.diff(orig_arc) > 0])  # standing still: one pose of a run
    orig_arc, orig_poses = orig_arc[keep], orig_poses[keep]

    m = np.ceil(L / spacing_mm).astype(np.int64) + 1  # fine poses per stroke
    sid, local = _runs(m)
    fine_arc = offset[sid] + local / (m[sid] - 1) * L[sid]
    fine = _interp_poses(fine_arc, orig_arc, orig_poses)
    weights = serving_weights(
        fine, points_mm, normals, np.asarray(areas_mm2, np.float64), reach_mm, direction_weight_mm
    )
    weights = _smooth_within(weights, sid, smooth_mm / spacing_mm)
    inner = sid[1:] == sid[:-1]  # fine intervals inside a stroke
    w_iv = 0.5 * (weights[1:] + weights[:-1])[inner]
    iv_sid = sid[1:][inner]
    mean = float(w_iv.mean())
    w_iv = np.maximum(w_iv, mean / max_speedup if mean > 0 else 1.0)
    totals = np.bincount(iv_sid, weights=w_iv, minlength=len(L))
    counts = _share(totals, int((program.stroke_lengths[movable] - 1).sum()))
    # cumulative weight at every fine pose, strokes one unit of weight apart
    starts = np.cumsum(m) - m
    cum = np.zeros(len(fine_arc))
    cum[1:][inner] = w_iv
    cum[starts[1:]] = 1.0
    cum = np.cumsum(cum)
    q_sid, q_local = _runs(counts + 1)
    c0 = cum[starts]
    q_cum = c0[q_sid] + q_local / counts[q_sid] * totals[q_sid]
    paced = _interp_poses(np.interp(q_cum, cum, fine_arc), orig_arc, orig_poses)
    out = list(strokes)
    for k, piece in zip(movable.tolist(), np.split(paced, np.cumsum(counts + 1)[:-1]), strict=True):
        piece[[0, -1]] = strokes[k][[0, -1]]
        out[k] = piece
    return Program.from_strokes(out, [int(i) for i in program.stroke_ids])
