import numpy as np
import pytest

from paintnet.errors import InputError
from paintnet.geometry.poses import angle_between
from paintnet.io.trajectory import HEADER, read_trajectory, write_trajectory
from paintnet.program import Program


def _random_file(path, rng, ids=(0, 1, 2), n=(5, 7, 3)):
    rows = [HEADER]
    for i, k in zip(ids, n):
        for _ in range(k):
            xyz = rng.uniform(-900, 900, 3)
            abc = rng.uniform(-180, 180, 3)
            rows.append(";".join(f"{v:.10f}" for v in (*xyz, *abc)) + f";{i}")
    path.write_text("\n".join(rows) + "\n")


def test_read_write_read_round_trip(tmp_path, rng):
    src = tmp_path / "a.txt"
    _random_file(src, rng, ids=(7, 3, 12), n=(5, 9, 4))
    p1 = read_trajectory(src)
    assert p1.stroke_ids.tolist() == [7, 3, 12]  # file order kept, ids kept
    assert p1.stroke_lengths.tolist() == [5, 9, 4]
    write_trajectory(tmp_path / "b.txt", p1)
    p2 = read_trajectory(tmp_path / "b.txt")
    np.testing.assert_allclose(p2.poses[:, :3], p1.poses[:, :3], atol=1e-6, rtol=0)
    assert angle_between(p2.poses[:, 3:], p1.poses[:, 3:]).max() < 1e-9
    assert p2.stroke_ids.tolist() == [7, 3, 12]
    np.testing.assert_array_equal(p2.stroke_index, p1.stroke_index)


def test_written_file_is_paintnet_format(tmp_path):
    prog = Program.from_strokes([np.array([[1.0, 2.0, 3.0, 1.0, 0.0, 0.0]])], stroke_ids=[4])
    write_trajectory(tmp_path / "t.txt", prog)
    lines = (tmp_path / "t.txt").read_text().splitlines()
    assert lines[0] == "X;Y;Z;A;B;C;strokeId"
    assert lines[1].split(";") == [
        "1.000000",
        "2.000000",
        "3.000000",
        "0.0000000000",
        "0.0000000000",
        "0.0000000000",
        "4",
    ]


@pytest.mark.parametrize(
    ("body", "needle", "line"),
    [
        ("1;2;3;0;0;0;0\n1;2;3;0;0\n", "at least 7", 3),
        ("1;2;3;0;0;0;0\n1;x;3;0;0;0;0\n", "not a number", 3),
        ("1;2;3;0;0;0;0\n1;nan;3;0;0;0;0\n", "NaN", 3),
        ("1;2;3;0;0;0;0\n1;inf;3;0;0;0;0\n", "NaN or infinite", 3),
        ("1;2;3;0;0;0;0.5\n", "not an integer", 2),
        ("1;2;3;0;0;0;0\n1;2;3;0;0;0;1\n1;2;3;0;0;0;0\n", "contiguous", 4),
        ("", "no poses", None),
        ("1;2;3;0;0;0;0;5\n1;2;3;0;0;0;0\n", "columns", 3),
    ],
)
def test_bad_trajectories_raise_input_error(tmp_path, body, needle, line):
    f = tmp_path / "trajectory.txt"
    f.write_text(HEADER + "\n" + body)
    with pytest.raises(InputError) as e:
        read_trajectory(f)
    msg = str(e.value)
    assert needle in msg
    assert str(f) in msg and "\n" not in msg
    assert e.value.line == line


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_trajectory(tmp_path / "nope.txt")
    b = tmp_path / "bin.txt"
    b.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(InputError):
        read_trajectory(b)
