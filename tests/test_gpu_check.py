"""benchmarks/gpu_check.py on a CPU: its arguments, and the DDP smoke through torchrun with gloo.

The script is meant for a CUDA machine (nccl); here only its plumbing is checked, at tiny sizes.
"""

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "benchmarks" / "gpu_check.py"


def _module():
    spec = importlib.util.spec_from_file_location("gpu_check", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_arguments_default_to_the_paper_configuration_and_reject_unknown_stages():
    gc = _module()
    args = gc.parse_args([])
    assert (args.batch, args.points, args.k, args.encoder) == (32, 5120, 666, "paper")
    assert (args.device, args.backend, args.train_preset) == ("cuda", "nccl", "paper-cuboids")
    assert args.limit_s <= 600
    with pytest.raises(SystemExit):
        gc.parse_args(["--stages", "step,warp"])


def test_step_and_gloo_ddp_smoke_on_cpu(tmp_path):
    gc = _module()
    out = tmp_path / "check.json"
    tiny = ["--batch", "2", "--points", "256", "--k", "8", "--encoder", "tiny", "--steps", "1"]
    argv = ["--device", "cpu", "--backend", "gloo", "--stages", "step,ddp", "--out", str(out)]
    argv += [*tiny, "--step-configs", "fp32", "--ddp-steps", "2", "--work", str(tmp_path)]
    assert gc.main(argv) == 0
    res = json.loads(out.read_text())
    assert res["step"]["fp32"]["step_best_s"] > 0
    ddp = res["ddp"]
    assert ddp["rc"] == 0, ddp.get("log_tail")
    assert ddp["ok"] and ddp["world_size"] == 1 and ddp["backend"] == "gloo"
    assert len(ddp["losses"]) == 2
