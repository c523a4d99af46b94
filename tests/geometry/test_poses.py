import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from paintnet.geometry.poses import (
    angle_between,
    direction_to_euler,
    direction_to_quaternion_wxyz,
    direction_to_rotation,
    euler_to_direction,
)


def _closed_form(a, b, c):
    """The closed form of the PaintNet file convention, written out term by term."""
    return np.stack(
        [
            np.cos(c) * np.cos(b),
            np.cos(a) * np.sin(c) * np.cos(b) + np.sin(a) * np.sin(b),
            np.sin(a) * np.sin(c) * np.cos(b) - np.cos(a) * np.sin(b),
        ],
        axis=-1,
    )


def test_euler_to_direction_matches_scipy_and_closed_form(rng):
    abc = rng.uniform(-np.pi, np.pi, size=(5000, 3))
    d = euler_to_direction(*abc.T)
    scipy_d = Rotation.from_euler("yzx", abc[:, [1, 2, 0]]).apply([1.0, 0.0, 0.0])
    np.testing.assert_allclose(d, scipy_d, atol=1e-12)
    np.testing.assert_allclose(d, _closed_form(*abc.T), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)


def test_direction_to_euler_round_trip(rng):
    d = rng.normal(size=(5000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    back = euler_to_direction(*direction_to_euler(d).T)
    assert angle_between(back, d).max() < 1e-9


@pytest.mark.parametrize("d", [[1, 0, 0], [-1, 0, 0], [0, 0, 1], [0, -1, 0]])
def test_direction_to_euler_axis_cases(d):
    d = np.array([d], dtype=float)
    back = euler_to_direction(*direction_to_euler(d).T)
    assert angle_between(back, d).max() < 1e-12


def test_minimal_rotation_and_quaternion(rng):
    d = rng.normal(size=(200, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    rot = direction_to_rotation(d)
    np.testing.assert_allclose(rot.apply([1.0, 0.0, 0.0]), d, atol=1e-12)
    # Minimal: the rotation angle equals the angle between e_x and d.
    np.testing.assert_allclose(rot.magnitude(), np.arccos(np.clip(d[:, 0], -1, 1)), atol=1e-9)
    q = direction_to_quaternion_wxyz(d)
    assert np.all(q[:, 0] >= 0)
    xyzw = np.concatenate([q[:, 1:], q[:, :1]], axis=1)
    np.testing.assert_allclose(Rotation.from_quat(xyzw).apply([1.0, 0.0, 0.0]), d, atol=1e-12)
