"""Part-scaled timing: the train split's spray time against part area (a power law fitted in
log space), and the per-pose time it gives."""

from __future__ import annotations

import json

import numpy as np
import pytest

from paintnet.data.dataset import PaintNetDataset, PreprocessConfig, spray_rate_of_items
from paintnet.data.spray_time import fit_spray_rate
from paintnet.program import Program, Timing
from paintnet.train.config import TrainConfig, build_config
from tests.helpers.spray_fit import slow_fit


def test_the_rate_of_preprocessed_items_is_the_slow_sum(box_root, tmp_path):
    cfg = PreprocessConfig(pc_points=64, n_dense=256, traj_points=50)
    ds = PaintNetDataset(box_root, "boxes", "train", cfg, 1000.0, cache_dir=tmp_path)
    items = [ds[i] for i in range(len(ds))]
    fit = spray_rate_of_items(box_root, items)
    assert fit is not None and fit.parts == len(items) == 8
    r, p = slow_fit(box_root)
    assert fit.spray_s_per_mm2 == pytest.approx(r, rel=1e-9)
    assert fit.area_exponent == pytest.approx(p, rel=1e-9)
    # items cached before they carried their area: it is read from the mesh, same rate
    old = [{k: v for k, v in it.items() if k != "area_mm2"} for it in items]
    assert spray_rate_of_items(box_root, old).spray_s_per_mm2 == pytest.approx(
        fit.spray_s_per_mm2, rel=1e-12
    )


def test_fit_quality_and_what_is_skipped():
    areas = np.array([0.3, 1.0, 2.5, 7.0]) * 1e6
    exact = fit_spray_rate(5.0 * (areas / 1e6) ** 0.8, areas)  # T = 5 s × (A / m²)^0.8
    assert exact.spray_s_per_mm2 == pytest.approx(5e-6) and exact.area_exponent == pytest.approx(
        0.8
    )
    assert exact.r2 == pytest.approx(1.0)
    assert (exact.ratio_p5, exact.ratio_p50, exact.ratio_p95) == pytest.approx((1.0, 1.0, 1.0))
    # a NaN time and a zero area are not parts; one area left: proportional, Σ T / Σ A
    fit = fit_spray_rate([1.0, 3.0, np.nan, 5.0], [1.0, 1.0, 1.0, 0.0])
    assert fit.parts == 2 and fit.spray_s_per_mm2 == 2.0 and fit.area_exponent == 1.0
    assert (fit.ratio_p5, fit.ratio_p50) == pytest.approx((0.5 + 0.05, 1.0))
    with pytest.raises(ValueError):
        fit_spray_rate([np.nan], [1.0])


def _cfg(**kw) -> TrainConfig:
    return build_config("tiny", categories="boxes", seconds_per_pose=0.01, **kw)


def _segments_program(cfg: TrainConfig) -> Program:
    k, lam = cfg.model.output_shape
    rng = np.random.default_rng(0)
    return Program.from_strokes([rng.normal(size=(lam, 6)) * 100 for _ in range(k)])


@pytest.mark.parametrize("exponent", [None, 1.0, 0.8])
def test_a_doubled_area_gets_the_fitted_spray_time(exponent):
    cfg = _cfg(spray_s_per_mm2=2e-5, spray_area_exponent=exponent)
    prog = _segments_program(cfg)
    one, two = cfg.part_timing(1.5e6), cfg.part_timing(3.0e6)
    assert one.rule == two.rule == "part-area"
    p = 1.0 if exponent is None else exponent
    want = 2e-5 * 1e6 * 1.5**p  # r · A₀ · (A / A₀)^p, exactly what the program sprays
    assert one.timing.spray_time_s(prog) == pytest.approx(want)
    assert one.to_dict()["spray_time_s"] == pytest.approx(want)
    # twice the area: twice the spray time when proportional (p = 1), 2^p in general
    assert two.timing.spray_time_s(prog) == pytest.approx(2**p * one.timing.spray_time_s(prog))
    assert one.intervals == cfg.output_intervals == sum(len(s) - 1 for s in prog.strokes())


def test_old_runs_and_point_clouds_keep_the_fixed_rule():
    d = _cfg().to_dict()
    del d["spray_s_per_mm2"], d["spray_area_exponent"]  # a config.json from before them
    old = TrainConfig.from_dict(d).part_timing(2e6)
    assert old.rule == "train-mean" and old.timing == Timing.per_pose(0.01)
    assert "no spray_s_per_mm2" in old.fallback
    cloud = _cfg(spray_s_per_mm2=2e-5).part_timing(None)
    assert cloud.rule == "train-mean" and cloud.timing == Timing.per_pose(0.01)
    assert "unknown" in cloud.fallback
    d.pop("seconds_per_pose")
    oldest = TrainConfig.from_dict(d).part_timing(2e6)
    assert oldest.rule == "constant-speed" and oldest.timing.rule == "constant-speed"


def test_the_basis_is_plain_json_and_the_config_round_trips():
    cfg = _cfg(spray_s_per_mm2=2e-5, spray_area_exponent=0.9)
    assert TrainConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    basis = cfg.part_timing(1e6).to_dict()
    assert json.loads(json.dumps(basis)) == basis
    assert basis["rule"] == "part-area" and basis["part_area_mm2"] == 1e6
    with pytest.raises(Exception, match="spray_s_per_mm2"):
        _cfg(spray_s_per_mm2=-1.0)
