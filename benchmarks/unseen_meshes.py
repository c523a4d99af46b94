"""Issue 12's unseen-mesh target: the learned program alone on eight meshes no generator made.

    python benchmarks/unseen_meshes.py --checkpoint RUN --out OUT [--join tau|masks] [--tau 0.15] \
        [--pace area|none]

For every mesh of ``plan_meshes.py`` (written to ``OUT/meshes``) it runs exactly the commands
docs/TRAINING.md shows, in process::

    paintnet predict  --checkpoint RUN --mesh M.obj --units mm --join J --pace P --out OUT/pred/M
    paintnet simulate --mesh M.obj --trajectory OUT/pred/M/trajectory_joined.txt \
        --timing-from OUT/pred/M/prediction.json --no-png --out OUT/sim/M

so the figures are the joined prediction's, timed per pose by the run's part-scaled spray-time
rule, with **no plan completion**. It prints a Markdown table (share of the area at the target
film, 15 µm by default; painted at all; mean film; strokes; spray seconds) and writes
``OUT/results.json``. The meshes have no expert: "the expert's time" is the run's fit
extrapolated to each mesh's area.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from plan_meshes import parts

from paintnet.cli import main as paintnet_main


def _run(argv: list[str]) -> None:
    rc = paintnet_main(["-q", *argv])
    if rc != 0:
        raise SystemExit(f"paintnet {' '.join(argv)} exited {rc}")


def measure(
    checkpoint: str, out: Path, join: str, tau: float | None, pace: str = "area"
) -> list[dict]:
    meshes = out / "meshes"
    meshes.mkdir(parents=True, exist_ok=True)
    rows = []
    for name, mesh in parts().items():
        t0 = time.perf_counter()
        path = meshes / f"{name}.obj"
        mesh.export(path)
        pred, sim = out / "pred" / name, out / "sim" / name
        argv = ["predict", "--checkpoint", checkpoint, "--mesh", str(path), "--units", "mm"]
        argv += ["--join", join, "--pace", pace, "--out", str(pred)]
        _run(argv + (["--tau", str(tau)] if tau is not None else []))
        _run(
            ["simulate", "--mesh", str(path), "--units", "mm", "--no-png", "--out", str(sim)]
            + ["--trajectory", str(pred / "trajectory_joined.txt")]
            + ["--timing-from", str(pred / "prediction.json")]
        )
        info = json.loads((pred / "prediction.json").read_text())
        rep = json.loads((sim / "report.json").read_text())
        row = {
            "mesh": name,
            "area_m2": float(mesh.area) / 1e6,
            "area_above_target_percent": rep["area_above_target_percent"],
            "target_film_um": rep["metrics"]["target_film_um"],
            "painted_area_percent": rep["metrics"]["painted_area_percent"],
            "mean_film_um": rep["mean_film_um"] or 0.0,  # None: nothing painted
            "strokes": info["joined"]["strokes"],
            "spray_time_s": rep["metrics"]["spray_time_s"],
        }
        rows.append(row)
        print(f"{name}: {row['area_above_target_percent']:.1f} % at target, "
              f"{time.perf_counter() - t0:.0f} s", flush=True)  # fmt: skip
    return rows


def table(rows: list[dict]) -> str:
    target = rows[0]["target_film_um"]
    lines = [
        f"| mesh | area m² | area ≥ {target:g} µm | painted at all | mean film µm | strokes | spray s |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['mesh']} | {r['area_m2']:.2f} | {r['area_above_target_percent']:.1f} % | "
            f"{r['painted_area_percent']:.1f} % | {r['mean_film_um']:.1f} | {r['strokes']} | "
            f"{r['spray_time_s']:.0f} |"
        )
    total = sum(r["area_m2"] for r in rows)
    mean = sum(r["area_above_target_percent"] for r in rows) / len(rows)
    weighted = sum(r["area_above_target_percent"] * r["area_m2"] for r in rows) / total
    hits = sum(r["area_above_target_percent"] >= 50.0 for r in rows)
    lines.append(
        f"| mean (area-weighted) | {total:.2f} | {mean:.1f} % ({weighted:.1f} %) | | | | "
        f"{sum(r['spray_time_s'] for r in rows):.0f} |"
    )
    lines.append(f"\n≥ 50 % at {target:g} µm on {hits} of {len(rows)} meshes.")
    return "\n".join(lines)


def cli() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", required=True, help="run folder or checkpoint")
    ap.add_argument("--out", required=True, help="folder for meshes, predictions, simulations")
    ap.add_argument("--join", choices=("tau", "masks", "auto"), default="auto")
    ap.add_argument("--tau", type=float, default=None, help="threshold of --join tau")
    ap.add_argument("--pace", choices=("area", "none"), default="area", help="predict's --pace")
    args = ap.parse_args()
    out = Path(args.out)
    rows = measure(args.checkpoint, out, args.join, args.tau, args.pace)
    info = {"checkpoint": args.checkpoint, "join": args.join, "pace": args.pace, "rows": rows}
    (out / "results.json").write_text(json.dumps(info, indent=2))
    print(table(rows))


if __name__ == "__main__":
    cli()
