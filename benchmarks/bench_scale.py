"""Benchmark of cost against part size: wall time and peak memory per stage, 10 k to 1 M faces.

Parts (made in the parent process and written as PLY): a generated part (a ``containers`` bin of :mod:`paintnet.synth`, subdivided) and a
geodesic icosphere of radius 250 mm (each icosahedron face cut into k² triangles, so the face
count can be chosen: 20·k²), at about each ``--faces`` count up to ``--max-faces``. Stages, run
in order in one child process per part and size (under ``--mem-gb`` of address space, so a part
that does not fit is a row saying so, not a dead machine):

1. *load*: ``load_mesh`` of the PLY file (repair included);
2. *surface*: ``prepare_surface`` (the evaluation surface) and the paintable mask;
3. *simulate*: the raster baseline planned on the part and simulated on that surface
   (``simulate_part``, constant speed);
4. *plan*: ``paintnet plan --mesh part.ply --no-sketch --no-baseline --no-report`` (the whole
   command, loading included).

Each row gives the stage's wall time and the child's peak RSS at the end of the stage
(``ru_maxrss``: it only grows, so a stage's figure is the peak so far). Run by hand:
``.venv/bin/python benchmarks/bench_scale.py --max-faces 100000``; prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

FACES = (10_000, 100_000, 1_000_000)
PARTS = ("container", "icosphere")


def icosphere(faces: int, radius_mm: float = 250.0):  # -> trimesh.Trimesh
    """A geodesic sphere of about ``faces`` triangles (20·k², k = round(sqrt(faces / 20)))."""
    import trimesh

    ico = trimesh.creation.icosahedron()
    k = max(1, round(math.sqrt(faces / 20)))
    i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
    keep = i + j <= k
    i, j = i[keep], j[keep]
    index = -np.ones((k + 1, k + 1), dtype=np.int64)
    index[i, j] = np.arange(len(i))
    a, b = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    up = a + b <= k - 1
    down = a + b <= k - 2
    tri = np.concatenate(
        [
            np.stack([index[a[up], b[up]], index[a[up] + 1, b[up]], index[a[up], b[up] + 1]], 1),
            np.stack(
                [
                    index[a[down] + 1, b[down]],
                    index[a[down] + 1, b[down] + 1],
                    index[a[down], b[down] + 1],
                ],
                1,
            ),
        ]
    )
    w = np.stack([k - i - j, i, j], 1) / k  # barycentric weights of the grid points
    verts, faces_out = [], []
    for n, f in enumerate(ico.faces):
        verts.append(w @ ico.vertices[f])
        faces_out.append(tri + n * len(i))
    v = np.concatenate(verts)
    v = v / np.linalg.norm(v, axis=1, keepdims=True)
    _, first, inv = np.unique(np.round(v, 9), axis=0, return_index=True, return_inverse=True)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first)] = np.arange(len(first))
    f = rank[inv.ravel()][np.concatenate(faces_out)]
    mesh = trimesh.Trimesh(v[np.sort(first)] * radius_mm, f, process=False)
    mesh.fix_normals()
    return mesh


def container(faces: int):  # -> trimesh.Trimesh
    """The first ``containers`` part of seed 0, subdivided to about ``faces`` triangles."""
    import trimesh

    from paintnet.synth.generate import build_part

    part, _ = build_part("containers", 0, 0)
    v, f = np.asarray(part.mesh.vertices), np.asarray(part.mesh.faces)
    edge = math.sqrt(4 * float(part.mesh.area) / (math.sqrt(3) * faces))
    for _ in range(8):  # halving subdivision lands within a factor 4: tune the edge
        sv, sf = trimesh.remesh.subdivide_to_size(v, f, edge, max_iter=30)
        if len(f) >= faces or 0.7 * faces <= len(sf) <= 1.4 * faces:
            break
        edge *= math.sqrt(len(sf) / faces)
    else:
        sv, sf = v, f
    return trimesh.Trimesh(sv, sf if len(f) < faces else f, process=False)


def _peak_gb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # kB on Linux


def child(part: str, faces: int, work: Path) -> None:
    """Run the stages on one part, printing one JSON line per stage."""
    from paintnet.cli import main
    from paintnet.io.mesh import load_mesh
    from paintnet.planners import plan_raster
    from paintnet.program import Timing
    from paintnet.sim import SprayParams, paintable_mask, prepare_surface, simulate_part

    path = work / f"{part}_{faces}.ply"

    def report(stage: str, t0: float, **extra) -> None:
        row = {"stage": stage, "s": time.perf_counter() - t0, "peak_gb": _peak_gb(), **extra}
        print(json.dumps(row), flush=True)

    t0 = time.perf_counter()
    mesh = load_mesh(path)
    report("load", t0, faces=len(mesh.faces), vertices=len(mesh.vertices))
    params = SprayParams()
    t0 = time.perf_counter()
    surface = prepare_surface(mesh, params)
    paintable_mask(surface, params.standoff_mm)
    report("surface", t0, eval_vertices=surface.num_vertices)
    t0 = time.perf_counter()
    program = plan_raster(mesh)
    res = simulate_part(surface, program, params=params, timing=Timing.constant_speed(400.0))
    report(
        "simulate",
        t0,
        poses=program.num_poses,
        at_target=res.metrics["paintable_above_target_percent"],
    )
    del surface, res
    t0 = time.perf_counter()
    rc = main(["plan", "--mesh", str(path), "--no-sketch", "--no-baseline", "--no-report",
               "--no-progress", "--out", str(work / "plan")])  # fmt: skip
    final = json.loads((work / "plan" / "plan.json").read_text())["final"] if rc == 0 else {}
    report("plan", t0, rc=rc, at_target=final.get("paintable_above_target_percent"))


def run_one(part: str, faces: int, mem_gb: float, timeout_s: float) -> list[dict]:
    """The child's stage rows; a failed child adds a row saying how it ended."""

    def cap() -> None:
        lim = int(mem_gb * 1e9)
        resource.setrlimit(resource.RLIMIT_AS, (lim, lim))

    with tempfile.TemporaryDirectory() as d:
        mesh = icosphere(faces) if part == "icosphere" else container(faces)
        mesh.export(Path(d) / f"{part}_{faces}.ply")  # made here: not in the child's peak
        del mesh
        cmd = [sys.executable, __file__, "--child", part, str(faces), d]
        try:
            p = subprocess.run(
                cmd, capture_output=True, text=True, timeout=timeout_s, preexec_fn=cap
            )
            out, err, rc = p.stdout, p.stderr, p.returncode
        except subprocess.TimeoutExpired as e:
            out = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
            err, rc = f"timed out after {timeout_s:.0f} s", -1
    rows = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    if rc != 0:
        last = (err.strip().splitlines() or ["?"])[-1]
        rows.append({"stage": "failed", "s": math.nan, "peak_gb": math.nan, "error": last[:120]})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-faces", type=int, default=1_000_000)
    ap.add_argument("--min-faces", type=int, default=0)
    ap.add_argument("--parts", default=",".join(PARTS))
    ap.add_argument("--mem-gb", type=float, default=12.0, help="address-space cap per child")
    ap.add_argument("--timeout-s", type=float, default=900.0, help="per part and size")
    ap.add_argument("--child", nargs=3, metavar=("PART", "FACES", "DIR"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child[0], int(args.child[1]), Path(args.child[2]))
        return
    import os

    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, python {platform.python_version()}"
    )
    print("| part | faces | vertices | eval vertices | stage | s | peak RSS GB | note |")
    print("|---|---:|---:|---:|---|---:|---:|---|")
    for part in args.parts.split(","):
        for faces in (n for n in FACES if args.min_faces <= n <= args.max_faces):
            rows = run_one(part, faces, args.mem_gb, args.timeout_s)
            info: dict = {}
            for r in rows:
                info.update({k: r[k] for k in ("faces", "vertices", "eval_vertices") if k in r})
                note = ", ".join(
                    f"{k} {v:.2f}" if isinstance(v, float) else f"{k} {v}"
                    for k, v in r.items()
                    if k in ("poses", "at_target", "rc", "error") and v is not None
                )
                print(
                    f"| {part} | {info.get('faces', faces)} | {info.get('vertices', '')} | "
                    f"{info.get('eval_vertices', '')} | {r['stage']} | {r['s']:.1f} | "
                    f"{r['peak_gb']:.2f} | {note} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
