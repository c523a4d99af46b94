"""What this installation has: versions of the libraries paintnet uses and compute devices."""

from __future__ import annotations

import importlib
import os
import platform
from typing import Any

from paintnet import __version__

_LIBS = ("numpy", "scipy", "torch", "trimesh", "embreex", "numba", "matplotlib", "tensorboard")


def _version(mod: str) -> str:
    try:
        m = importlib.import_module(mod)
    except Exception:
        return "not installed"
    return str(getattr(m, "__version__", "installed"))


def collect_info() -> dict[str, Any]:
    info: dict[str, Any] = {
        "paintnet": __version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpus": os.cpu_count(),
        "PAINTNET_ROOT": os.environ.get("PAINTNET_ROOT", "(unset)"),
    }
    for lib in _LIBS:
        info[lib] = _version(lib)
    try:
        import torch

        info["cuda"] = torch.cuda.is_available()
        info["cuda_devices"] = [
            torch.cuda.get_device_name(i) for i in range(torch.cuda.device_count())
        ]
        info["cpu_bf16"] = bool(getattr(torch.backends, "mkldnn", None)) and _cpu_has_amx()
        info["torch_threads"] = torch.get_num_threads()
    except Exception:
        pass
    try:
        import trimesh

        info["ray_backend"] = "embree" if trimesh.ray.has_embree else "pure-python (slow)"
    except Exception:
        pass
    return info


def _cpu_has_amx() -> bool:
    try:
        with open("/proc/cpuinfo") as f:
            flags = f.read()
    except OSError:
        return False
    return "amx_bf16" in flags or "avx512_bf16" in flags
