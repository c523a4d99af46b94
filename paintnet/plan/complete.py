"""Coverage completion: added passes where the film falls short, and speeds that level it.

Film is linear in the inverse stroke speeds (:mod:`paintnet.plan.film`), so choosing speeds is
a linear programme: with ``u_k = v_ref / v_k`` (stroke ``k``'s film multiplier)

    minimise   Σ_k w_k L_k u_k / v_ref  +  bare cost · Σ_v a_v s_v  +  keep-out cost · film there
    subject to Σ_k A[v, k] u_k + s_v ≥ target   for every target vertex v,   s_v ≥ 0,
               u_k = 0 (stroke dropped)  or  v_ref / v_max ≤ u_k ≤ v_ref / v_min,

i.e. the shortest spray time that lays the target film everywhere it can (``s_v`` is the
shortfall, priced so that covering is always preferred; ``w_k`` > 1 for added passes, so the
learned strokes are kept wherever they do the job as well). The
either-or bound is handled by solving the relaxation ``0 ≤ u_k ≤ u_max``, dropping strokes
below half the minimum, then re-solving with the rest held within the robot's speed range.

Round 0 offers the sketch's strokes *and* passes over the whole target area (``seed_passes``),
so where learned strokes overlap or wander the programme takes the level passes instead of
adding passes on top of them, and keeps a learned stroke wherever it paints as much for at most
``added_pass_weight`` times less time. Rounds: solve with the current strokes; find the target
vertices still below the target; lay added passes over them and a margin around them
(:func:`paintnet.plan.passes.region_passes`, along the learned strokes' direction there); solve again with everything; repeat until the
coverage goal is met, the rounds are spent or the added-pass budget is reached. Passes the
solution does not use are dropped.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from paintnet.config_keys import JsonConfig
from paintnet.conventions import FOOTPRINT_RADIUS_MM, GUN_SPEED_MM_S
from paintnet.errors import InputError
from paintnet.plan.clearance import PoseCheck
from paintnet.plan.film import FilmOperator
from paintnet.plan.level import LevelStats, level_speeds
from paintnet.plan.passes import TravelHint, region_passes

log = logging.getLogger(__name__)

LP_MARGIN = 1e-3
"""The programme aims this share above the target, so float rounding of a film that the
solution puts exactly at the target does not count it short."""


@dataclass(frozen=True)
class CompleteConfig(JsonConfig):
    """Parameters of :func:`complete_coverage` (mm, mm/s, µm)."""

    CONFIG_NAME = "complete config"

    target_film_um: float = 15.0
    coverage_goal_percent: float = 99.0
    max_added_passes: int = 1000
    rounds: int = 3
    min_speed_mm_s: float = 100.0
    max_speed_mm_s: float = 1000.0
    ref_speed_mm_s: float = GUN_SPEED_MM_S
    spacing_mm: float = 0.7 * FOOTPRINT_RADIUS_MM
    """Band spacing of added passes: 0.7 × the footprint radius (70 mm) leaves less ripple
    between bands than the raster's 100 mm (film CV 0.101 vs 0.112 at 80 mm and 0.123 at 100 mm
    on a held-out cuboid, docs/PLANNING.md) at no cost in spray time: the speeds rise instead."""
    step_mm: float = 20.0
    extend_mm: float = 50.0
    margin_mm: float = 100.0
    added_pass_weight: float = 1.25
    convex_edge_weight: float = 1.25
    """Passes along a convex sharp edge, sprayed along its blended normal (45° off both faces
    of a box edge: outside the tilt cone and unlike any expert, but they paint both faces' rims
    at once) are offered at this multiple of an added pass's weight, so the programme takes one
    only where it saves more than that share of time (0: not offered). Without them window
    0009's plan PCD fell from 214 to 82 (raster 192), but the cycle at the expert's PC threshold
    rose above 1.2 × the expert's spray time on 6 of 16 held-out windows (docs/PLANNING.md)."""
    bare_weight: float = 100.0
    keepout_weight: float = 10.0
    excess_weight: float = 0.0
    """Experimental price on film above ``excess_cap`` × target (0: off). Measured in
    docs/PLANNING.md: it lowers the film CV of a poor sketch on a flat panel but costs coverage
    on a box, so it is off."""
    excess_cap: float = 1.3
    seed_passes: bool = True
    """Round 0 also offers passes over the whole target area (along the learned direction), so
    the programme replaces sketch strokes that overlap badly by level passes instead of laying
    passes over them (film CV 0.415 -> 0.123 and cycle 186 -> 132 s on a held-out cuboid with
    the 200-epoch quick model, docs/PLANNING.md)."""
    lp_max_rows: int = 12000
    lp_polish: int = 2
    level_time_slack: float = 0.03
    """Levelling after the LP (:mod:`paintnet.plan.level`): up to this share more spray time
    for a more even film on the same strokes (0: off). 5 % took the held-out cuboid 0005's film
    CV from 0.109 to 0.084 and window 0007's from 0.418 to 0.379 (raster 0.097 / 0.393), but
    with the face patches and convex-edge passes (206afc4, faa174f) it put the cycle of two of
    16 held-out windows just over 1.2 x the expert's spray time (1.207, 1.201); 3 % keeps them
    at 1.185 / 1.180 for film CV 0.180 / 0.182 instead of 0.169 / 0.172 (raster 0.406 / 0.430;
    docs/PLANNING.md)."""
    level_iterations: int = 400

    def __post_init__(self) -> None:
        if not (math.isfinite(self.target_film_um) and self.target_film_um > 0):
            raise InputError(f"target film must be > 0 µm, got {self.target_film_um!r}")
        if not 0 < self.min_speed_mm_s < self.max_speed_mm_s:
            raise InputError("speed bounds need 0 < min_speed_mm_s < max_speed_mm_s")
        if self.max_added_passes < 0 or self.rounds < 0:
            raise InputError("max_added_passes and rounds must be >= 0")
        for name in ("spacing_mm", "step_mm", "ref_speed_mm_s", "added_pass_weight"):
            if not getattr(self, name) > 0:
                raise InputError(f"complete config: {name} must be positive")
        if not (math.isfinite(self.convex_edge_weight) and self.convex_edge_weight >= 0):
            raise InputError("complete config: convex_edge_weight must be >= 0")
        if not (math.isfinite(self.level_time_slack) and self.level_time_slack >= 0):
            raise InputError(f"level time slack must be >= 0, got {self.level_time_slack!r}")


@dataclass
class Completion:
    """Strokes kept (``(n, 6)`` each), their speeds, and which were added by completion."""

    strokes: list[np.ndarray]
    speeds_mm_s: np.ndarray
    added: np.ndarray
    source_ids: np.ndarray
    """Sketch stroke id of each kept stroke (-1 for added passes)."""
    film_um: np.ndarray
    """Film predicted by the linear operator for the kept strokes and speeds."""
    rounds: list[dict] = field(default_factory=list)
    level: LevelStats | None = None
    """What levelling did (None: not run)."""
    convex_edge: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """Per kept stroke: an added pass along a convex sharp edge (``convex_edge_weight``)."""


def _area_share(mask: np.ndarray, areas: np.ndarray, of: np.ndarray) -> float:
    den = float(areas[of].sum())
    return 100.0 * float(areas[mask & of].sum()) / den if den > 0 else math.nan


def solve_speeds(
    A_t: sparse.csr_matrix,
    lengths_mm: np.ndarray,
    weights: np.ndarray,
    areas_t: np.ndarray,
    target_um: float,
    cfg: CompleteConfig,
    extra_cost: np.ndarray | None = None,
    fixed_off: np.ndarray | None = None,
) -> np.ndarray:
    """Film multipliers ``u`` (0: stroke dropped) from the linear programme (module docstring).

    Large parts: the programme is solved on a seeded sample of ``cfg.lp_max_rows`` target
    vertices (films vary smoothly, so neighbours of sampled vertices follow), then every vertex
    left short is added and it is solved again (``cfg.lp_polish`` times at most).
    """
    from scipy.optimize import linprog

    n_t, n_s = A_t.shape
    target_um = target_um * (1.0 + LP_MARGIN)
    if n_s == 0:
        return np.zeros(0)
    u_min = cfg.ref_speed_mm_s / cfg.max_speed_mm_s
    u_max = cfg.ref_speed_mm_s / cfg.min_speed_mm_s
    time_cost = weights * lengths_mm / cfg.ref_speed_mm_s
    scale = float(time_cost.sum()) or 1.0
    total_area = float(areas_t.sum())
    cost_u = time_cost + (0.0 if extra_cost is None else extra_cost)
    off = np.zeros(n_s, dtype=bool) if fixed_off is None else fixed_off.copy()
    reach = np.asarray(A_t @ np.where(off, 0.0, u_max)).ravel() > 0
    live = np.flatnonzero(reach)  # vertices no stroke reaches are short whatever the speeds
    if len(live) > cfg.lp_max_rows:
        rng = np.random.default_rng(0)
        rows = np.sort(rng.choice(live, cfg.lp_max_rows, replace=False))
        row_scale = float(areas_t[live].sum()) / float(areas_t[rows].sum())
    else:
        rows, row_scale = live, 1.0
    row_w = np.zeros(n_t)
    row_w[rows] = row_scale

    def lp(lo: np.ndarray, hi: np.ndarray, rows: np.ndarray) -> np.ndarray:
        n_r = len(rows)
        w_r = areas_t[rows] * row_w[rows] / (total_area * target_um)
        eye = sparse.identity(n_r, format="csr")
        zero = sparse.csr_matrix((n_r, n_r))
        blocks = [[-A_t[rows], -eye]]
        b = [np.full(n_r, -target_um)]
        c = [cost_u, cfg.bare_weight * scale * w_r]
        if cfg.excess_weight > 0:  # film above the cap: e_v >= film_v - cap
            blocks = [[-A_t[rows], -eye, zero], [A_t[rows], zero, -eye]]
            b.append(np.full(n_r, cfg.excess_cap * target_um))
            c.append(cfg.excess_weight * scale * w_r)
        a = sparse.bmat(blocks, format="csr")
        slack = np.tile([0.0, np.inf], (n_r * (len(c) - 1), 1))
        bounds = np.concatenate([np.stack([lo, hi], 1), slack])
        res = linprog(np.concatenate(c), A_ub=a, b_ub=np.concatenate(b), bounds=bounds,
                      method="highs")  # fmt: skip
        if res.status != 0 or res.x is None:
            log.warning("speed LP did not solve (%s); keeping reference speeds", res.message)
            return np.where(hi > 0, np.clip(1.0, lo, hi), 0.0)
        return res.x[:n_s]

    if len(rows) == 0:
        return np.zeros(n_s)
    hi = np.where(off, 0.0, u_max)
    u = lp(np.zeros(n_s), hi, rows)
    off |= u < 0.5 * u_min
    lo = np.where(off, 0.0, u_min)
    hi = np.where(off, 0.0, u_max)
    u = lp(lo, hi, rows)
    for _ in range(cfg.lp_polish if len(rows) < len(live) else 0):
        film = np.asarray(A_t @ np.clip(u, lo, hi)).ravel()
        short = live[film[live] < target_um / (1.0 + 0.5 * LP_MARGIN)]
        short = np.setdiff1d(short, rows)
        if float(areas_t[short].sum()) <= 1e-3 * total_area:
            break
        row_w[short] = 1.0
        rows = np.union1d(rows, short)
        u = lp(lo, hi, rows)
    return np.where(off, 0.0, np.clip(u, lo, hi))


def _dilate(surface, mask: np.ndarray, within: np.ndarray, radius_mm: float) -> np.ndarray:
    from scipy.spatial import cKDTree

    if not mask.any() or radius_mm <= 0:
        return mask.copy()
    tree = cKDTree(surface.vertices[mask])
    cand = np.flatnonzero(within)
    d, _ = tree.query(surface.vertices[cand], distance_upper_bound=radius_mm)
    out = mask.copy()
    out[cand[np.isfinite(d)]] = True
    return out


def complete_coverage(
    operator: FilmOperator,
    base_strokes: list[np.ndarray],
    base_ids: np.ndarray,
    targets: np.ndarray,
    axes: np.ndarray,
    cfg: CompleteConfig,
    hint: TravelHint | None = None,
    keepout: np.ndarray | None = None,
    forbidden: Callable[[np.ndarray], np.ndarray] | None = None,
    progress: Callable[[str], None] | None = None,
    check: PoseCheck | None = None,
) -> Completion:
    """Speeds for ``base_strokes`` plus added passes (module docstring).

    ``targets``: ``(V,)`` bool evaluation vertices that must reach the target film (paintable,
    outside keep-out zones). ``keepout``: vertices that should get no paint; ``forbidden``: deposit
    points no added pass may aim at; ``check``: added passes keep the nozzle clear of the part
    (:mod:`paintnet.plan.clearance`; None: only the standoff segment is checked).
    """
    surface = operator.surface
    areas = surface.vertex_areas
    tgt = np.flatnonzero(targets)
    strokes = [np.asarray(s) for s in base_strokes]
    added = np.zeros(len(strokes), dtype=bool)
    ids = np.asarray(base_ids, dtype=np.int64)
    sf = operator.stroke_films(_program(strokes), cfg.ref_speed_mm_s)
    A, lengths = sf.matrix, sf.lengths_mm
    rounds: list[dict] = []
    u = np.zeros(len(strokes))
    offsets = (0.0, 0.5, 0.25, 0.75)
    edge = np.zeros(len(strokes), dtype=bool)

    def passes(region: np.ndarray, offset: float) -> tuple[list[np.ndarray], np.ndarray]:
        """Added passes over ``region`` and which of them run along convex edges."""
        kinds = (False, True) if cfg.convex_edge_weight > 0 else (False,)
        out: list[np.ndarray] = []
        flags: list[bool] = []
        for convex in kinds:
            new = region_passes(
                surface, region, axes, cfg.spacing_mm, cfg.step_mm, operator.params.standoff_mm,
                hint, offset, cfg.extend_mm, check=check, convex_edges=convex,
            )  # fmt: skip
            if forbidden is not None:
                new = _drop_forbidden(new, forbidden)
            out += new
            flags += [convex] * len(new)
        return out, np.array(flags, dtype=bool)

    if cfg.seed_passes and cfg.rounds > 0:
        seed, seed_edge = passes(targets, 0.0)
        if seed:
            strokes, added, ids, A, lengths = _with_passes(
                seed, operator, cfg, strokes, added, ids, A, lengths
            )
            edge = np.concatenate([edge, seed_edge])
            offsets = (0.5, 0.25, 0.75, 0.0)  # later rounds fall between the seed's bands
    for r in range(cfg.rounds + 1):
        weights = np.where(added, cfg.added_pass_weight, 1.0)
        weights = np.where(edge, weights * cfg.convex_edge_weight, weights)
        extra = _keepout_cost(A, areas, keepout, lengths, weights, cfg)
        u = solve_speeds(
            A[tgt].tocsr(), lengths, weights, areas[tgt], cfg.target_film_um, cfg, extra
        )
        u = _enforce_budget(u, A, added, areas, tgt, cfg, lengths, weights, extra)
        film = np.asarray(A @ u).ravel()
        short = targets & (film < cfg.target_film_um)
        coverage = 100.0 - _area_share(short, areas, targets)
        info = {
            "round": r,
            "strokes": int((u > 0).sum()),
            "added_passes": int(((u > 0) & added).sum()),
            "candidates": len(strokes),
            "coverage_percent": coverage,
        }
        rounds.append(info)
        if progress:
            progress(
                f"complete round {r}: {info['strokes']} strokes "
                f"({info['added_passes']} added), {coverage:.2f} % of the target area at target"
            )
        if coverage >= cfg.coverage_goal_percent or r == cfg.rounds:
            break
        if int(((u > 0) & added).sum()) >= cfg.max_added_passes:
            break
        region = _dilate(surface, short, targets, cfg.margin_mm)
        new, new_edge = passes(region, offsets[r % len(offsets)])
        if not new:
            break
        strokes, added, ids, A, lengths = _with_passes(
            new, operator, cfg, strokes, added, ids, A, lengths
        )
        edge = np.concatenate([edge, new_edge])
    keep = u > 0
    level = None
    if keep.any():
        u_kept, level = level_speeds(
            A[:, keep], lengths[keep], u[keep], areas, targets, cfg.target_film_um,
            (cfg.ref_speed_mm_s / cfg.max_speed_mm_s, cfg.ref_speed_mm_s / cfg.min_speed_mm_s),
            cfg.ref_speed_mm_s, cfg.level_time_slack, cfg.level_iterations,
            keepout if keepout is not None and keepout.any() else None, LP_MARGIN,
        )  # fmt: skip
        u = u.copy()
        u[keep] = u_kept
        if progress and level.applied:
            progress(
                f"level: film CV {level.film_cv_before:.3f} -> {level.film_cv_after:.3f} for "
                f"{100.0 * (level.spray_time_ratio - 1.0):.1f} % more spray time"
            )
    film = np.asarray(A @ u).ravel()
    speeds = cfg.ref_speed_mm_s / u[keep]
    return Completion(
        [s for s, k in zip(strokes, keep, strict=True) if k],
        speeds,
        added[keep],
        ids[keep],
        film,
        rounds,
        level,
        edge[keep],
    )


def _with_passes(
    new: list[np.ndarray],
    operator: FilmOperator,
    cfg: CompleteConfig,
    strokes: list[np.ndarray],
    added: np.ndarray,
    ids: np.ndarray,
    A: sparse.csc_matrix,
    lengths: np.ndarray,
) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, sparse.csc_matrix, np.ndarray]:
    """The candidates (strokes, added flags, stroke ids, film matrix, lengths) with the passes
    ``new`` appended: added, without a stroke id, their films at the reference speed."""
    nf = operator.stroke_films(_program(new), cfg.ref_speed_mm_s)
    return (
        strokes + new,
        np.concatenate([added, np.ones(len(new), dtype=bool)]),
        np.concatenate([ids, np.full(len(new), -1)]),
        sparse.hstack([A, nf.matrix], format="csc"),
        np.concatenate([lengths, nf.lengths_mm]),
    )


def _program(strokes: list[np.ndarray]):
    from paintnet.program import Program

    return Program.from_strokes(strokes) if strokes else Program.empty()


def _drop_forbidden(
    strokes: list[np.ndarray], forbidden: Callable[[np.ndarray], np.ndarray]
) -> list[np.ndarray]:
    from paintnet.plan.refine import split_runs

    out = []
    for s in strokes:
        ok = ~forbidden(s[:, :3])
        for r in split_runs(ok, np.zeros(len(s), dtype=bool)):
            if r.stop - r.start >= 2:
                out.append(s[r])
    return out


def _keepout_cost(
    A: sparse.csc_matrix,
    areas: np.ndarray,
    keepout: np.ndarray | None,
    lengths: np.ndarray,
    weights: np.ndarray,
    cfg: CompleteConfig,
) -> np.ndarray | None:
    """Cost per unit ``u`` of the paint each stroke lays on keep-out zones."""
    if keepout is None or not keepout.any():
        return None
    ko = np.flatnonzero(keepout)
    a = areas[ko]
    per_stroke = np.asarray(A[ko].T @ a).ravel()  # µm·mm² at u = 1
    scale = float((weights * lengths / cfg.ref_speed_mm_s).sum()) or 1.0
    return cfg.keepout_weight * scale * per_stroke / (float(a.sum()) * cfg.target_film_um)


def _enforce_budget(
    u: np.ndarray,
    A: sparse.csc_matrix,
    added: np.ndarray,
    areas: np.ndarray,
    tgt: np.ndarray,
    cfg: CompleteConfig,
    lengths: np.ndarray,
    weights: np.ndarray,
    extra: np.ndarray | None,
) -> np.ndarray:
    """At most ``max_added_passes`` added passes: keep those laying the most paint on targets."""
    used = np.flatnonzero((u > 0) & added)
    if len(used) <= cfg.max_added_passes:
        return u
    contrib = np.asarray(A[tgt][:, used].T @ areas[tgt]).ravel() * u[used]
    drop = used[np.argsort(-contrib)[cfg.max_added_passes :]]
    off = np.zeros(len(u), dtype=bool)
    off[drop] = True
    off |= u <= 0
    return solve_speeds(
        A[tgt].tocsr(), lengths, weights, areas[tgt], cfg.target_film_um, cfg, extra, off
    )
