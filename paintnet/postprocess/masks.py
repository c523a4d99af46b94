"""Strokes from path masks: one forward pass says which segments form each stroke.

1. **Paths.** Queries whose confidence ``sigmoid(c_q)`` reaches ``threshold`` (0.5) are the part's
   paths (if none does, the single most confident one). Each segment goes to the path with the
   largest mask logit among them; a path that receives no segment is no stroke. Nothing is
   dropped, as in τ-concatenation (:mod:`paintnet.postprocess.concatenate`).
2. **Order within a path.** The segments of one path are linked with the same greedy rule as
   τ-concatenation (cheapest end→start link first, no cycles) but with no threshold, which always
   ends in a single chain: while two chains remain, linking one's tail to the other's head is
   admissible.
3. **Merging.** Consecutive segments whose boundary poses are closer (6-D) than the path's median
   step between poses are taken to share their ``overlap`` poses, which are averaged exactly as in
   :func:`~paintnet.postprocess.concatenate.merge_chain`; across a wider gap (a jump inside the
   path) the poses are simply appended, so no pose is dragged half-way across the gap. The rule
   looks at poses only, not at the direction of travel, because an expert's stroke turns sharp
   corners at shared poses.

Strokes come out in query order. Everything is in the model's normalised space.
"""

from __future__ import annotations

import numpy as np

from paintnet.conventions import WEIGHT_ORIENT
from paintnet.postprocess.concatenate import _check_segments, merge_chain

DEFAULT_CONFIDENCE: float = 0.5
"""Confidence a path query needs to become a stroke (MaskPlanner's threshold)."""


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * np.asarray(x, dtype=np.float64)))


def assign_paths(
    mask_logits: np.ndarray, conf_logits: np.ndarray, threshold: float = DEFAULT_CONFIDENCE
) -> np.ndarray:
    """``(K,)`` path label of every segment: 0, 1, … in order of the query they belong to.

    ``mask_logits`` ``(K, Q)``, ``conf_logits`` ``(Q,)``; see step 1 of the module docstring.
    """
    logits = np.asarray(mask_logits, dtype=np.float64)
    conf = _sigmoid(conf_logits)
    if logits.ndim != 2 or conf.shape != (logits.shape[1],):
        raise ValueError(f"mask logits (K, Q) and confidences (Q,) expected, got {logits.shape}")
    keep = np.flatnonzero(conf >= threshold)
    if len(keep) == 0:
        keep = np.array([int(np.argmax(conf))])
    if len(logits) == 0:
        return np.zeros(0, dtype=np.int64)
    query = keep[np.argmax(logits[:, keep], axis=1)]
    _, labels = np.unique(query, return_inverse=True)
    return labels.astype(np.int64)


def greedy_chain(cost: np.ndarray) -> np.ndarray:
    """One chain through all nodes from a ``(n, n)`` link cost matrix (``cost[k, j]``: k → j).

    Pairs are taken cheapest first (ties: smaller k, then j) while k has no successor, j no
    predecessor and the link closes no cycle; with every pair admissible this ends in a single
    chain, which is returned head first.
    """
    n = len(cost)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    c = np.array(cost, dtype=np.float64)
    np.fill_diagonal(c, np.inf)
    order = np.lexsort((np.tile(np.arange(n), n), np.repeat(np.arange(n), n), c.ravel()))
    nxt = np.full(n, -1, dtype=np.int64)
    has_in = np.zeros(n, dtype=bool)
    head = list(range(n))  # head of the chain that ends at each tail
    tail_of_head = list(range(n))
    links = 0
    for flat in order[: n * n - n].tolist():
        if links == n - 1:
            break
        k, j = divmod(flat, n)
        if nxt[k] >= 0 or has_in[j] or head[k] == j:
            continue
        # k is a tail (no successor) and j a head (no predecessor): join chain(k) + chain(j)
        h, t = head[k], tail_of_head[j]
        nxt[k], has_in[j] = j, True
        head[t], tail_of_head[h] = h, t
        links += 1
    chain = [int(np.flatnonzero(~has_in)[0])]
    while nxt[chain[-1]] >= 0:
        chain.append(int(nxt[chain[-1]]))
    return np.asarray(chain, dtype=np.int64)


def order_path(segments: np.ndarray) -> np.ndarray:
    """Segment indices of one path in stroke order (a single chain; step 2)."""
    segs = _check_segments(segments)
    gap = segs[:, None, -1, :] - segs[None, :, 0, :]
    return greedy_chain((gap * gap).sum(-1))


def merge_path(
    segments: np.ndarray,
    chain: np.ndarray,
    overlap: int = 1,
    weight_orient: float = WEIGHT_ORIENT,
) -> np.ndarray:
    """Poses of one ordered path: shared poses averaged, appended across jumps (step 3)."""
    segs = _check_segments(segments)
    chain = np.asarray(chain, dtype=np.int64)
    if overlap == 0 or len(chain) < 2:
        return merge_chain(segs, chain, overlap, weight_orient)
    step = float(np.median(np.linalg.norm(np.diff(segs[chain], axis=1), axis=-1)))
    gap = np.linalg.norm(segs[chain[:-1], -1] - segs[chain[1:], 0], axis=-1)
    runs = np.split(chain, np.flatnonzero(~(gap < step)) + 1)
    return np.concatenate([merge_chain(segs, r, overlap, weight_orient) for r in runs])


def join_by_masks(
    segments: np.ndarray,
    mask_logits: np.ndarray,
    conf_logits: np.ndarray,
    weight_orient: float = WEIGHT_ORIENT,
    overlap: int = 1,
    threshold: float = DEFAULT_CONFIDENCE,
) -> list[np.ndarray]:
    """Normalised segments ``(K, L, 6)`` + their path masks → strokes, each ``(n_i, 6)``."""
    segs = _check_segments(segments)
    if len(segs) == 0:
        return []
    labels = assign_paths(mask_logits, conf_logits, threshold)
    strokes = []
    for p in range(int(labels.max()) + 1):
        members = np.flatnonzero(labels == p)
        chain = members[order_path(segs[members])]
        strokes.append(merge_path(segs, chain, overlap, weight_orient))
    return strokes
