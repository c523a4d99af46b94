"""On a CUDA device: the one inference path and a training step agree with the CPU.

Marked ``gpu`` (CI runs ``-m "not gpu"``); on a machine without CUDA they skip.
Run them with ``pytest -m gpu`` where a GPU is present.
"""

from __future__ import annotations

import pytest
import torch

from paintnet.data.dataset import PaintNetDataset
from paintnet.model.build import build_model
from paintnet.model.samples import load_samples
from paintnet.predict import infer_batches
from paintnet.runtime import resolve_device
from paintnet.train.config import build_config
from paintnet.train.loop import train

pytestmark = [
    pytest.mark.gpu,
    pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device"),
]


def _cfg(**kw):
    return build_config("tiny", categories="boxes", precision="fp32", **kw)


def test_auto_device_is_the_gpu():
    assert resolve_device("auto").type == "cuda"


def test_inference_on_the_gpu_matches_the_cpu(box_root):
    cfg = _cfg(dataset_scale_mm=1000.0)
    ds = PaintNetDataset(box_root, ["boxes"], "train", cfg.data, cfg.dataset_scale_mm)
    samples = load_samples(ds, list(range(len(ds))), cfg.model)
    model = build_model(cfg.model, seed=0)
    cpu = list(infer_batches(model, samples, torch.device("cpu"), "fp32", batch_size=3))
    gpu = list(infer_batches(model.cuda(), samples, torch.device("cuda"), "fp32", batch_size=3))
    for a, b in zip(cpu, gpu, strict=True):
        assert a.indices == b.indices
        torch.testing.assert_close(b.output.cpu(), a.output, rtol=1e-4, atol=1e-4)
        assert b.pcd == pytest.approx(a.pcd, rel=1e-3)


def test_training_on_the_gpu_runs_and_says_so(box_root, tmp_path):
    summary = train(_cfg(epochs=1, device="cuda"), box_root, tmp_path / "run")
    assert summary["device"].startswith("cuda") and summary["epochs"] == 1
