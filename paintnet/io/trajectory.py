"""PaintNet ``trajectory.txt``: read and write, exactly as the real dataset stores it.

Format ([PaintNet-code] in docs/REFERENCES.md): ``;``-separated, one header line
``X;Y;Z;A;B;C;strokeId``, then one row per pose: deposit point in mm, gun Euler angles A, B, C in
degrees (``yzx`` extrinsic, see :mod:`paintnet.geometry.poses`), and an integer stroke id. Poses are
in time order and each stroke's rows are contiguous. Extra numeric columns after ``strokeId`` are
tolerated and ignored.
"""

from __future__ import annotations

import io
import logging
from pathlib import Path

import numpy as np

from paintnet.errors import InputError
from paintnet.geometry.poses import direction_to_euler, euler_to_direction
from paintnet.io.atomic import atomic_write_text
from paintnet.program import Program

log = logging.getLogger(__name__)

HEADER = "X;Y;Z;A;B;C;strokeId"
MIN_COLUMNS = 7


def _scan_for_error(lines: list[str], path: Path, first: int) -> None:
    """Find and raise the first malformed row (slow path, only after a fast parse failed)."""
    ncol = None
    for k, line in enumerate(lines[first:], start=first + 1):
        if not line.strip():
            continue
        fields = line.strip().split(";")
        if ncol is None:
            ncol = len(fields)
        if len(fields) < MIN_COLUMNS:
            raise InputError(
                f"expected at least {MIN_COLUMNS} ';'-separated columns X;Y;Z;A;B;C;strokeId, "
                f"found {len(fields)}",
                path,
                k,
            )
        if len(fields) != ncol:
            raise InputError(f"row has {len(fields)} columns, earlier rows have {ncol}", path, k)
        for j, f in enumerate(fields):
            try:
                float(f)
            except ValueError:
                raise InputError(
                    f"column {j + 1} is not a number: {f.strip()!r}", path, k
                ) from None
    raise InputError("could not parse the file as ';'-separated numbers", path)


def read_trajectory(path: str | Path) -> Program:
    """Read a PaintNet ``trajectory.txt`` into a :class:`Program` (mm, unit directions).

    Raises :class:`InputError` naming the file and line for a missing file, a truncated or
    malformed row, non-numeric fields, NaN/inf, non-integer or non-contiguous stroke ids, or a
    file with no poses.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("trajectory file not found", path) from None
    except (UnicodeDecodeError, IsADirectoryError) as e:
        raise InputError(f"not a text trajectory file ({type(e).__name__})", path) from None
    lines = text.splitlines()
    first = 0
    if lines:
        head = lines[0].strip().split(";")
        try:
            [float(h) for h in head]
            log.warning("%s has no header line; its first line is read as a pose", path)
        except ValueError:
            first = 1
    body = [ln for ln in lines[first:] if ln.strip()]
    if not body:
        raise InputError("trajectory has no poses", path)
    try:
        data = np.loadtxt(io.StringIO("\n".join(body)), delimiter=";", ndmin=2, dtype=np.float64)
    except ValueError:
        _scan_for_error(lines, path, first)
        raise  # unreachable: the scan raises
    if data.shape[1] < MIN_COLUMNS:
        _scan_for_error(lines, path, first)
    # Line numbers (1-based, in the file) of the non-blank body rows, for error messages.
    line_no = np.array([k + 1 for k, ln in enumerate(lines) if k >= first and ln.strip()])
    bad = ~np.isfinite(data[:, :MIN_COLUMNS]).all(axis=1)
    if bad.any():
        raise InputError("NaN or infinite value", path, int(line_no[np.argmax(bad)]))
    ids_f = data[:, 6]
    frac = ids_f != np.round(ids_f)
    if frac.any():
        k = int(np.argmax(frac))
        raise InputError(f"strokeId {ids_f[k]} is not an integer", path, int(line_no[k]))
    ids = ids_f.astype(np.int64)
    change = np.flatnonzero(np.diff(ids) != 0) + 1
    starts = np.concatenate([[0], change])
    run_ids = ids[starts]
    seen: dict[int, int] = {}
    for s, i in zip(starts, run_ids, strict=True):
        if int(i) in seen:
            raise InputError(
                f"stroke {int(i)} continues after another stroke (its rows must be contiguous)",
                path,
                int(line_no[s]),
            )
        seen[int(i)] = int(s)
    stroke_index = np.repeat(np.arange(len(starts)), np.diff(np.concatenate([starts, [len(ids)]])))
    d = euler_to_direction(*np.deg2rad(data[:, 3:6]).T)
    return Program(np.concatenate([data[:, :3], d], axis=1), stroke_index, run_ids)


POSITION_DECIMALS = 6
"""Decimals written for positions in mm: rounding error ≤ 5e-7 mm."""
ANGLE_DECIMALS = 10
"""Decimals written for angles in degrees: rounding error ≤ 5e-11° (≈ 1e-12 rad)."""


def format_trajectory(program: Program) -> str:
    """The text of ``trajectory.txt`` for ``program``.

    Fixed decimals keep every pose within 1e-6 mm and 1e-9 rad of the program after reading it
    back, and let one ``%``-format per row do the work (several times faster than ``repr``).
    """
    if program.num_poses == 0:
        raise ValueError("cannot write an empty program")
    abc = np.rad2deg(direction_to_euler(program.poses[:, 3:6]))
    abc[abc == 0.0] = 0.0  # no "-0.0000000000" in files
    ids = program.stroke_ids[program.stroke_index]
    p, a = f"%.{POSITION_DECIMALS}f", f"%.{ANGLE_DECIMALS}f"
    row = ";".join([p, p, p, a, a, a, "%d"])
    xyz = program.poses[:, :3] + 0.0  # turn -0.0 into 0.0
    cols = zip(*xyz.T.tolist(), *abc.T.tolist(), ids.tolist(), strict=True)
    return HEADER + "\n" + "\n".join(row % r for r in cols) + "\n"


def write_trajectory(path: str | Path, program: Program) -> None:
    """Write ``program`` as a PaintNet ``trajectory.txt`` (atomically)."""
    atomic_write_text(path, format_trajectory(program))
