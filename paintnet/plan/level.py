"""Levelling: speeds (per piece of a stroke) that even out the film, for a little more time.

The speed LP (:mod:`paintnet.plan.complete`) finds the *shortest* spray time that lays the
target film everywhere it can. Its solution sits on a vertex of the feasible set: many
vertices at exactly the target, and wherever strokes overlap (box edges, the ends of passes,
tilted passes beside normal ones) film well above it, so its film CV can be worse than a
plain raster's (docs/PLANNING.md). Levelling trades a bounded share of spray time for a more
even film on the same strokes:

    minimise   CV²(A u)  over the painted vertices (film > 0; keep-out vertices not counted)
    subject to (A u)_v ≥ target  on every target vertex the LP had at target,
               Σ_k L_k u_k / v_ref ≤ max((1 + time_slack) · the LP's spray time, allowance),
               keep-out paint ≤ the LP's,   u_min ≤ u_k ≤ u_max  (the robot's speed range),

with ``u_k = v_ref / v_k`` as in the LP. CV² is smooth, so this is solved with L-BFGS-B in
``y = log u`` (box bounds only), the three inequality constraints as stiff quadratic penalties
(the film floor aimed 1 % above the target). A *repair* LP then restores the floor exactly —
or the LP's own film where that lies between the target and the floor (a vertex may stay below
the floor even with every stroke at its slowest speed, and asking for it made the repair
infeasible and left the LP's speeds unlevelled, film CV 0.413, on window 0002 with the
`quick-windows-big` model, docs/PLANNING.md): it may only slow strokes down (``u ≥`` the
levelled ``u``), so it needs only the few rows still short (film is monotone in ``u``). If the
repair fails or the CV does not improve, the LP's speeds stand — levelling never loses
coverage.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from paintnet.plan.pieces import link_rows

log = logging.getLogger(__name__)

FLOOR_AIM = 1.01
"""The penalty aims the film floor this factor above the target, so that few rows are left
for the repair LP."""
FLOOR_PENALTY = 1e5
"""Weight of the (relative, area-weighted) squared shortfall below the floor against CV²."""
BUDGET_PENALTY = 1e3
LINK_PENALTY = 10.0
"""Weight of the squared excess of neighbouring pieces' log speed ratio: soft, so L-BFGS-B can
move along a stroke; the repair LP restores the ratio exactly."""
"""Weight of the squared relative excess over the time (and keep-out paint) allowance."""


@dataclass(frozen=True)
class LevelStats:
    """What levelling did (``plan.json`` → ``complete`` → ``level``)."""

    applied: bool
    film_cv_before: float
    film_cv_after: float
    spray_time_ratio: float
    """Spray time after ÷ the LP's (1 when not applied)."""
    iterations: int
    repaired_rows: int
    reason: str = ""

    def to_dict(self) -> dict:
        return {
            "applied": self.applied,
            "film_cv_before": self.film_cv_before,
            "film_cv_after": self.film_cv_after,
            "spray_time_ratio": self.spray_time_ratio,
            "iterations": self.iterations,
            "repaired_rows": self.repaired_rows,
            "reason": self.reason,
        }


def film_cv(film: np.ndarray, areas: np.ndarray, counted: np.ndarray | None = None) -> float:
    """Area-weighted std / mean of the film over the painted (``> 0``) counted vertices, as the
    simulator's ``film_cv`` (:func:`paintnet.sim.coverage.film_metrics`)."""
    from paintnet.sim.coverage import film_cv as sim_film_cv

    if counted is None:
        return sim_film_cv(film, areas)
    return sim_film_cv(film[counted], areas[counted])


class LevelObjective:
    """The penalised objective of the module docstring and its gradient in ``y = log u``.

    ``weights``: area of each vertex counted in the CV (0 elsewhere); ``floor_w``: area share
    of each vertex that must stay at the target (0 elsewhere); ``ko_w``: area of keep-out
    vertices (0 elsewhere).
    """

    def __init__(
        self,
        A: sparse.spmatrix,
        time_per_u: np.ndarray,
        weights: np.ndarray,
        floor_w: np.ndarray,
        floor_um: float,
        target_um: float,
        time_max: float,
        ko_w: np.ndarray | None = None,
        ko_max: float = 0.0,
        links: np.ndarray | None = None,
        log_ratio: float = 0.0,
    ):
        self.links = links if links is not None and len(links) else None
        self.log_ratio = log_ratio
        self.A = sparse.csr_matrix(A)
        self.AT = self.A.T.tocsr()
        self.c = time_per_u
        self.w, self.fw, self.floor, self.target = weights, floor_w, floor_um, target_um
        self.P = float(weights.sum())
        self.time_max = time_max
        self.ko_w, self.ko_max = ko_w, ko_max

    def __call__(self, y: np.ndarray) -> tuple[float, np.ndarray]:
        x = np.exp(y)
        f = self.A @ x
        w, P = self.w, self.P
        s1, s2 = float((w * f).sum()), float((w * f * f).sum())
        value = P * s2 / s1**2 - 1.0  # CV² of the counted film
        g_f = P * (2.0 * w * f / s1**2 - 2.0 * s2 * w / s1**3)
        short = np.maximum(0.0, self.floor - f) / self.target
        value += FLOOR_PENALTY * float((self.fw * short**2).sum())
        g_f -= FLOOR_PENALTY * 2.0 * self.fw * short / self.target
        g_x = self.AT @ g_f
        over = max(0.0, float(self.c @ x) / self.time_max - 1.0)
        value += BUDGET_PENALTY * over**2
        g_x = g_x + (BUDGET_PENALTY * 2.0 * over / self.time_max) * self.c
        if self.ko_w is not None and self.ko_max > 0:
            over_ko = max(0.0, float(self.ko_w @ f) / self.ko_max - 1.0)
            value += BUDGET_PENALTY * over_ko**2
            g_x = g_x + self.AT @ ((BUDGET_PENALTY * 2.0 * over_ko / self.ko_max) * self.ko_w)
        g_y = g_x * x
        if self.links is not None:  # neighbouring pieces within the speed ratio
            i, j = self.links[:, 0], self.links[:, 1]
            d = y[j] - y[i]
            ex = np.sign(d) * np.maximum(0.0, np.abs(d) - self.log_ratio)
            value += LINK_PENALTY * float((ex**2).sum())
            np.add.at(g_y, j, LINK_PENALTY * 2.0 * ex)
            np.add.at(g_y, i, -LINK_PENALTY * 2.0 * ex)
        return value, g_y


def level_speeds(
    A: sparse.spmatrix,
    lengths_mm: np.ndarray,
    u: np.ndarray,
    areas: np.ndarray,
    targets: np.ndarray,
    target_um: float,
    u_bounds: tuple[float, float],
    ref_speed_mm_s: float,
    time_slack: float,
    max_iterations: int = 400,
    keepout: np.ndarray | None = None,
    floor_margin: float = 1e-3,
    links: np.ndarray | None = None,
    ratio: float = 1.0,
    time_allowance_s: float = 0.0,
    time_extra_s: float = 0.0,
) -> tuple[np.ndarray, LevelStats]:
    """Levelled film multipliers for the strokes (columns of ``A``) the LP kept at ``u`` > 0.

    ``A``: ``(V, S)`` film of each stroke at ``ref_speed_mm_s`` on every evaluation vertex;
    ``targets``: the vertices that must reach ``target_um``; ``u_bounds``: ``(u_min, u_max)``
    from the speed range. The floor is ``target_um · (1 + floor_margin)`` (the LP's margin).
    ``links`` ``(M, 2)``: column pairs (neighbouring pieces of a stroke) whose speeds stay
    within ``ratio`` of each other, as the LP holds them. ``time_allowance_s``: levelling may
    also spend up to this much spray time in all (the plan passes its sketch's own time at the
    reference speed: a given program's film is levelled within the time it took itself);
    ``time_extra_s``: and at least this much more than the LP's time, whatever the slack.
    Returns the LP's ``u`` unchanged when levelling does not help or cannot keep the floor.
    """

    from scipy.optimize import linprog, minimize

    u = np.asarray(u, dtype=np.float64)
    A = sparse.csc_matrix(A)
    f0 = np.asarray(A @ u).ravel()
    counted = np.ones(len(f0), dtype=bool) if keepout is None else ~keepout
    cv0 = film_cv(f0, areas, counted)
    c = np.asarray(lengths_mm, dtype=np.float64) / ref_speed_mm_s
    t0 = float(c @ u)
    floor = target_um * (1.0 + floor_margin)
    held = targets & (f0 >= target_um)

    def keep(reason: str, it: int = 0) -> tuple[np.ndarray, LevelStats]:
        return u, LevelStats(False, cv0, cv0, 1.0, it, 0, reason)

    if time_slack <= 0 or len(u) == 0 or not (u > 0).all() or t0 <= 0 or not held.any():
        return keep("off" if time_slack <= 0 else "nothing to level")
    u_min, u_max = u_bounds
    w = np.where(counted & (f0 > 0), areas, 0.0)
    fw = np.where(held, areas, 0.0) / float(areas[held].sum())
    ko_w = None if keepout is None or not keepout.any() else np.where(keepout, areas, 0.0)
    ko_max = float(ko_w @ f0) if ko_w is not None else 0.0
    obj = LevelObjective(
        A, c, w, fw, FLOOR_AIM * floor, target_um,
        max((1.0 + time_slack) * t0, t0 + time_extra_s, time_allowance_s), ko_w, ko_max,
        links, 0.999 * math.log(ratio) if ratio > 1 else 0.0,
    )  # fmt: skip
    lo, hi = math.log(u_min), math.log(u_max)
    y0 = np.log(np.clip(u, u_min, u_max))
    res = minimize(
        obj, y0, jac=True, method="L-BFGS-B", bounds=[(lo, hi)] * len(u),
        options={"maxiter": max_iterations},
    )  # fmt: skip
    x = np.clip(np.exp(res.x), u_min, u_max)
    f = np.asarray(A @ x).ravel()
    short = np.flatnonzero(held & (f < floor))
    off_ratio = False
    if links is not None and len(links):
        r = x[links[:, 1]] / x[links[:, 0]]
        off_ratio = bool((np.maximum(r, 1.0 / r) > ratio).any())
    if len(short) or off_ratio:  # repair: slow strokes down (u up) only, on the rows still short
        # the floor, or the LP's own film where that is lower (always feasible: the LP's u is
        # within the bounds): a vertex may stay below the floor even with every stroke at u_max
        a_ub, b_ub = -A[short], -np.minimum(floor, f0[short])
        link = link_rows(links, len(x), ratio) if links is not None else None
        if link is not None:
            a_ub = sparse.vstack([a_ub, link], format="csr")
            b_ub = np.concatenate([b_ub, np.zeros(link.shape[0])])
        rep = linprog(
            c, A_ub=a_ub, b_ub=b_ub,
            bounds=np.stack([x, np.full(len(x), u_max)], axis=1), method="highs",
        )  # fmt: skip
        if rep.status != 0 or rep.x is None:
            return keep("repair infeasible", int(res.nit))
        x = np.clip(rep.x, x, u_max)
        f = np.asarray(A @ x).ravel()
    if (held & (f < target_um)).any():
        return keep("floor not kept", int(res.nit))
    if links is not None and len(links):
        r = x[links[:, 1]] / x[links[:, 0]]
        if (np.maximum(r, 1.0 / r) > ratio * (1.0 + 1e-3)).any():
            return keep("speed ratio not kept", int(res.nit))
    cv1 = film_cv(f, areas, counted)
    if not cv1 < cv0:
        return keep("no gain", int(res.nit))
    stats = LevelStats(True, cv0, cv1, float(c @ x) / t0, int(res.nit), len(short))
    log.info(
        "level: film CV %.3f -> %.3f for %.1f %% more spray time (%d iterations, %d rows repaired)",
        cv0, cv1, 100.0 * (stats.spray_time_ratio - 1.0), stats.iterations, len(short),
    )  # fmt: skip
    return x, stats
