"""Order and link: the stroke sequence and running directions that cut gun-off (air) time.

Air moves go straight from one stroke's last nozzle position to the next one's first, as
:meth:`paintnet.program.Timing.air_moves_mm` counts them, so the tour is over stroke ends in
nozzle space: a nearest-neighbour tour (any stroke may be run backwards) improved by 2-opt
moves, where reversing a block of the tour also reverses every stroke in it. Approach and
retract moves (straight back along the spray axis) are added by the exporters
(``clearance_mm``) and are not part of the cycle-time figure.
"""

from __future__ import annotations

import numpy as np

from paintnet.conventions import STANDOFF_MM


def _ends(strokes: list[np.ndarray], standoff_mm: float) -> tuple[np.ndarray, np.ndarray]:
    heads = np.array([s[0, :3] - standoff_mm * s[0, 3:] for s in strokes])
    tails = np.array([s[-1, :3] - standoff_mm * s[-1, 3:] for s in strokes])
    return heads, tails


def tour_length_mm(
    strokes: list[np.ndarray],
    order: list[int],
    flip: list[bool],
    standoff_mm: float = STANDOFF_MM,
    groups: np.ndarray | None = None,
    switch_mm: float = 0.0,
) -> float:
    """Total nozzle-to-nozzle air distance of a tour, plus ``switch_mm`` per move between
    ``groups`` (slow, obvious version for tests)."""
    total = 0.0
    for a, b, fa, fb in zip(order[:-1], order[1:], flip[:-1], flip[1:], strict=True):
        if groups is not None and groups[a] != groups[b]:
            total += switch_mm
        sa = strokes[a][::-1] if fa else strokes[a]
        sb = strokes[b][::-1] if fb else strokes[b]
        pa = sa[-1, :3] - standoff_mm * sa[-1, 3:]
        pb = sb[0, :3] - standoff_mm * sb[0, 3:]
        total += float(np.linalg.norm(pb - pa))
    return total


def _switches(groups: np.ndarray | None, n: int) -> np.ndarray:
    return np.zeros(n, dtype=np.int64) if groups is None else np.asarray(groups, dtype=np.int64)


def order_tour(
    strokes: list[np.ndarray],
    standoff_mm: float = STANDOFF_MM,
    max_passes: int = 20,
    groups: np.ndarray | None = None,
    switch_mm: float = 0.0,
) -> tuple[list[int], list[bool]]:
    """``(order, flipped)``: a short tour over the strokes (module docstring); starts at stroke 0.

    ``groups`` ``(S,)``: a label per stroke (the robot cell's station running it); every move
    between strokes of different groups costs ``switch_mm`` more (a positioner turn priced as
    air distance), so the tour runs a station's strokes together."""
    n = len(strokes)
    if n < 2:
        return list(range(n)), [False] * n
    g = _switches(groups, n)
    sw = float(switch_mm)
    heads, tails = _ends(strokes, standoff_mm)
    # entry/exit point of stroke k when run forwards (0) or backwards (1)
    entry = np.stack([heads, tails])  # (2, n, 3)
    exit_ = np.stack([tails, heads])
    free = np.ones(n, dtype=bool)
    order, flip = [0], [False]
    free[0] = False
    pos = exit_[0, 0]
    for _ in range(n - 1):
        d = np.linalg.norm(entry - pos, axis=2) + sw * (g != g[order[-1]])[None, :]  # (2, n)
        d[:, ~free] = np.inf
        f, k = np.unravel_index(int(np.argmin(d)), d.shape)
        order.append(int(k))
        flip.append(bool(f))
        free[k] = False
        pos = exit_[f, k]
    order_a, flip_a = np.array(order), np.array(flip, dtype=np.int64)
    for _ in range(max_passes):
        improved = False
        for i in range(1, n - 1):
            # reverse block i..j: edges (i-1 -> i) and (j -> j+1) become (i-1 -> j') and (i' -> j+1)
            a_exit = exit_[flip_a[i - 1], order_a[i - 1]]
            j = np.arange(i, n)
            after = np.minimum(j + 1, n - 1)
            after_entry, inner = entry[flip_a[after], order_a[after]], j < n - 1  # none after n-1
            i_entry, j_exit = entry[flip_a[i], order_a[i]], exit_[flip_a[j], order_a[j]]
            ga, gi, gj, gn = g[order_a[i - 1]], g[order_a[i]], g[order_a[j]], g[order_a[after]]
            old = np.linalg.norm(i_entry - a_exit) + sw * (ga != gi)
            old = old + np.where(
                inner, np.linalg.norm(after_entry - j_exit, axis=1) + sw * (gj != gn), 0.0
            )
            # after reversal stroke j runs flipped: its entry is its old exit
            new = np.linalg.norm(j_exit - a_exit, axis=1) + sw * (ga != gj)
            new = new + np.where(
                inner, np.linalg.norm(after_entry - i_entry, axis=1) + sw * (gi != gn), 0.0
            )
            gain = old - new
            best = int(np.argmax(gain))
            if gain[best] > 1e-6:
                jj = int(j[best])
                order_a[i : jj + 1] = order_a[i : jj + 1][::-1]
                flip_a[i : jj + 1] = 1 - flip_a[i : jj + 1][::-1]
                improved = True
        if not improved:
            break
    return order_a.tolist(), [bool(f) for f in flip_a]


def insert_tour(
    strokes: list[np.ndarray],
    fixed: int,
    standoff_mm: float = STANDOFF_MM,
    groups: np.ndarray | None = None,
    switch_mm: float = 0.0,
) -> tuple[list[int], list[bool]]:
    """``(order, flipped)``: the first ``fixed`` strokes (a given program's) in their own order
    and direction, every other stroke inserted where it lengthens the air moves least, either
    way round — the plan keeps the sequence it was given (its style) and only places what it
    added. Strokes are inserted nearest-first to the tour built so far. ``groups``,
    ``switch_mm``: as :func:`order_tour`."""
    n = len(strokes)
    if fixed <= 0 or fixed >= n:
        if fixed > 0:
            return list(range(n)), [False] * n
        return order_tour(strokes, standoff_mm, groups=groups, switch_mm=switch_mm)
    grp = _switches(groups, n)
    sw = float(switch_mm)
    heads, tails = _ends(strokes, standoff_mm)
    entry = np.stack([heads, tails])  # (2, n, 3): forwards, backwards
    exit_ = np.stack([tails, heads])
    order, flip = list(range(fixed)), [False] * fixed
    todo = list(range(fixed, n))
    while todo:
        ex = np.array([exit_[int(f), k] for k, f in zip(order, flip, strict=True)])  # (m, 3)
        en = np.array([entry[int(f), k] for k, f in zip(order, flip, strict=True)])
        cand = np.array(todo)
        # per candidate, orientation and gap g (before tour[g]; g = m: after the last)
        gt = grp[np.array(order)]  # (m,)
        other = sw * (grp[cand][:, None] != gt[None, :])  # (c, m): a switch to/from tour[g]
        d_in = np.linalg.norm(entry[:, cand, None, :] - ex[None, None, :, :], axis=3) + other
        d_out = np.linalg.norm(en[None, None, :, :] - exit_[:, cand, None, :], axis=3) + other
        m = len(order)
        cost = np.full((2, len(cand), m + 1), np.inf)
        cost[:, :, 0] = d_out[:, :, 0]
        cost[:, :, m] = d_in[:, :, m - 1]
        if m > 1:
            link = np.linalg.norm(en[1:] - ex[:-1], axis=1) + sw * (gt[1:] != gt[:-1])  # (m-1,)
            cost[:, :, 1:m] = d_in[:, :, :-1] + d_out[:, :, 1:] - link
        f, c, g = np.unravel_index(int(np.argmin(cost)), cost.shape)
        order.insert(int(g), int(cand[c]))
        flip.insert(int(g), bool(f))
        todo.remove(int(cand[c]))
    return order, flip
