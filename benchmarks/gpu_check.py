"""One prepared GPU check (≤ 10 minutes): paper-configuration step times, a few hundred steps
of ``paintnet train --preset paper-cuboids`` on generated parts, and a 1-GPU nccl DDP smoke.

Run it from the repository root on a machine with a CUDA GPU::

    .venv/bin/python benchmarks/gpu_check.py --out gpu_check.json

It writes every number to the JSON (and prints it); each stage has its own time limit, and a
stage that fails or runs out of time is recorded as such while the others still run. Stages:

1. ``step``: training-step times at the paper's configuration (B 32, 5120 points, K* 666, λ 4,
   PointNet++ SSG at the paper's sizes, cached neighbourhoods, fused Adam) on synthetic tensors
   for fp32, bf16 autocast and bf16 + ``torch.compile``, synchronised CUDA timings.
2. ``train``: ``paintnet generate --category cuboids`` (``--parts`` parts) and
   ``paintnet train --preset paper-cuboids`` for ``--epochs`` epochs (96 parts: 77 train, 69
   after the validation carve-out, 2 steps of 32 per epoch, so 150 epochs = 300 steps); reads the run's
   summary.json (steps, seconds, best validation PCD, precision).
3. ``ddp``: ``torchrun --nproc_per_node 1`` of this script's ``--ddp-worker``: joins an nccl
   process group (world size 1), wraps the paper model in DistributedDataParallel, runs a few
   steps and checks that the all-reduced gradients equal the local ones.

``--device cpu --backend gloo`` runs the same stages on a CPU with tiny sizes (how the script
itself is tested, ``tests/test_gpu_check.py``); the numbers mean nothing there.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="gpu_check.json", help="JSON file for the numbers")
    ap.add_argument("--device", default="cuda", help="cuda (default) or cpu (tests only)")
    ap.add_argument("--backend", default="nccl", choices=("nccl", "gloo"), help="DDP backend")
    ap.add_argument("--stages", default="step,train,ddp", help="comma-separated subset")
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--points", type=int, default=5120)
    ap.add_argument("--k", type=int, default=666)
    ap.add_argument("--steps", type=int, default=20, help="timed steps per step config")
    ap.add_argument("--step-configs", default="fp32,bf16,bf16-compile")
    ap.add_argument("--parts", type=int, default=96, help="generated cuboids for the train stage")
    ap.add_argument("--epochs", type=int, default=150, help="epochs of the train stage")
    ap.add_argument("--train-preset", default="paper-cuboids")
    ap.add_argument("--train-extra", default="", help="extra flags for paintnet train")
    ap.add_argument("--ddp-steps", type=int, default=5)
    ap.add_argument("--encoder", default="paper", help="encoder preset of step and ddp stages")
    ap.add_argument("--work", default=None, help="scratch folder (default: a temp folder)")
    ap.add_argument("--limit-s", type=float, default=570.0, help="whole-script wall budget")
    ap.add_argument("--ddp-worker", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    unknown = set(args.stages.split(",")) - {"step", "train", "ddp"}
    if unknown:
        ap.error(f"unknown stages {sorted(unknown)}")
    return args


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH", "")]))
    return env


def _sync(device: Any) -> None:
    import torch

    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _data(batch: int, points: int, k: int, lam: int, seed: int) -> tuple:
    """Box-surface clouds and padded random GT segments (as bench_train_step.py draws them)."""
    import numpy as np
    import torch

    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1, 1, (batch, points, 3))
    axis = rng.integers(0, 3, (batch, points))
    side = np.sign(np.take_along_axis(pts, axis[..., None], 2))
    np.put_along_axis(pts, axis[..., None], side, 2)
    gt = rng.normal(0, 0.5, (batch, k + 20, lam, 6))
    lengths = rng.integers(max(1, k - 40), k + 20, batch)
    return (
        torch.from_numpy(pts.astype(np.float32)),
        torch.from_numpy(gt.astype(np.float32)),
        torch.from_numpy(lengths),
    )


def _model_and_data(args: argparse.Namespace, device: Any, seed: int = 0) -> tuple:
    from paintnet.model.build import ModelConfig, build_model, compute_groups

    cfg = ModelConfig(num_segments=args.k, lambda_points=4).with_encoder(args.encoder)
    pts, gt, lengths = _data(args.batch, args.points, args.k, 4, seed)
    groups = compute_groups(pts.numpy(), cfg).to_torch(device)
    model = build_model(cfg, seed=0).to(device).train()
    return model, pts.to(device), gt.to(device), lengths.to(device), groups


def stage_step(args: argparse.Namespace) -> dict[str, Any]:
    """Step times at the paper configuration for each of ``--step-configs``."""
    import torch

    device = torch.device(args.device)
    out: dict[str, Any] = {}
    for name in args.step_configs.split(","):
        out[name] = _time_step_config(args, device, name)
        if device.type == "cuda":
            out[name]["peak_mem_gb"] = torch.cuda.max_memory_allocated(device) / 2**30
            torch.cuda.reset_peak_memory_stats(device)
    return out


def _time_step_config(args: argparse.Namespace, device: Any, name: str) -> dict[str, Any]:
    import torch

    from paintnet.losses import paintnet_loss
    from paintnet.model.build import compile_model

    model, pts, gt, lengths, groups = _model_and_data(args, device)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3, fused=True)
    bf16 = name.startswith("bf16")
    if name.endswith("compile"):
        compile_model(model)

    def step() -> None:
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
            pred = model(pts, groups=groups)
        loss = paintnet_loss(pred, gt, lengths)[0]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    t = time.perf_counter()
    step()
    _sync(device)
    first = time.perf_counter() - t
    for _ in range(2):
        step()
    _sync(device)
    times = []
    for _ in range(args.steps):
        t = time.perf_counter()
        step()
        _sync(device)
        times.append(time.perf_counter() - t)
    times.sort()
    return {
        "first_step_s": first,
        "step_best_s": times[0],
        "step_median_s": times[len(times) // 2],
        "steps": len(times),
    }


def _run(cmd: list[str], timeout: float, log: Path) -> dict[str, Any]:
    t = time.perf_counter()
    with open(log, "w", encoding="utf-8") as fh:
        try:
            rc = subprocess.run(
                cmd, stdout=fh, stderr=subprocess.STDOUT, timeout=timeout, env=_env(), cwd=ROOT
            ).returncode
        except subprocess.TimeoutExpired:
            rc = "timeout"
    res: dict[str, Any] = {"cmd": " ".join(cmd), "rc": rc, "wall_s": time.perf_counter() - t}
    if rc != 0:
        res["log_tail"] = log.read_text(encoding="utf-8", errors="replace")[-3000:]
    return res


def stage_train(args: argparse.Namespace, work: Path, deadline: float) -> dict[str, Any]:
    """Generate ``--parts`` cuboids, then a few hundred steps of the paper preset."""
    data, run = work / "data", work / "run"
    py = [sys.executable, "-m", "paintnet"]
    workers = str(max(1, min(8, (os.cpu_count() or 2) - 1)))
    gen_cmd = [*py, "generate", "--category", "cuboids", "--num-samples", str(args.parts)]
    gen = _run(
        [*gen_cmd, "--out", str(data), "--workers", workers],
        max(10.0, min(150.0, deadline - time.perf_counter())),
        work / "generate.log",
    )
    res: dict[str, Any] = {"generate": gen}
    if gen["rc"] != 0:
        return res
    cmd = [*py, "train", "--preset", args.train_preset, "--data", str(data), "--category"]
    cmd += ["cuboids", "--out", str(run), "--epochs", str(args.epochs), "--no-progress"]
    cmd += ["--device", args.device, *args.train_extra.split()]
    res["train"] = _run(cmd, max(10.0, deadline - time.perf_counter()), work / "train.log")
    summary = run / "summary.json"
    if summary.exists():
        res["summary"] = json.loads(summary.read_text(encoding="utf-8"))
        s = res["summary"]
        if s.get("steps"):
            res["seconds_per_step_incl_validation"] = s["seconds"] / s["steps"]
    return res


def stage_ddp(args: argparse.Namespace, work: Path, deadline: float) -> dict[str, Any]:
    """torchrun (1 process) of :func:`ddp_worker`; its JSON line is the result."""
    result_file = work / "ddp.json"
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "1"]
    cmd += [__file__, "--ddp-worker", "--device", args.device, "--backend", args.backend]
    cmd += ["--batch", str(args.batch), "--points", str(args.points), "--k", str(args.k)]
    cmd += ["--ddp-steps", str(args.ddp_steps), "--encoder", args.encoder]
    cmd += ["--out", str(result_file)]
    res = _run(cmd, max(10.0, min(180.0, deadline - time.perf_counter())), work / "ddp.log")
    if result_file.exists():
        res.update(json.loads(result_file.read_text(encoding="utf-8")))
    return res


def ddp_worker(args: argparse.Namespace) -> int:
    """One rank: nccl (or gloo) group, DDP-wrapped paper model, a few steps, gradient check."""
    import torch
    import torch.distributed as dist
    from torch import nn

    from paintnet.losses import paintnet_loss

    rank, world = int(os.environ["RANK"]), int(os.environ["WORLD_SIZE"])
    device = torch.device(args.device)
    if device.type == "cuda":
        device = torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
        torch.cuda.set_device(device)
    t = time.perf_counter()
    dist.init_process_group(backend=args.backend)
    init_s = time.perf_counter() - t
    model, pts, gt, lengths, groups = _model_and_data(args, device, seed=rank)
    ddp = nn.parallel.DistributedDataParallel(
        model, device_ids=[device.index] if device.type == "cuda" else None
    )
    opt = torch.optim.Adam(ddp.parameters(), lr=1e-3)
    losses, times = [], []
    for _ in range(args.ddp_steps):
        t = time.perf_counter()
        loss = paintnet_loss(ddp(pts, groups=groups), gt, lengths)[0]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        _sync(device)
        times.append(time.perf_counter() - t)
        losses.append(float(loss))
    # gradients are the mean over ranks: with one rank, all-reducing them again changes nothing
    grad = torch.cat([p.grad.flatten() for p in model.parameters()])
    reduced = grad.clone()
    dist.all_reduce(reduced)
    grads_agree = bool(torch.allclose(reduced / world, grad))
    dist.barrier()
    dist.destroy_process_group()
    if rank == 0:
        res = {
            "backend": args.backend,
            "world_size": world,
            "device": str(device),
            "init_s": init_s,
            "losses": losses,
            "step_s": times,
            "grads_agree": grads_agree,
            "ok": grads_agree and all(v == v for v in losses),  # no NaN
        }
        Path(args.out).write_text(json.dumps(res, indent=1), encoding="utf-8")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    if args.ddp_worker:
        return ddp_worker(args)
    start = time.perf_counter()
    deadline = start + args.limit_s
    import torch

    result: dict[str, Any] = {
        "torch": torch.__version__,
        "cuda_available": torch.cuda.is_available(),
        "device": args.device,
        "config": {k: v for k, v in vars(args).items() if k != "ddp_worker"},
    }
    if args.device.startswith("cuda"):
        if not torch.cuda.is_available():
            print("gpu_check: CUDA is not available on this machine", file=sys.stderr)
            return 2
        result["gpu"] = torch.cuda.get_device_name(0)
    stages = args.stages.split(",")
    with tempfile.TemporaryDirectory(prefix="paintnet-gpu-check-") as tmp:
        work = Path(args.work or tmp)
        work.mkdir(parents=True, exist_ok=True)
        for name in ("step", "train", "ddp"):
            if name not in stages:
                continue
            if time.perf_counter() > deadline:
                result[name] = {"skipped": "out of time"}
                continue
            t = time.perf_counter()
            try:
                if name == "step":
                    result[name] = stage_step(args)
                elif name == "train":
                    result[name] = stage_train(args, work, deadline - 90.0)
                else:
                    result[name] = stage_ddp(args, work, deadline)
            except Exception as e:  # a failed stage is a result, not a crash
                result[name] = {"error": f"{type(e).__name__}: {e}"}
            result[name + "_wall_s"] = time.perf_counter() - t
            Path(args.out).write_text(json.dumps(result, indent=1), encoding="utf-8")
    result["total_wall_s"] = time.perf_counter() - start
    Path(args.out).write_text(json.dumps(result, indent=1), encoding="utf-8")
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
