"""Thin plates, plates with holes, pockets and an open tray with 1-10 mm walls (issue 25, item 3).

    python benchmarks/thin_parts.py --out THIN        # writes THIN/<name>.obj (mm)
    for m in THIN/*.obj; do paintnet plan --mesh $m --no-sketch --no-report --out P/$(basename $m .obj); done

Closed solids whose faces narrower than the spray footprint (the 1-10 mm rims and edges) sit
between wide faces: where the film is uneven on thin features. Built with trimesh and scipy
only (no shapely), so anyone can remake them; ``tests/plan/test_thin.py`` plans smaller ones.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import Delaunay

from paintnet.synth.meshes import grid_solid


def plate(w: float, h: float, t: float, cell_mm: float = 50.0) -> trimesh.Trimesh:
    """A closed ``w`` × ``h`` × ``t`` mm plate, corner at the origin, faces ≤ ``cell_mm``."""
    return grid_solid([0, w], [0, h], [0, t], np.ones((1, 1, 1), bool), cell_mm)


def plate_square_holes(
    w: float, h: float, t: float, holes: list[tuple[float, float, float, float]],
    cell_mm: float = 50.0,
) -> trimesh.Trimesh:  # fmt: skip
    """A plate with square through-holes ``(x0, x1, y0, y1)`` (grid-aligned solid)."""
    xs = sorted({0.0, w, *(v for q in holes for v in q[:2])})
    ys = sorted({0.0, h, *(v for q in holes for v in q[2:])})
    c = [0.5 * (np.asarray(v[1:]) + np.asarray(v[:-1])) for v in (xs, ys)]
    X, Y = np.meshgrid(*c, indexing="ij")
    keep = np.ones(X.shape, bool)
    for x0, x1, y0, y1 in holes:
        keep &= ~((x0 < X) & (x1 > X) & (y0 < Y) & (y1 > Y))
    return grid_solid(xs, ys, [0, t], keep[:, :, None], cell_mm)


def plate_round_holes(
    w: float, h: float, t: float, holes: list[tuple[float, float, float]], step: float = 20.0
) -> trimesh.Trimesh:
    """A plate with round through-holes ``(cx, cy, r)``: the 2-D region triangulated (grid
    points clear of the holes plus points on each circle, Delaunay, triangles inside a hole
    dropped) and extruded by ``t``, so the holes' walls are true cylinders of 5° facets."""
    gx, gy = np.meshgrid(np.linspace(0, w, int(np.ceil(w / step)) + 1),
                         np.linspace(0, h, int(np.ceil(h / step)) + 1), indexing="ij")  # fmt: skip
    pts = np.stack([gx.ravel(), gy.ravel()], 1)
    for cx, cy, r in holes:
        pts = pts[np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) > r + 0.5 * step]
    rims = []
    for cx, cy, r in holes:
        a = np.linspace(0, 2 * np.pi, 72, endpoint=False)
        rims.append(np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], 1))
    pts = np.concatenate([pts, *rims])
    tri = Delaunay(pts).simplices
    cen = pts[tri].mean(axis=1)
    inside = np.zeros(len(tri), bool)
    for cx, cy, r in holes:
        inside |= np.hypot(cen[:, 0] - cx, cen[:, 1] - cy) < r
    tri = tri[~inside]
    e = pts[tri[:, 1]] - pts[tri[:, 0]], pts[tri[:, 2]] - pts[tri[:, 0]]
    tri = np.where((e[0][:, 0] * e[1][:, 1] - e[0][:, 1] * e[1][:, 0] < 0)[:, None],
                   tri[:, ::-1], tri)  # fmt: skip  # counter-clockwise: top faces +z
    n = len(pts)
    v = np.concatenate([np.c_[pts, np.zeros(n)], np.c_[pts, np.full(n, t)]])
    edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    key = np.sort(edges, 1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    border = edges[cnt[inv.ravel()] == 1]  # directed as the top face winds them
    a, b = border[:, 0], border[:, 1]
    sides = np.concatenate([np.stack([a, b, b + n], 1), np.stack([a, b + n, a + n], 1)])
    faces = np.concatenate([tri[:, ::-1], tri + n, sides])
    m = trimesh.Trimesh(v, faces, process=True)
    trimesh.repair.fix_normals(m)
    return m


def pocket(
    w: float, h: float, d: float, wall: float, depth: float, cell_mm: float = 50.0
) -> trimesh.Trimesh:
    """A ``w`` × ``h`` × ``d`` block with a pocket ``depth`` deep leaving ``wall`` mm rims."""
    xs, ys, zs = [0, wall, w - wall, w], [0, wall, h - wall, h], [0, d - depth, d]
    occ = np.ones((3, 3, 2), bool)
    occ[1, 1, 1] = False
    return grid_solid(xs, ys, zs, occ, cell_mm)


def tray(w: float, h: float, d: float, wall: float, cell_mm: float = 50.0) -> trimesh.Trimesh:
    """An open tray: a ``wall``-thick floor and four ``wall``-thick walls ``d`` mm high."""
    return pocket(w, h, d, wall, d - wall, cell_mm)


def parts(cell_mm: float = 50.0) -> dict[str, trimesh.Trimesh]:
    """The eight parts, faces at most ``cell_mm`` (50: a coarse CAD box, subdivided by the
    simulator; 5: as finely tessellated as a CAD export, clustered to ``eval_cell_mm`` cells)."""
    sq = [(60, 120, 60, 120), (170, 230, 120, 180), (280, 340, 180, 240)]
    rd = [(90, 90, 30), (200, 150, 30), (310, 210, 30)]
    c = cell_mm
    return {
        "plate_3mm": plate(400, 300, 3, c),
        "plate_1mm": plate(400, 300, 1, c),
        "plate_10mm": plate(400, 300, 10, c),
        "plate_3mm_square_holes": plate_square_holes(400, 300, 3, sq, c),
        "plate_3mm_round_holes": plate_round_holes(400, 300, 3, rd, min(c, 20.0)),
        "pocket_wall5": pocket(300, 200, 60, 5, 40, c),
        "pocket_wall10": pocket(300, 200, 60, 10, 40, c),
        "tray_3mm": tray(400, 300, 80, 3, c),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="folder for the OBJ files")
    ap.add_argument("--cell-mm", type=float, default=50.0, help="largest face side (5: CAD-fine)")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, mesh in parts(args.cell_mm).items():
        mesh.export(out / f"{name}.obj")
        print(f"{name}: {len(mesh.vertices)} vertices, watertight {mesh.is_watertight}, "
              f"volume {mesh.volume:.0f} mm³, extent {np.round(mesh.extents, 1).tolist()} mm")  # fmt: skip


if __name__ == "__main__":
    main()
