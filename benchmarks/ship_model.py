"""Ship a trained run as paintnet's default model (maintainers, by hand; docs/MODELS.md).

    python benchmarks/ship_model.py RUN --name paintnet-synth5-v1 --card card.json

Writes ``paintnet/model/weights/<name>.pt`` (half precision, weights and config only) and its
entry in ``models.json`` (SHA-256, size, the run's data and recipe, the card's held-out figures
from ``benchmarks/eval_model.py --out card.json``), and makes it the default.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", help="run folder (its best.pt) or checkpoint file")
    ap.add_argument("--name", required=True)
    ap.add_argument("--card", required=True, help="benchmarks/eval_model.py's JSON")
    ap.add_argument("--summary", required=True, help="one line: what it is")
    ap.add_argument("--data", required=True, help="one line: the training data")
    ap.add_argument("--machine", required=True, help="one line: where it was trained")
    ap.add_argument("--heldout", required=True, help="one line: the held-out parts of the card")
    ap.add_argument(
        "--budget",
        help="one line: the training budget (default: from the run's summary.json and log.csv; "
        "give it for a run of several stages or one stopped by hand, which wrote no summary)",
    )
    args = ap.parse_args()

    from paintnet.model.checkpoint import checkpoint_file, load_checkpoint
    from paintnet.model.shipped import register_model

    src = checkpoint_file(args.run)
    ck = load_checkpoint(src)
    cfg = ck["config"]
    summary_json = Path(src).parent / "summary.json"
    run_summary = json.loads(summary_json.read_text()) if summary_json.is_file() else {}
    log_csv = Path(src).parent / "log.csv"
    if log_csv.is_file():  # one row per epoch after the header
        run_summary["epochs_run"] = len(log_csv.read_text().strip().splitlines()) - 1
    card = json.loads(Path(args.card).read_text())
    trained = {
        "data": args.data,
        "recipe": f"preset {cfg.get('preset')!r}, kind {cfg['model']['kind']}, "
        f"{cfg['data']['pc_points']} points, L = {cfg['data']['traj_points']}, "
        f"λ = {cfg['data']['lambda_points']}, batch {cfg['batch_size']}, lr {cfg['lr']}",
        "budget": args.budget
        or f"{run_summary.get('budget_used_s', float('nan')) / 60:.0f} min wall clock, "
        f"{run_summary.get('epochs_run', ck['epoch'])} epochs, {run_summary.get('steps', ck['step'])} "
        f"steps, best epoch {run_summary.get('best_epoch', ck['epoch'])}",
        "machine": args.machine,
    }
    rule = (
        f"{args.heldout}; PCD ×10⁴ at L = "
        f"{card['traj_points']} in the category's scale; PC and area at target of the joined, "
        "paced program alone (per-pose timing)"
    )
    figures = {
        "rule": rule,
        "per_category": {
            cat: {
                "parts": s["parts"],
                "PCD": round(s["pcd_category"], 1),
                "PCD_run_scale": round(s["pcd_run"], 1),
                "PC_joined_%": round(s["pc_joined_percent"], 1),
                "at_target_%": round(s["area_at_target_percent"], 1),
            }
            for cat, s in card["summary"].items()
        },
    }
    m = register_model(
        src,
        args.name,
        summary=args.summary,
        categories=cfg["categories"],
        trained=trained,
        figures=figures,
    )
    print(f"{m.name}: {m.file} ({m.size_bytes / 2**20:.1f} MiB, sha256 {m.sha256})")


if __name__ == "__main__":
    main()
