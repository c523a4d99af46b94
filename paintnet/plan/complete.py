"""Coverage completion: speeds along the edited sketch, and passes only where it falls short.

Film is linear in the inverse speeds (:mod:`paintnet.plan.film`), so choosing speeds is a
linear programme. Every candidate stroke is cut into pieces of ~``piece_mm``
(:mod:`paintnet.plan.pieces`), each with its own film multiplier ``u_p = v_ref / v_p``:

    minimise   Σ_p w_p L_p u_p / v_ref  +  bare cost · Σ_v a_v s_v  +  keep-out cost · film there
    subject to Σ_p A[v, p] u_p + s_v ≥ target   for every target vertex v,   s_v ≥ 0,
               u_j ≤ r · u_i and u_i ≤ r · u_j  for neighbouring pieces i, j of a stroke,
               a stroke dropped whole (all u_p = 0)  or  v_ref / v_max ≤ u_p ≤ v_ref / v_min,

i.e. the shortest spray time that lays the target film everywhere it can (``s_v`` is the
shortfall, priced so that covering is always preferred; ``w_p`` > 1 on added passes, so the
sketch's strokes are kept wherever they do the job as well), with a stroke's speed changing
along it by at most ``speed_ratio`` per piece. The either-or bound is handled by solving the
relaxation ``0 ≤ u_p ≤ u_max``, dropping the strokes none of whose pieces reach half the
minimum, then re-solving with the rest held within the robot's speed range.

Round 0 offers the edited sketch alone (``seed_passes``: also passes over the whole target
area, so the programme may replace sketch strokes by them). Rounds: solve; find the target
vertices still below the target; lay added passes over them and a margin around them
(:func:`paintnet.plan.passes.region_passes`, along the sketch's direction there); solve again
with everything; repeat until the coverage goal is met, the rounds are spent or the added-pass
budget is reached. Passes the solution does not use are dropped; added passes that only
over-paint at their ends are trimmed there (the sketch's strokes are never cut). The plan then
joins and re-times the kept strokes (:func:`retime`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from paintnet.config_keys import JsonConfig
from paintnet.conventions import AIR_SPEED_MM_S, FOOTPRINT_RADIUS_MM, GUN_SPEED_MM_S
from paintnet.errors import InputError
from paintnet.plan.clearance import PoseCheck
from paintnet.plan.film import FilmOperator
from paintnet.plan.level import LevelStats, level_speeds
from paintnet.plan.passes import TravelHint, region_passes
from paintnet.plan.pieces import cut_pieces, link_rows, span_speeds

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
    seed_passes: bool = False
    """Round 0 also offers passes over the whole target area, so the programme may replace
    sketch strokes by level passes (film CV 0.415 -> 0.123 on a held-out cuboid with the
    200-epoch quick model, docs/PLANNING.md). Off: the plan edits its sketch and adds passes
    only where the edited sketch leaves film short; with seeding it kept 0-6 of a sketch's
    strokes and replaced the rest, the expert's own program included (docs/PLANNING.md)."""
    piece_mm: float = 100.0
    """Strokes are cut into pieces of about this length, each with its own speed
    (:mod:`paintnet.plan.pieces`)."""
    speed_ratio: float = 1.2
    """Neighbouring pieces of a stroke differ in speed by at most this factor."""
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
    level_iterations: int = 1000
    level_min_extra_s: float = 1.0
    """Levelling may spend at least this much more spray time than the LP, whatever the slack:
    3 % of a small part's 3 s is 0.1 s, too little to move a pass. A 100 x 70 x 25 mm pocket
    with 5 mm walls (LP 3.6 s): film CV 0.303 -> 0.223 (raster 0.255) for 0.9 s more; a
    120 x 80 x 3 mm plate 0.079 -> 0.039 (docs/PLANNING.md, "Thin and small features"). Parts
    whose LP takes over 33 s keep the 3 % (0: the slack alone)."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.target_film_um) and self.target_film_um > 0):
            raise InputError(f"target film must be > 0 µm, got {self.target_film_um!r}")
        if not 0 < self.min_speed_mm_s < self.max_speed_mm_s:
            raise InputError("speed bounds need 0 < min_speed_mm_s < max_speed_mm_s")
        if self.max_added_passes < 0 or self.rounds < 0:
            raise InputError("max_added_passes and rounds must be >= 0")
        if not (math.isfinite(self.speed_ratio) and self.speed_ratio >= 1.0):
            raise InputError(f"complete config: speed_ratio must be >= 1, got {self.speed_ratio!r}")
        for name in ("spacing_mm", "step_mm", "ref_speed_mm_s", "added_pass_weight", "piece_mm"):
            if not getattr(self, name) > 0:
                raise InputError(f"complete config: {name} must be positive")
        if not (math.isfinite(self.convex_edge_weight) and self.convex_edge_weight >= 0):
            raise InputError("complete config: convex_edge_weight must be >= 0")
        if not (math.isfinite(self.level_min_extra_s) and self.level_min_extra_s >= 0):
            raise InputError(f"level_min_extra_s must be >= 0, got {self.level_min_extra_s!r}")
        if not (math.isfinite(self.level_time_slack) and self.level_time_slack >= 0):
            raise InputError(f"level time slack must be >= 0, got {self.level_time_slack!r}")


@dataclass
class Completion:
    """Strokes kept (``(n, 6)`` each), their per-pose speeds, and which were added."""

    strokes: list[np.ndarray]
    pose_speeds_mm_s: list[np.ndarray]
    """Per stroke, the speed leaving each pose (``Timing.per_pose_speed``'s convention)."""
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

    def timing(self, air_speed_mm_s: float = AIR_SPEED_MM_S):
        """The strokes' :class:`~paintnet.program.Timing`, in this order."""
        from paintnet.program import Timing

        v = np.concatenate(self.pose_speeds_mm_s) if self.strokes else np.zeros(0)
        return Timing.per_pose_speed(v.tolist(), air_speed_mm_s)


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
    links: np.ndarray | None = None,
    groups: np.ndarray | None = None,
    drop: bool = True,
) -> np.ndarray:
    """Film multipliers ``u`` (0: dropped) from the linear programme (module docstring), one
    per column of ``A_t`` (a piece of a stroke, :mod:`paintnet.plan.pieces`).

    ``links`` ``(M, 2)``: neighbouring pieces of one stroke, held within ``cfg.speed_ratio``
    of each other's speed; ``groups`` ``(n,)``: the stroke of each piece — a stroke is dropped
    (all its pieces) when the relaxation uses none of its pieces at half the minimum;
    ``drop`` False: no stroke is dropped (every piece within the speed range).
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

    link = link_rows(links, n_s, cfg.speed_ratio)

    def lp(lo: np.ndarray, hi: np.ndarray, rows: np.ndarray, method: str = "highs") -> np.ndarray:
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
        if link is not None:
            blocks.append([link] + [None] * (len(c) - 1))
            b.append(np.zeros(link.shape[0]))
        a = sparse.bmat(blocks, format="csr")
        slack = np.tile([0.0, np.inf], (n_r * (len(c) - 1), 1))
        bounds = np.concatenate([np.stack([lo, hi], 1), slack])
        cost = np.concatenate(c)
        res = linprog(cost, A_ub=a, b_ub=np.concatenate(b), bounds=bounds, method=method)
        if (res.status != 0 or res.x is None) and method != "highs":
            res = linprog(cost, A_ub=a, b_ub=np.concatenate(b), bounds=bounds, method="highs")
        if res.status != 0 or res.x is None:
            log.warning("speed LP did not solve (%s); keeping reference speeds", res.message)
            return np.where(hi > 0, np.clip(1.0, lo, hi), 0.0)
        return res.x[:n_s]

    if len(rows) == 0:
        return np.zeros(n_s)
    hi = np.where(off, 0.0, u_max)
    # the relaxation (every piece free to go to 0) is highly degenerate: HiGHS's dual simplex
    # took 29-51 s and 13-17 k iterations on a 10 k-face container's first round (16.8 k rows,
    # 2.8 k pieces), its interior-point method (with crossover, so the answer is a vertex of
    # the same optimal value) 6-7 s; the bounded re-solves stay with the dual simplex, which
    # was as fast or faster on them (docs/BENCHMARKS.md, issue 25)
    u = lp(np.zeros(n_s), hi, rows, "highs-ipm") if drop else np.full(n_s, u_max)
    if drop and groups is None:
        off |= u < 0.5 * u_min
    elif drop:  # a stroke stays when any of its pieces is used
        g = np.asarray(groups)
        used = np.zeros(int(g.max()) + 1 if len(g) else 0)
        np.maximum.at(used, g, u)
        off |= used[g] < 0.5 * u_min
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


class _Candidates:
    """Every stroke completion may use, cut into pieces, with their films at the reference
    speed: ``A`` ``(V, P)`` one column per piece, piece lengths, owners and links."""

    def __init__(self, operator: FilmOperator, cfg: CompleteConfig):
        self.operator, self.cfg = operator, cfg
        self.strokes: list[np.ndarray] = []
        self.added = np.zeros(0, dtype=bool)
        self.ids = np.zeros(0, dtype=np.int64)
        self.edge = np.zeros(0, dtype=bool)
        nv = operator.surface.num_vertices
        self.A = sparse.csc_matrix((nv, 0))
        self.lengths = np.zeros(0)
        self.owner = np.zeros(0, dtype=np.int64)
        self.start = np.zeros(0, dtype=np.int64)
        self.stop = np.zeros(0, dtype=np.int64)
        self.links = np.zeros((0, 2), dtype=np.int64)

    def add(self, strokes: list[np.ndarray], added: bool, ids: np.ndarray, edge: np.ndarray):
        strokes = [np.asarray(s) for s in strokes if len(s) >= 2]
        if not strokes:
            return
        pc = cut_pieces(strokes, self.cfg.piece_mm)
        sf = self.operator.stroke_films(_program(pc.poses(strokes)), self.cfg.ref_speed_mm_s)
        base_s, base_p = len(self.strokes), len(self.owner)
        self.strokes += strokes
        self.added = np.concatenate([self.added, np.full(len(strokes), added)])
        self.ids = np.concatenate([self.ids, np.asarray(ids, dtype=np.int64)])
        self.edge = np.concatenate([self.edge, np.asarray(edge, dtype=bool)])
        self.A = sparse.hstack([self.A, sf.matrix], format="csc")
        self.lengths = np.concatenate([self.lengths, sf.lengths_mm])
        self.owner = np.concatenate([self.owner, pc.stroke + base_s])
        self.start = np.concatenate([self.start, pc.start])
        self.stop = np.concatenate([self.stop, pc.stop])
        self.links = np.concatenate([self.links, pc.links + base_p])

    def weights(self) -> np.ndarray:
        """Time weight of each piece: 1 on the sketch, more on added passes (module docstring)."""
        cfg = self.cfg
        w = np.where(self.added, cfg.added_pass_weight, 1.0)
        w = np.where(self.edge, w * cfg.convex_edge_weight, w)
        return w[self.owner]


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
    level_after: bool = True,
    time_allowance_s: float = 0.0,
) -> Completion:
    """Speeds along ``base_strokes`` plus added passes (module docstring).

    ``targets``: ``(V,)`` bool evaluation vertices that must reach the target film (paintable,
    outside keep-out zones). ``keepout``: vertices that should get no paint; ``forbidden``: deposit
    points no added pass may aim at; ``check``: added passes keep the nozzle clear of the part
    (:mod:`paintnet.plan.clearance`; None: only the standoff segment is checked);
    ``level_after`` False: no levelling (the plan re-times the joined strokes instead,
    :func:`retime`); ``time_allowance_s``: levelling may spend up to this much spray time.
    """
    surface = operator.surface
    areas = surface.vertex_areas
    tgt = np.flatnonzero(targets)
    cand = _Candidates(operator, cfg)
    base = [np.asarray(s) for s in base_strokes]
    keep_base = [len(s) >= 2 for s in base]
    cand.add(
        [s for s, k in zip(base, keep_base, strict=True) if k],
        False,
        np.asarray(base_ids, dtype=np.int64)[np.asarray(keep_base, dtype=bool)],
        np.zeros(sum(keep_base), dtype=bool),
    )
    rounds: list[dict] = []
    offsets = (0.0, 0.5, 0.25, 0.75)

    def passes(region: np.ndarray, offset: float) -> None:
        """Offer added passes over ``region`` (and along its convex edges)."""
        kinds = (False, True) if cfg.convex_edge_weight > 0 else (False,)
        for convex in kinds:
            new = region_passes(
                surface, region, axes, cfg.spacing_mm, cfg.step_mm, operator.params.standoff_mm,
                hint, offset, cfg.extend_mm, check=check, convex_edges=convex,
            )  # fmt: skip
            if forbidden is not None:
                new = _drop_forbidden(new, forbidden)
            cand.add(new, True, np.full(len(new), -1), np.full(len(new), convex))

    if cfg.seed_passes and cfg.rounds > 0:
        passes(targets, 0.0)
        offsets = (0.5, 0.25, 0.75, 0.0)  # later rounds fall between the seed's bands
    u = np.zeros(cand.A.shape[1])
    for r in range(cfg.rounds + 1):
        weights = cand.weights()
        extra = _keepout_cost(cand.A, areas, keepout, cand.lengths, weights, cfg)
        u = solve_speeds(
            cand.A[tgt].tocsr(), cand.lengths, weights, areas[tgt], cfg.target_film_um, cfg,
            extra, links=cand.links, groups=cand.owner,
        )  # fmt: skip
        u = _enforce_budget(u, cand, areas, tgt, cfg, weights, extra)
        film = np.asarray(cand.A @ u).ravel()
        short = targets & (film < cfg.target_film_um)
        coverage = 100.0 - _area_share(short, areas, targets)
        on = _strokes_on(u, cand.owner, len(cand.strokes))
        info = {
            "round": r,
            "strokes": int(on.sum()),
            "added_passes": int((on & cand.added).sum()),
            "candidates": len(cand.strokes),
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
        if int((on & cand.added).sum()) >= cfg.max_added_passes:
            break
        region = _dilate(surface, short, targets, cfg.margin_mm)
        before = len(cand.strokes)
        passes(region, offsets[r % len(offsets)])
        if len(cand.strokes) == before:
            break
        u = np.concatenate([u, np.zeros(cand.A.shape[1] - len(u))])
    u = _trim_ends(u, cand, targets, cfg)
    u, level = (
        _level(cand, u, areas, targets, keepout, cfg, progress, time_allowance_s)
        if level_after
        else (u, None)
    )
    film = np.asarray(cand.A @ u).ravel()
    strokes, speeds, kept = _assemble(cand, u, cfg.ref_speed_mm_s)
    return Completion(
        strokes, speeds, cand.added[kept], cand.ids[kept], film, rounds, level, cand.edge[kept]
    )


def retime(
    operator: FilmOperator,
    strokes: list[np.ndarray],
    targets: np.ndarray,
    cfg: CompleteConfig,
    keepout: np.ndarray | None = None,
    progress: Callable[[str], None] | None = None,
    time_allowance_s: float = 0.0,
) -> tuple[list[np.ndarray], np.ndarray, LevelStats | None]:
    """Per-pose speeds for final strokes (joined: their turns paint too), none dropped or cut:
    the speed LP over their pieces, then levelling. Returns the speeds per stroke, the film
    the operator predicts and what levelling did. ``time_allowance_s``: levelling may spend up
    to this much spray time (:func:`paintnet.plan.level.level_speeds`)."""
    cand = _Candidates(operator, cfg)
    cand.add(strokes, False, np.arange(len(strokes)), np.zeros(len(strokes), dtype=bool))
    areas = operator.surface.vertex_areas
    tgt = np.flatnonzero(targets)
    weights = np.ones(cand.A.shape[1])
    extra = _keepout_cost(cand.A, areas, keepout, cand.lengths, weights, cfg)
    u = solve_speeds(
        cand.A[tgt].tocsr(), cand.lengths, weights, areas[tgt], cfg.target_film_um, cfg, extra,
        links=cand.links, groups=cand.owner, drop=False,
    )  # fmt: skip
    u, level = _level(cand, u, areas, targets, keepout, cfg, progress, time_allowance_s)
    _, speeds, _ = _assemble(cand, u, cfg.ref_speed_mm_s)
    return speeds, np.asarray(cand.A @ u).ravel(), level


def _level(cand, u, areas, targets, keepout, cfg, progress, allowance_s=0.0):
    """Levelling (:mod:`paintnet.plan.level`) of the pieces in use, links kept."""
    keep = u > 0
    if not keep.any():
        return u, None
    local = np.full(len(u), -1)
    local[keep] = np.arange(int(keep.sum()))
    li = cand.links[keep[cand.links].all(axis=1)]
    u_kept, level = level_speeds(
        cand.A[:, keep], cand.lengths[keep], u[keep], areas, targets, cfg.target_film_um,
        (cfg.ref_speed_mm_s / cfg.max_speed_mm_s, cfg.ref_speed_mm_s / cfg.min_speed_mm_s),
        cfg.ref_speed_mm_s, cfg.level_time_slack, cfg.level_iterations,
        keepout if keepout is not None and keepout.any() else None, LP_MARGIN,
        links=local[li], ratio=cfg.speed_ratio, time_allowance_s=allowance_s,
        time_extra_s=cfg.level_min_extra_s,
    )  # fmt: skip
    u = u.copy()
    u[keep] = u_kept
    if progress and level.applied:
        progress(
            f"level: film CV {level.film_cv_before:.3f} -> {level.film_cv_after:.3f} for "
            f"{100.0 * (level.spray_time_ratio - 1.0):.1f} % more spray time"
        )
    return u, level


def _strokes_on(u: np.ndarray, owner: np.ndarray, n: int) -> np.ndarray:
    """``(S,)`` bool: the stroke has a piece in use."""
    return np.bincount(owner[u > 0], minlength=n) > 0


def _trim_ends(u: np.ndarray, cand: _Candidates, targets: np.ndarray, cfg: CompleteConfig):
    """Drop end pieces of added passes already at the fastest speed whose paint no target
    vertex needs (every vertex they reach stays at the target without them): a stretch that
    only over-paints is cut off instead of the pass being dropped or slowed everywhere. The
    sketch's strokes are only sped up there, never cut: the plan gives a given program back
    pose for pose (trimming 420 of a held-out container expert's 79 275 poses took its PCD at
    L = 1000 by index from 0 to 22.7, docs/PLANNING.md)."""
    u = u.copy()
    u_min = cfg.ref_speed_mm_s / cfg.max_speed_mm_s
    A = cand.A
    film = np.asarray(A @ u).ravel()
    need = cfg.target_film_um * (1.0 + 0.5 * LP_MARGIN)
    order = np.lexsort((cand.start, cand.owner))  # pieces in stroke order
    owner = cand.owner[order]
    bounds = np.flatnonzero(np.diff(owner)) + 1
    for run in np.split(order, bounds):
        if not cand.added[cand.owner[run[0]]]:
            continue
        live = [p for p in run.tolist() if u[p] > 0]
        for side in (live, live[::-1]):
            for p in side:
                if u[p] <= 0:
                    break
                if u[p] > u_min * (1.0 + 1e-6):
                    break
                col = A[:, p]
                rows, vals = col.indices, col.data * u[p]
                t = targets[rows]
                if (film[rows[t]] - vals[t] < need).any():
                    break
                film[rows] -= vals
                u[p] = 0.0
    return u


def _assemble(cand: _Candidates, u: np.ndarray, ref_speed_mm_s: float):
    """The kept strokes (each cut to its span of pieces in use: only ends are trimmed, so the
    span is whole), their per-pose speeds (``Timing.per_pose_speed``'s convention) and the
    candidate index of each."""
    strokes, speeds, kept = [], [], []
    use = np.flatnonzero(u > 0)
    use = use[np.lexsort((cand.start[use], cand.owner[use]))]  # by stroke, then along it
    for mine in np.split(use, np.flatnonzero(np.diff(cand.owner[use])) + 1) if len(use) else []:
        k = int(cand.owner[mine[0]])
        a, b = int(cand.start[mine[0]]), int(cand.stop[mine[-1]])
        strokes.append(cand.strokes[k][a : b + 1])
        speeds.append(span_speeds(cand.start[mine], cand.stop[mine], ref_speed_mm_s / u[mine]))
        kept.append(k)
    return strokes, speeds, np.asarray(kept, dtype=np.int64)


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
    cand: _Candidates,
    areas: np.ndarray,
    tgt: np.ndarray,
    cfg: CompleteConfig,
    weights: np.ndarray,
    extra: np.ndarray | None,
) -> np.ndarray:
    """At most ``max_added_passes`` added passes: keep those laying the most paint on targets."""
    on = _strokes_on(u, cand.owner, len(cand.strokes))
    used = np.flatnonzero(on & cand.added)
    if len(used) <= cfg.max_added_passes:
        return u
    per_piece = np.asarray(cand.A[tgt].T @ areas[tgt]).ravel() * u
    contrib = np.bincount(cand.owner, per_piece, minlength=len(cand.strokes))[used]
    drop = used[np.argsort(-contrib)[cfg.max_added_passes :]]
    off = np.isin(cand.owner, drop) | (u <= 0)
    return solve_speeds(
        cand.A[tgt].tocsr(), cand.lengths, weights, areas[tgt], cfg.target_film_um, cfg, extra,
        off, links=cand.links, groups=cand.owner,
    )  # fmt: skip
