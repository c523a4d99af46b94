"""Time a catalogue of parts (``paintnet plan --mesh FOLDER``) on 1 and on 2 local workers.

Run by hand (not part of the tests):

    .venv/bin/python benchmarks/bench_batch.py [--parts 20] [--workers 1 2] [--ray]

Writes ``--parts`` boxes of seeded random sizes (``--min-mm`` .. ``--max-mm`` a side, OBJ) into a
temporary folder, plans the folder once per worker count with ``paintnet plan --no-sketch
--no-report`` (baseline on: the same command as the CLI, in this process, worker start-up
included) and prints the wall time of each, the speed-up against the first, and whether every
part's files match the first run's byte for byte (the summaries hold the run's seconds and are
not compared). ``--ray`` adds a run on a local Ray instance of the largest worker count.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np


def tree_bytes(folder: Path) -> dict[str, bytes]:
    return {
        str(f.relative_to(folder)): f.read_bytes()
        for f in sorted(folder.rglob("*"))
        if f.is_file() and not f.name.startswith("summary.")
    }


def main() -> None:
    import trimesh

    from paintnet.cli import main as cli

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", type=int, default=20)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--min-mm", type=float, default=200.0)
    ap.add_argument("--max-mm", type=float, default=450.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--ray", action="store_true", help="also a local Ray instance")
    ap.add_argument("--keep", help="keep the parts and plans in this folder")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()}")
    with tempfile.TemporaryDirectory() as tmp_dir:
        tmp = args.keep or tmp_dir
        parts = Path(tmp) / "parts"
        parts.mkdir(parents=True, exist_ok=True)
        for k in range(args.parts):
            size = rng.uniform(args.min_mm, args.max_mm, size=3)
            trimesh.creation.box(size).export(parts / f"box{k:02d}.obj")
        runs = [(f"--workers {w}", ["--workers", str(w)]) for w in args.workers]
        if args.ray:
            runs.append((f"--ray local ({max(args.workers)} CPUs)",
                         ["--ray", "local", "--workers", str(max(args.workers))]))  # fmt: skip
        first: tuple[float, dict[str, bytes]] | None = None
        for label, extra in runs:
            out = Path(tmp) / label.split()[0].strip("-") / label.split()[1]
            argv = ["-q", "plan", "--mesh", str(parts), "--out", str(out), "--no-sketch",
                    "--no-report", "--no-progress", *extra]  # fmt: skip
            t0 = time.perf_counter()
            rc = cli(argv)
            wall = time.perf_counter() - t0
            files = tree_bytes(out)
            if first is None:
                first = (wall, files)
                note = "reference"
            else:
                differ = sorted(k for k in first[1].keys() | files.keys()
                                if first[1].get(k) != files.get(k))  # fmt: skip
                note = f"speed-up {first[0] / wall:.2f}x, files " + (
                    f"DIFFER: {', '.join(differ)}" if differ else "identical"
                )
            print(f"{label}: {wall:.1f} s wall, exit {rc}, {len(files)} files; {note}")
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
