"""Device, numeric precision, autocast, seeding and RNG state: the process-level settings a run
fixes once (as Lightning Fabric's ``utilities/seed.py`` keeps seeding and RNG state together).

``auto`` device is CUDA when available (the local rank's GPU under ``torchrun``), else CPU.
``auto`` precision is bf16 autocast where the hardware computes bf16 natively — CUDA GPUs with
bf16 support and CPUs with AMX or AVX-512 BF16 — and fp32 elsewhere. Autocast only wraps the
model's forward pass; losses and metrics are computed in fp32.

:func:`seed_everything` seeds Python, NumPy's legacy global RNG and torch (all devices);
:func:`rng_state` / :func:`set_rng_state` capture and restore those states as plain values
(tensors, ints, floats, strings) so that a checkpoint holding them loads with
``weights_only=True``; resume restores them for an exact continuation.

:func:`keep_freed_memory` stops glibc from handing large freed blocks back to the kernel: a CPU
training step allocates and frees activations of 10–130 MB each, and by default every one is a
fresh ``mmap`` whose pages fault in on first touch — a third of the step's CPU time on the 2-core
dev box (docs/BENCHMARKS.md, training step).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import logging
import os
import platform
import random
from collections.abc import Iterator
from typing import Any

import numpy as np
import torch

log = logging.getLogger(__name__)

PRECISIONS = ("auto", "fp32", "bf16")
_BF16_CPU_FLAGS = ("amx_bf16", "avx512_bf16")


@functools.lru_cache(maxsize=1)
def cpu_has_bf16() -> bool:
    """True when this CPU has native bf16 arithmetic (AMX-BF16 or AVX512-BF16)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("flags"):
                    flags = set(line.split(":", 1)[1].split())
                    return any(fl in flags for fl in _BF16_CPU_FLAGS)
    except OSError:
        pass
    # No /proc/cpuinfo (macOS, Windows): trust torch's own dispatch level.
    cap = str(torch.backends.cpu.get_cpu_capability()).upper()
    return "AMX" in cap or "BF16" in cap


def resolve_device(name: str = "auto") -> torch.device:
    """``auto`` -> ``cuda:<LOCAL_RANK>`` when CUDA is available, else ``cpu``."""
    if name == "auto":
        if torch.cuda.is_available():
            return torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
        return torch.device("cpu")
    dev = torch.device(name)
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise ValueError("--device cuda was asked for but CUDA is not available")
    if dev.type == "cuda" and dev.index is None:
        dev = torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
    return dev


def resolve_precision(precision: str, device: torch.device) -> str:
    """``auto`` -> ``bf16`` on bf16-capable hardware, else ``fp32``; explicit values pass."""
    if precision not in PRECISIONS:
        raise ValueError(f"unknown precision {precision!r}; expected one of {PRECISIONS}")
    if precision != "auto":
        return precision
    if device.type == "cuda":
        return "bf16" if torch.cuda.is_bf16_supported() else "fp32"
    if device.type == "cpu":
        return "bf16" if cpu_has_bf16() else "fp32"
    return "fp32"


COMPILE_MODES = ("auto", "on", "off")


def resolve_compile(mode: str, device: torch.device, precision: str) -> bool:
    """Whether training compiles the network (``torch.compile``); ``auto`` is off for now.

    Compiling paid only for bf16 on an AMX CPU (5.2–5.9× vs 4.3–4.8× the naive step's CPU
    time); in fp32 on a CPU inductor's BatchNorm is slower than eager; CUDA is unmeasured
    (benchmarks/gpu_check.py). But a compiled tiny model's train-mode outputs were 2.5e-3 away
    from eager's, which is not yet explained, so ``auto`` compiles nowhere until that is settled
    (docs/BENCHMARKS.md, training step); ``on`` forces it. ``device`` and ``precision`` are what
    ``auto`` will look at.
    """
    if mode not in COMPILE_MODES:
        raise ValueError(f"unknown compile mode {mode!r}; expected one of {COMPILE_MODES}")
    del device, precision
    return mode == "on"


@contextlib.contextmanager
def autocast(device: torch.device, precision: str) -> Iterator[None]:
    """bf16 autocast for ``precision == "bf16"``, a no-op for fp32."""
    if precision == "bf16":
        with torch.autocast(device_type=device.type, dtype=torch.bfloat16):
            yield
    else:
        yield


_M_TRIM_THRESHOLD, _M_MMAP_MAX = -1, -4  # glibc's mallopt parameter numbers (malloc.h)
ALLOCATOR_ENV = "PAINTNET_CPU_ALLOCATOR"
"""Set to ``system`` to keep glibc's default malloc behaviour (:func:`keep_freed_memory`)."""


@functools.lru_cache(maxsize=1)
def keep_freed_memory() -> bool:
    """Make glibc malloc serve every block from its heap and never trim it; True if applied.

    Large blocks then come back from the free lists instead of new zero-filled ``mmap`` pages
    (the page faults cost more CPU than the arithmetic of BatchNorm, ReLU or the max-pool on
    the paper model's 130 MB activations), so the process keeps its peak heap until it exits —
    what a training process does anyway. A no-op off glibc, with ``PAINTNET_CPU_ALLOCATOR=system``,
    or where ``mallopt`` refuses; values and results are unchanged either way.
    """
    if os.environ.get(ALLOCATOR_ENV, "").lower() == "system":
        return False
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    try:
        libc = ctypes.CDLL("libc.so.6")
        ok = libc.mallopt(_M_MMAP_MAX, 0) == 1 and libc.mallopt(_M_TRIM_THRESHOLD, 2**31 - 1) == 1
    except (OSError, AttributeError):
        return False
    log.debug("glibc malloc: no mmap for large blocks, no trimming (%s)", ok)
    return bool(ok)


def seed_everything(seed: int) -> None:
    """Seed Python's ``random``, NumPy's legacy global RNG and torch (CPU and every GPU)."""
    random.seed(seed)
    np.random.seed(seed % (2**32))  # noqa: NPY002  (code that still uses the global RNG)
    torch.manual_seed(seed)


def rng_state() -> dict[str, Any]:
    """The RNG states of Python, NumPy (legacy global) and torch, as loadable plain values."""
    np_state = np.random.get_state(legacy=False)  # noqa: NPY002  (the global state is what we save)
    state: dict[str, Any] = {
        "python": random.getstate(),
        "numpy": {
            "bit_generator": str(np_state["bit_generator"]),
            "key": torch.from_numpy(np.asarray(np_state["state"]["key"], dtype=np.int64)),
            "pos": int(np_state["state"]["pos"]),
            "has_gauss": int(np_state["has_gauss"]),
            "gauss": float(np_state["gauss"]),
        },
        "torch": torch.get_rng_state(),
    }
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict[str, Any]) -> None:
    """Restore what :func:`rng_state` captured (CUDA states only where CUDA exists)."""
    py = state["python"]
    random.setstate((py[0], tuple(py[1]), py[2]))
    n = state["numpy"]
    np.random.set_state(  # noqa: NPY002
        {
            "bit_generator": n["bit_generator"],
            "state": {"key": n["key"].numpy().astype(np.uint32), "pos": n["pos"]},
            "has_gauss": n["has_gauss"],
            "gauss": n["gauss"],
        }
    )
    torch.set_rng_state(state["torch"].cpu())
    if "cuda" in state and torch.cuda.is_available():
        cuda = [s.cpu() for s in state["cuda"]][: torch.cuda.device_count()]
        torch.cuda.set_rng_state_all(cuda)
