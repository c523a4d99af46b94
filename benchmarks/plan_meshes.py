"""Eight parts unlike the synthetic categories, for issue 10's arbitrary-mesh target (run by hand).

    python benchmarks/plan_meshes.py --out MESHES      # writes MESHES/<name>.obj (mm)
    for m in MESHES/*.obj; do paintnet plan --mesh $m --checkpoint RUN --out PLANS/$(basename $m .obj) --no-report; done

Open sheets, closed grid profiles (L, U), a rod, a plate with square holes, a ring and the open tray of
``bench_plan.py``: flat panels, long thin parts, holes, a non-convex part, open and closed
meshes, 0.3–4.5 m. Built with trimesh from the sizes in docs/PLANNING.md, so anyone can remake them.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh
from bench_plan import tray

from paintnet.synth.meshes import grid_solid


def sheet(w: float, h: float, step: float = 50.0) -> trimesh.Trimesh:
    """An open rectangular sheet in the xz plane, facing −y (its front), ``step`` mm cells."""
    nx, nz = int(np.ceil(w / step)), int(np.ceil(h / step))
    x, z = np.meshgrid(np.linspace(0, w, nx + 1), np.linspace(0, h, nz + 1), indexing="ij")
    v = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
    idx = np.arange(v.shape[0]).reshape(nx + 1, nz + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    f = np.concatenate(
        [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)]
    )
    return trimesh.Trimesh(v, f, process=True)


def _grid(xs, ys, zs, solid) -> trimesh.Trimesh:
    """The closed surface of the grid cells ``solid(cx, cy, cz)`` keeps (cell centres, mm)."""
    xs, ys, zs = (np.asarray(v, float) for v in (xs, ys, zs))
    c = [0.5 * (v[1:] + v[:-1]) for v in (xs, ys, zs)]
    occ = solid(*np.meshgrid(*c, indexing="ij"))
    return grid_solid(xs, ys, zs, occ, 50.0)


def l_bracket() -> trimesh.Trimesh:
    """1000 × 700 × 300 mm closed L (two 100 mm-thick legs)."""
    return _grid([0, 100, 1000], [0, 300], [0, 100, 700], lambda x, y, z: (z < 100) | (x < 100))


def u_channel() -> trimesh.Trimesh:
    """600 × 900 × 500 mm closed U (non-convex): a 100 mm base and two 100 mm walls."""
    return _grid(
        [0, 100, 500, 600],
        [0, 900],
        [0, 100, 500],
        lambda x, y, z: (z < 100) | (x < 100) | (x > 500),
    )


def plate_with_holes() -> trimesh.Trimesh:
    """800 × 600 × 20 mm plate with three square through-holes (100, 150 and 200 mm)."""
    holes = ((100, 200, 350, 450), (300, 450, 150, 300), (550, 750, 300, 500))
    xs = sorted({0, 800, *(v for h in holes for v in h[:2])})
    ys = sorted({0, 600, *(v for h in holes for v in h[2:])})

    def solid(x, y, z):
        keep = np.ones(x.shape, bool)
        for x0, x1, y0, y1 in holes:
            keep &= ~((x > x0) & (x < x1) & (y > y0) & (y < y1))
        return keep

    return _grid(xs, ys, [0, 20], solid)


def ring() -> trimesh.Trimesh:
    """Closed annulus, radii 150–300 mm, 200 mm high."""
    return trimesh.creation.annulus(150, 300, 200, sections=96)


def parts() -> dict[str, trimesh.Trimesh]:
    return {
        "flat_panel": sheet(2000, 1000),
        "wall_panel_4p5m": sheet(4500, 2400, step=100.0),
        "l_bracket": l_bracket(),
        "u_channel": u_channel(),
        "long_rod": trimesh.creation.cylinder(40, 2500, sections=48),
        "plate_with_holes": plate_with_holes(),
        "ring": ring(),
        "tray": tray(),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="folder for the OBJ files")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name, mesh in parts().items():
        mesh.export(out / f"{name}.obj")
        print(f"{name}: {len(mesh.vertices)} vertices, watertight {mesh.is_watertight}, "
              f"extent {np.round(mesh.extents).tolist()} mm")  # fmt: skip


if __name__ == "__main__":
    main()
