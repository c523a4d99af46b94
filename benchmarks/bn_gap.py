"""How far a checkpoint's eval-mode network is from the one its training steps saw (by hand;
docs/TRAINING.md, "BatchNorm with batches of mixed parts").

    python benchmarks/bn_gap.py RUN/last.pt DATA RUN/splits.json --train-parts 800 [--score train]

Validates the checkpoint as saved, then with every BatchNorm layer's running statistics
recomputed over ``--train-parts`` of the run's training parts (:func:`paintnet.train.bn.
recompute_batchnorm`), on the run's validation parts or (``--score train``) on as many of its
own training parts.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("data", help="the run's data root")
    ap.add_argument("splits", help="the run's splits.json")
    ap.add_argument("--train-parts", type=int, default=800)
    ap.add_argument("--score", choices=("val", "train"), default="val")
    args = ap.parse_args()

    import torch

    from paintnet.model.build import build_model
    from paintnet.model.runs import open_checkpoint
    from paintnet.train.bn import recompute_batchnorm
    from paintnet.train.data import RunSplits, build_sample_sets
    from paintnet.train.loop import validate

    torch.set_num_threads(1)
    ck = open_checkpoint(args.checkpoint)
    cfg = ck.config
    sp = json.loads(Path(args.splits).read_text(encoding="utf-8"))
    rng = np.random.default_rng(0)
    train = [sp["train"][i] for i in rng.choice(len(sp["train"]), args.train_parts, replace=False)]
    if args.score == "train":
        scored = [sp["train"][i] for i in np.random.default_rng(5).choice(
            len(sp["train"]), len(sp["val"]), replace=False)]  # fmt: skip
    else:
        scored = sp["val"]
    t0 = time.time()
    train_set, score_set = build_sample_sets(args.data, cfg, RunSplits(train, scored))
    print(f"loaded {len(train_set)} + {len(score_set)} parts in {time.time() - t0:.0f} s")
    model = build_model(cfg.model)
    weights = ck.state["model"]
    model.load_state_dict(
        {k: v.float() if v.is_floating_point() else v for k, v in weights.items()}
    )
    cpu = torch.device("cpu")
    v0 = validate(model, score_set, cfg, cpu, "fp32")
    print(f"as saved: loss {v0['loss']:.4f}, PCD {v0['pcd']:.1f} ({args.score} parts)")
    n = recompute_batchnorm(model, train_set, cpu, "fp32", max_samples=len(train_set))
    v1 = validate(model, score_set, cfg, cpu, "fp32")
    print(
        f"statistics recomputed over {n} training parts: loss {v1['loss']:.4f}, PCD {v1['pcd']:.1f}"
    )


if __name__ == "__main__":
    main()
