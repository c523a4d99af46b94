"""Time `paintnet generate`: the four synthetic categories at a reduced count, extrapolated.

Run by hand (not part of the tests):

    .venv/bin/python benchmarks/bench_generate.py --num-samples 12 [--dt-s 0.004]

Generates ``--num-samples`` samples of each category into a temporary folder (the same code
path as the CLI, files included), then extrapolates time and disk size linearly to the paper's
counts (300 / 145 / 312 / 88), since every sample costs about the same on average.
"""

from __future__ import annotations

import argparse
import tempfile
import time

from paintnet.conventions import CATEGORIES, SAMPLE_DT_S
from paintnet.synth.generate import PAPER_COUNTS, generate_dataset


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--num-samples", type=int, default=12)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--dt-s", type=float, default=SAMPLE_DT_S)
    args = ap.parse_args()
    rows, tot_s, tot_b = [], 0.0, 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for c in CATEGORIES:
            t0 = time.perf_counter()
            st = generate_dataset(tmp, c, args.num_samples, seed=args.seed, dt_s=args.dt_s)
            dt = time.perf_counter() - t0
            per_s, per_b = dt / st.samples, st.bytes_written / st.samples
            n = PAPER_COUNTS[c]
            tot_s += per_s * n
            tot_b += per_b * n
            rows.append(
                f"| {c} | {st.samples} | {per_s:.3f} | {per_b / 1e6:.2f} | {st.poses_mean:.0f} | "
                f"{st.strokes_mean:.1f} ± {st.strokes_std:.1f} | {st.max_vertex_distance_mm_mean:.0f} | "
                f"{n} | {per_s * n:.0f} | {per_b * n / 1e9:.2f} |"
            )
    print(f"dt_s = {args.dt_s}, seed {args.seed}\n")
    print(
        "| category | generated | s/sample | MB/sample | poses/sample | strokes | max vertex dist mm | paper count | est. s | est. GB |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    print(f"\npaper counts (845 samples): about {tot_s / 60:.1f} min and {tot_b / 1e9:.2f} GB")


if __name__ == "__main__":
    main()
