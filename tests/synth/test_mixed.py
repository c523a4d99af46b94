"""The ``mixed`` category: CAD-like parts, their experts, determinism, parallel generation."""

from __future__ import annotations

import numpy as np
import pytest

from paintnet.synth import generate_dataset, generate_sample
from paintnet.synth.generate import build_part
from paintnet.synth.mixed import FAMILIES

from .checks import pose_checks
from .test_generate import tree_bytes


def parts_by_family(seed: int, per_family: int, candidates: int = 80) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {f: [] for f in FAMILIES}
    for i in range(candidates):
        fam = build_part("mixed", seed, i)[0].params["family"]
        if len(out[fam]) < per_family:
            out[fam].append(i)
    return out


def test_every_family_is_drawn_watertight_in_mm_from_100_mm_to_3_m():
    extents = []
    fams = set()
    for i in range(60):
        part, _ = build_part("mixed", 7, i)
        mesh = part.mesh
        assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0, part.name
        assert len(mesh.faces) <= 20000
        assert 1 <= len(part.strokes) <= 30
        extents.append(np.ptp(mesh.vertices, axis=0).max())
        fams.add(part.params["family"])
    assert fams == set(FAMILIES)
    assert min(extents) < 300.0 and max(extents) > 2000.0  # mm, small brackets to 3 m parts
    assert min(extents) >= 100.0 and max(extents) <= 3001.0


def test_expert_poses_face_the_surface_from_outside():
    for fam, idx in parts_by_family(3, 1).items():
        for i in idx:
            mesh, program, name = generate_sample("mixed", 3, i)
            sub = program.poses[:: max(1, program.num_poses // 250)]
            c = pose_checks(mesh, sub)
            on = c["dist"] < 0.01
            # only a holed plate's rasters leave the part (crossing its holes on the face plane)
            assert on.all() or (fam == "plate" and on.mean() > 0.8), (name, on.mean())
            assert not c["inside"].any(), name  # nozzle never inside the part
            assert (c["worst"][on] <= 1e-6).all(), name
            assert (c["mean"][on] < 0).all(), name  # the spray meets the surface from outside
            assert (c["hit"][on] > 119.5).all(), name  # nothing between nozzle and deposit point
            step = np.linalg.norm(np.diff(program.poses[:, :3], axis=0), axis=1) / 0.004
            same = program.stroke_index[1:] == program.stroke_index[:-1]
            assert np.percentile(step[same], 90) <= 500.0 + 1e-6, name


def test_sample_is_a_function_of_seed_and_index_and_workers_write_the_same_bytes(tmp_path):
    a, b = generate_sample("mixed", 11, 4), generate_sample("mixed", 11, 4)
    assert a[2] == b[2] and np.array_equal(a[1].poses, b[1].poses)
    one, two = tmp_path / "one", tmp_path / "two"
    s1 = generate_dataset(one, "mixed", 4, seed=2, dt_s=0.016)
    s2 = generate_dataset(two, "mixed", 4, seed=2, dt_s=0.016, workers=2)
    assert tree_bytes(one) == tree_bytes(two)
    assert s1.to_dict() == s2.to_dict()


@pytest.mark.parametrize("family", ["plate", "profile", "tray", "cylinder", "tube"])
def test_expert_covers_98_percent_of_the_paintable_surface(family):
    pytest.importorskip("embreex")
    from paintnet.synth.coverage import expert_coverage

    cands = [i for i in range(40) if build_part("mixed", 21, i)[0].params["family"] == family]
    areas = [build_part("mixed", 21, i)[0].mesh.area for i in cands]
    i = cands[int(np.argmin(areas))]  # the smallest: short simulation, the hardest edges
    mesh, program, name = generate_sample("mixed", 21, i)
    cov = expert_coverage(mesh, program)
    assert cov["coverage_percent"] >= 98.0, (name, cov)
