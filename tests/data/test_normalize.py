import json

import numpy as np
import pytest

from paintnet.geometry.normalize import (
    Normalization,
    make_normalization,
    max_vertex_distance_mm,
)


@pytest.mark.parametrize("mode", ["per-dataset", "per-mesh", "none"])
def test_normalisation_inverts_exactly(mode, rng):
    verts = rng.uniform(-500, 800, size=(100, 3))
    norm = make_normalization(verts, mode, dataset_scale_mm=912.5)
    poses = np.concatenate([rng.uniform(-900, 900, (50, 3)), rng.normal(size=(50, 3))], axis=1)
    poses[:, 3:] /= np.linalg.norm(poses[:, 3:], axis=1, keepdims=True)
    back = norm.poses_from_model(norm.poses_to_model(poses))
    np.testing.assert_allclose(back, poses, atol=1e-9)
    np.testing.assert_allclose(
        norm.points_from_model(norm.points_to_model(verts)), verts, atol=1e-9
    )
    model = norm.poses_to_model(poses)
    np.testing.assert_allclose(np.linalg.norm(model[:, 3:], axis=1), norm.weight_orient)
    # JSON round trip of the transform itself.
    again = Normalization.from_dict(json.loads(json.dumps(norm.to_dict())))
    assert again == norm


def test_modes_use_the_right_scale(rng):
    verts = rng.uniform(-500, 800, size=(100, 3))
    assert make_normalization(verts, "per-mesh").scale_mm == pytest.approx(
        max_vertex_distance_mm(verts)
    )
    assert make_normalization(verts, "per-dataset", 900.0).scale_mm == 900.0
    assert make_normalization(verts, "none").scale_mm == 1.0
    np.testing.assert_allclose(make_normalization(verts, "none").center, verts.mean(axis=0))
    with pytest.raises(ValueError):
        make_normalization(verts, "per-dataset")
    with pytest.raises(ValueError):
        Normalization((0, 0, 0), -1.0)
