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
    strokes: list[np.ndarray], order: list[int], flip: list[bool], standoff_mm: float = STANDOFF_MM
) -> float:
    """Total nozzle-to-nozzle air distance of a tour (slow, obvious version for tests)."""
    total = 0.0
    for a, b, fa, fb in zip(order[:-1], order[1:], flip[:-1], flip[1:], strict=True):
        sa = strokes[a][::-1] if fa else strokes[a]
        sb = strokes[b][::-1] if fb else strokes[b]
        pa = sa[-1, :3] - standoff_mm * sa[-1, 3:]
        pb = sb[0, :3] - standoff_mm * sb[0, 3:]
        total += float(np.linalg.norm(pb - pa))
    return total


def order_tour(
    strokes: list[np.ndarray], standoff_mm: float = STANDOFF_MM, max_passes: int = 20
) -> tuple[list[int], list[bool]]:
    """``(order, flipped)``: a short tour over the strokes (module docstring); starts at stroke 0."""
    n = len(strokes)
    if n < 2:
        return list(range(n)), [False] * n
    heads, tails = _ends(strokes, standoff_mm)
    # entry/exit point of stroke k when run forwards (0) or backwards (1)
    entry = np.stack([heads, tails])  # (2, n, 3)
    exit_ = np.stack([tails, heads])
    free = np.ones(n, dtype=bool)
    order, flip = [0], [False]
    free[0] = False
    pos = exit_[0, 0]
    for _ in range(n - 1):
        d = np.linalg.norm(entry - pos, axis=2)  # (2, n)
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
            old = np.linalg.norm(i_entry - a_exit)
            old = old + np.where(inner, np.linalg.norm(after_entry - j_exit, axis=1), 0.0)
            # after reversal stroke j runs flipped: its entry is its old exit
            new = np.linalg.norm(j_exit - a_exit, axis=1)
            new = new + np.where(inner, np.linalg.norm(after_entry - i_entry, axis=1), 0.0)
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
