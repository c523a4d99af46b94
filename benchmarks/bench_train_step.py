"""Training-step and single-part forward timings: paintnet's planner vs a naive reference-style one.

Paper configuration by default: B = 32 clouds of 5120 points, K* = 666 segments of λ = 4 poses,
PointNet++ SSG at the paper's sizes. Every configuration runs in its own subprocess, so its peak
resident memory (``ru_maxrss``) is its own.

Configurations:

* ``naive``: what the authors' code does — Conv2d 1×1 + BatchNorm2d layout, FPS as a Python loop
  over a dense distance tensor and a sort-based ball query *every step*, dense ``cdist`` Chamfer
  losses, default (non-fused) Adam, fp32.
* ``fp32`` / ``bf16``: paintnet — neighbourhoods precomputed once (they are fixed per training
  cloud; their one-off cost is reported as ``groups_s``), Linear + BatchNorm1d channels-last
  layout, argmin-then-gather Chamfer, fused Adam; ``bf16`` adds CPU bf16 autocast.
* ``bf16-online``: as ``bf16`` but FPS + ball query (numba) inside every step.
* ``fp32-compile`` / ``bf16-compile``: ``paintnet.model.build.compile_model`` (first step, which
  compiles, reported separately).
* ``fp32-sysmalloc`` / ``bf16-sysmalloc``: as ``fp32`` / ``bf16`` but with glibc's default malloc
  (``PAINTNET_CPU_ALLOCATOR=system``); every other paintnet config runs with
  :func:`paintnet.runtime.keep_freed_memory`, as training on a CPU does.
* ``fp32-nnbn``: as ``fp32`` but with ``nn.BatchNorm1d`` + ReLU in the shared MLPs
  (``PAINTNET_BATCHNORM=nn``) instead of the fused float32 kernels of
  :mod:`paintnet.model.batchnorm`.

Usage::

    python benchmarks/bench_train_step.py                       # all configs, paper sizes
    python benchmarks/bench_train_step.py --configs naive,bf16 --batch 8 --steps 3
    python benchmarks/bench_train_step.py --configs fp32,fp32-nnbn --preset cpu   # cpu preset
    BENCH_THREADS=1 python benchmarks/bench_train_step.py ...   # torch threads per worker

Besides wall times it reports process CPU seconds (all threads): on a shared machine the wall
time depends on the other jobs, the CPU time much less (with 1 thread it is the work done).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from paintnet.losses import paintnet_loss
from paintnet.model.batchnorm import BATCHNORM_ENV
from paintnet.model.build import ModelConfig, build_model, compile_model, compute_groups
from paintnet.model.ops_reference import ball_query_reference, fps_reference
from paintnet.runtime import ALLOCATOR_ENV, keep_freed_memory

ALL_CONFIGS = (
    "naive",
    "fp32",
    "bf16",
    "bf16-online",
    "fp32-compile",
    "bf16-compile",
    "fp32-sysmalloc",
    "bf16-sysmalloc",
    "fp32-nnbn",
)


# ----------------------------------------------------------------------------- naive reference
class RefSA(nn.Module):
    """Reference-style SA level: dense FPS/ball query each call, Conv2d(1x1)+BN2d on (B,C,ns,S)."""

    def __init__(self, npoint, radius, nsample, c_in, widths, group_all=False):
        super().__init__()
        self.npoint, self.radius, self.nsample, self.group_all = npoint, radius, nsample, group_all
        dims = (c_in + 3, *widths)
        self.convs = nn.ModuleList(nn.Conv2d(a, b, 1) for a, b in zip(dims, dims[1:]))
        self.bns = nn.ModuleList(nn.BatchNorm2d(b) for b in widths)

    def forward(self, xyz, feats):
        b = xyz.shape[0]
        if self.group_all:
            new_xyz = None
            grouped = xyz[:, None] if feats is None else torch.cat([xyz, feats], -1)[:, None]
        else:
            idx = fps_reference(xyz, self.npoint)
            rows = torch.arange(b)[:, None]
            new_xyz = xyz[rows, idx]
            nb = ball_query_reference(xyz, new_xyz, self.radius, self.nsample)
            grouped = xyz[rows[..., None], nb] - new_xyz[:, :, None]
            if feats is not None:
                grouped = torch.cat([grouped, feats[rows[..., None], nb]], -1)
        x = grouped.permute(0, 3, 2, 1)  # (B, C, ns, S)
        for conv, bn in zip(self.convs, self.bns):
            x = F.relu(bn(conv(x)))
        return new_xyz, torch.max(x, 2)[0].transpose(1, 2)  # (B, S, C)


class RefPlanner(nn.Module):
    def __init__(self, k, lam, hidden=(1024, 1024), weight_orient=0.25):
        super().__init__()
        self.sa1 = RefSA(512, 0.2, 32, 0, (64, 64, 128))
        self.sa2 = RefSA(128, 0.4, 64, 128, (128, 128, 256))
        self.sa3 = RefSA(None, None, None, 256, (256, 512, 1024), group_all=True)
        layers, c = [], 1024
        for h in hidden:
            layers += [nn.Linear(c, h), nn.BatchNorm1d(h), nn.ReLU(), nn.Dropout(0.3)]
            c = h
        self.mlp = nn.Sequential(*layers)
        self.fc3 = nn.Linear(c, k * lam * 3)
        self.fc_normals = nn.Linear(c, k * lam * 3)
        self.k, self.lam, self.w = k, lam, weight_orient

    def forward(self, points):
        xyz, f = self.sa1(points, None)
        xyz, f = self.sa2(xyz, f)
        _, g = self.sa3(xyz, f)
        h = self.mlp(g[:, 0])
        pos = self.fc3(h).view(-1, self.k * self.lam, 3)
        d = F.normalize(torch.tanh(self.fc_normals(h)).view(-1, self.k * self.lam, 3), dim=-1)
        return torch.cat([pos, d * self.w], -1).view(-1, self.k, self.lam, 6)


def ref_chamfer(x, y, y_len):
    """Dense cdist Chamfer, both directions, padded y masked."""
    d = torch.cdist(x, y) ** 2
    mask = torch.arange(y.shape[1])[None, :] < y_len[:, None]
    d = d.masked_fill(~mask[:, None, :], float("inf"))
    a = d.min(2)[0].mean(1)
    bm = d.min(1)[0].masked_fill(~mask, 0.0)
    return (a + bm.sum(1) / y_len).mean()


def ref_loss(pred, gt, gt_len, alpha=0.5):
    y2s = ref_chamfer(pred.flatten(2), gt.flatten(2), gt_len)
    v0 = pred[:, :, 1, :3] - pred[:, :, 0, :3]
    v1 = pred[:, :, -1, :3] - pred[:, :, -2, :3]
    b = torch.cat([pred[:, :, 0], v0], -1)
    e = torch.cat([pred[:, :, -1], v1], -1)
    d = torch.cdist(b, e) ** 2
    eye = torch.eye(d.shape[1], dtype=torch.bool)
    d = d.masked_fill(eye, float("inf"))
    b2e = (d.min(2)[0].sum(1) + d.min(1)[0].sum(1)) / (2 * d.shape[1])
    return y2s + alpha * b2e.mean()


# ----------------------------------------------------------------------------- worker
def _data(batch, points, k, lam, seed=0):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-1, 1, (batch, points, 3))
    axis = rng.integers(0, 3, (batch, points))
    np.put_along_axis(pts, axis[..., None], np.sign(np.take_along_axis(pts, axis[..., None], 2)), 2)
    gt = rng.normal(0, 0.5, (batch, k + 20, lam, 6))
    lengths = rng.integers(k - 40, k + 20, batch)
    return (
        torch.from_numpy(pts.astype(np.float32)),
        torch.from_numpy(gt.astype(np.float32)),
        torch.from_numpy(lengths),
    )


def _timed(fn, n, cpu=None):
    """Wall times of ``n`` calls; process CPU times (all threads) appended to ``cpu``."""
    times = []
    for _ in range(n):
        t, c = time.perf_counter(), time.process_time()
        fn()
        times.append(time.perf_counter() - t)
        if cpu is not None:
            cpu.append(time.process_time() - c)
    return times


def worker(
    name: str, batch: int, points: int, k: int, lam: int, steps: int, warmup: int, preset: str = ""
) -> dict:
    torch.manual_seed(0)
    model_cfg = ModelConfig(num_segments=k, lambda_points=lam)
    if preset:  # that preset's model, points and batch size (the naive model stays paper-sized)
        from paintnet.train.config import build_config

        train_cfg = build_config(preset)
        model_cfg = train_cfg.model
        batch, points = train_cfg.batch_size, train_cfg.data.pc_points
        k, lam = model_cfg.num_segments, model_cfg.lambda_points
    torch.set_num_threads(int(os.environ.get("BENCH_THREADS", torch.get_num_threads())))
    pts, gt, lengths = _data(batch, points, k, lam)
    result: dict = {"config": name, "batch": batch, "points": points, "k": k, "lam": lam}
    result["preset"] = preset or None
    result["keep_freed_memory"] = name != "naive" and keep_freed_memory()
    bf16 = name.startswith("bf16")
    if name == "naive":
        model = RefPlanner(k, lam)
        opt = torch.optim.Adam(model.parameters(), lr=1e-3, foreach=False)

        def forward_loss():
            return ref_loss(model(pts), gt, lengths)

        def one_part():
            return model(pts[:1])
    else:
        cfg = model_cfg
        model = build_model(cfg, seed=0)
        opt = torch.optim.Adam(model.parameters(), lr=1e-3, fused=True)
        t = time.perf_counter()
        groups = compute_groups(pts.numpy(), cfg)  # also JIT-warms numba
        groups = compute_groups(pts.numpy(), cfg).to_torch()
        result["groups_s"] = time.perf_counter() - t
        if name.endswith("compile"):
            compile_model(model)
        online = name.endswith("online")

        def forward_loss():
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                out = model(pts, groups=None if online else groups)
            return paintnet_loss(out, gt, lengths)[0]

        def one_part():
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                return model(pts[:1])

    def step():
        loss = forward_loss()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    model.train()
    t = time.perf_counter()
    for _ in range(warmup):
        step()
    result["warmup_s"] = time.perf_counter() - t
    cpu: list[float] = []
    st = _timed(step, steps, cpu)
    result["step_best_s"], result["step_median_s"] = min(st), float(np.median(st))
    result["step_cpu_best_s"] = min(cpu)
    result["threads"] = torch.get_num_threads()
    with torch.no_grad():
        ft = _timed(lambda: model(pts), 1) if steps else [float("nan")]
    result["train_fwd_nograd_s"] = ft[0]
    model.eval()
    with torch.no_grad():
        one_part()
        cpu = []
        pt = _timed(one_part, 10, cpu)
    result["part_fwd_best_s"], result["part_fwd_median_s"] = min(pt), float(np.median(pt))
    result["part_fwd_cpu_best_s"] = min(cpu)
    result["peak_rss_gb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    return result


def bf16_agreement(batch: int = 4, points: int = 5120, k: int = 666, lam: int = 4) -> dict:
    """How far bf16 autocast moves the outputs, the loss and the gradient from fp32."""
    torch.manual_seed(0)
    pts, gt, lengths = _data(batch, points, k, lam, seed=1)
    # distinct parts (random box proportions): with identical clouds the head's BatchNorm would
    # divide by a near-zero batch std and amplify any rounding difference
    pts = pts * (0.3 + 0.7 * torch.rand(batch, 1, 3, generator=torch.Generator().manual_seed(2)))
    cfg = ModelConfig(num_segments=k, lambda_points=lam, dropout=0.0)
    model = build_model(cfg, seed=0).train()
    groups = compute_groups(pts.numpy(), cfg).to_torch()
    res = {}
    for bf16 in (False, True):
        model.zero_grad(set_to_none=True)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            with torch.no_grad():
                feat = model.encoder(pts, groups).float()
            out = model(pts, groups=groups)
        loss = paintnet_loss(out, gt, lengths)[0]
        loss.backward()
        grad = torch.cat([p.grad.flatten() for p in model.parameters()])
        res[bf16] = (out.detach(), loss.item(), grad, feat)
    (o32, l32, g32, f32), (o16, l16, g16, f16) = res[False], res[True]
    return {
        "batch": batch,
        "encoder_rel_diff": float((f16 - f32).norm() / f32.norm()),
        "output_rel_diff": float((o16 - o32).norm() / o32.norm()),
        "loss_fp32": l32,
        "loss_bf16": l16,
        "grad_cosine": float(F.cosine_similarity(g16, g32, dim=0)),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", default=",".join(ALL_CONFIGS))
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--points", type=int, default=5120)
    ap.add_argument("--k", type=int, default=666)
    ap.add_argument("--lam", type=int, default=4)
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument(
        "--preset",
        default="",
        help="a train preset's model, points and batch size instead of the paper configuration",
    )
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--json", default=None, help="also write all results to this JSON file")
    ap.add_argument(
        "--agreement", action="store_true", help="only compare bf16 with fp32 (B=4) and exit"
    )
    args = ap.parse_args()
    if args.agreement:
        print(json.dumps(bf16_agreement(8, points=args.points, k=args.k, lam=args.lam)))
        return 0
    if args.worker:
        res = worker(
            args.worker,
            args.batch,
            args.points,
            args.k,
            args.lam,
            args.steps,
            args.warmup,
            args.preset,
        )
        print("RESULT " + json.dumps(res))
        return 0
    results = []
    for name in args.configs.split(","):
        if name not in ALL_CONFIGS:
            raise SystemExit(f"unknown config {name!r}; choose from {ALL_CONFIGS}")
        cmd = [sys.executable, __file__, "--worker", name]
        for opt in ("batch", "points", "k", "lam", "steps", "warmup", "preset"):
            cmd += [f"--{opt}", str(getattr(args, opt))]
        load = os.getloadavg()[0]
        env = dict(os.environ)
        if name.endswith("sysmalloc"):
            env[ALLOCATOR_ENV] = "system"
        if name.endswith("nnbn"):
            env[BATCHNORM_ENV] = "nn"
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
        if proc.returncode or not lines:
            print(f"{name}: failed\n{proc.stderr[-2000:]}", file=sys.stderr)
            continue
        res = json.loads(lines[-1][7:])
        res["load_before"] = load
        results.append(res)
        print(json.dumps(res), flush=True)
    naive = next((r for r in results if r["config"] == "naive"), None)
    print(
        "\n| config | threads | step best (s) | step median (s) | step CPU (s) | speed-up vs naive "
        "(wall / CPU) | first steps (s) | groups once (s) | one-part fwd best/median (ms) "
        "| one-part CPU (ms) | peak RSS (GB) | load |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in results:
        sp = "–"
        if naive:
            sp = (
                f"{naive['step_best_s'] / r['step_best_s']:.1f}× / "
                f"{naive['step_cpu_best_s'] / r['step_cpu_best_s']:.1f}×"
            )
        gs = f"{r['groups_s']:.2f}" if "groups_s" in r else "–"
        print(
            f"| {r['config']} | {r['threads']} | {r['step_best_s']:.2f} | {r['step_median_s']:.2f} "
            f"| {r['step_cpu_best_s']:.2f} | {sp} | {r['warmup_s']:.1f} | {gs} "
            f"| {1e3 * r['part_fwd_best_s']:.0f} / {1e3 * r['part_fwd_median_s']:.0f} "
            f"| {1e3 * r['part_fwd_cpu_best_s']:.0f} | {r['peak_rss_gb']:.2f} "
            f"| {r['load_before']:.1f} |"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
