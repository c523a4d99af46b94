"""The paper's reported numbers ([PaintNet] §VI, docs/REFERENCES.md), shown next to ours in every
table.

Only numbers printed in the paper are here; the few-shot and convergence studies were published
as box plots without numbers, so they have no entry.
"""

from __future__ import annotations

CATEGORY_ORDER = ("cuboids", "windows", "shelves", "containers")

TABLE3_PCD: dict[str, dict[str, float]] = {
    "pointwise": {"cuboids": 959.29, "windows": 950.72, "shelves": 455.74, "containers": 1073.15},
    "multipath": {"cuboids": 8.32e5},
    "lambda10": {"cuboids": 37.98, "windows": 118.50, "shelves": 56.06, "containers": 364.54},
    "lambda4": {"cuboids": 18.25, "windows": 57.17, "shelves": 36.65, "containers": 274.84},
}
"""Table III: PCD ×10⁴ on each category's test set."""

TABLE4_PC: dict[str, dict[str, float]] = {
    "pointwise": {"cuboids": 5.42, "windows": 39.90, "shelves": 26.40, "containers": 71.99},
    "multipath": {"cuboids": 79.41},
    "lambda10": {"cuboids": 79.64, "windows": 68.84, "shelves": 70.88, "containers": 82.88},
    "lambda4": {"cuboids": 95.30, "windows": 84.05, "shelves": 73.03, "containers": 89.32},
}
"""Table IV: paint coverage (%) with the proprietary simulator."""

CONCATENATION_PC: dict[str, dict[str, tuple[float, float]]] = {
    "cuboids": {"without": (75.06, 72.29), "with": (98.32, 97.94)},
    "windows": {"without": (87.70, 87.51), "with": (93.13, 92.83)},
}
"""Fig. 4 (τ = 0.15): PC before/after concatenation, without/with attraction and overlap.
These are single qualitative examples, not test-set means."""

JOINT_CONTAINERS: dict[str, dict[str, float]] = {
    "containers-only": {"pcd": 232.60, "pc_percent": 89.93},
    "joint": {"pcd": 164.61, "pc_percent": 95.69},
}
"""Fig. 5: containers test set, L = 2000."""
