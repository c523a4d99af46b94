"""Generic pose tables: CSV and JSON, one row per pose, plus per-stroke length and timing.

Columns ``stroke_id, x, y, z, dx, dy, dz, qw, qx, qy, qz, t_s``: the deposit point (mm, part
frame), the unit spray direction, the unit quaternion (scalar first, ``w ≥ 0``) of the tool frame
whose x axis is the spray direction, its roll parallel-transported along each stroke (the first
pose of a stroke: minimal rotation from ``e_x``; see
:func:`paintnet.geometry.frames.transported_frames`), and ``t_s``, the time (s) from program start
at which the gun reaches the pose under the program's :class:`~paintnet.program.Timing`
(``timing=``; default constant ``gun_speed_mm_s``), air moves between strokes included (straight,
nozzle to nozzle, at the timing's ``air_speed_mm_s``). Rows are in execution order, so ``t_s``
increases within and across strokes.

Per-stroke ``num_poses, length_mm, start_s, duration_s`` go, for CSV, to a second file
``<stem>_strokes.csv`` next to the pose file (a plain table stays a plain table: no comment
lines for CSV readers to trip over); for JSON, to a ``strokes`` list in the same document, whose
header also holds the timing (``Timing.to_dict()``), spray and cycle time.
Positions are written with 4 decimals (0.1 µm), unit vectors and quaternions with 8, times with 6.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.conventions import GUN_SPEED_MM_S, STANDOFF_MM
from paintnet.export.robot import fmt, program_tool_rotation, quaternions_wxyz
from paintnet.export.timing import export_timing, stroke_times
from paintnet.io.atomic import atomic_write_text
from paintnet.program import Program, Timing

POSE_COLUMNS = ("stroke_id", "x", "y", "z", "dx", "dy", "dz", "qw", "qx", "qy", "qz", "t_s")
STROKE_COLUMNS = ("stroke_id", "num_poses", "length_mm", "start_s", "duration_s")
_POS_DEC, _UNIT_DEC, _TIME_DEC = 4, 8, 6


def _pose_rows(program: Program, timing: Timing, standoff_mm: float) -> list[list[str]]:
    if program.num_poses == 0:
        raise ValueError("cannot export an empty program")
    q = quaternions_wxyz(program_tool_rotation(program, "x"))
    ids = program.stroke_ids[program.stroke_index]
    times = timing.pose_times_s(program, standoff_mm)
    rows = []
    for sid, p, qq, t in zip(ids, program.poses, q, times):
        rows.append(
            [str(int(sid))]
            + [fmt(v, _POS_DEC) for v in p[:3]]
            + [fmt(v, _UNIT_DEC) for v in p[3:6]]
            + [fmt(v, _UNIT_DEC) for v in qq]
            + [fmt(t, _TIME_DEC)]
        )
    return rows


def strokes_csv_path(path: str | Path) -> Path:
    """Where :func:`write_csv` puts the per-stroke table for pose file ``path``."""
    p = Path(path)
    return p.with_name(f"{p.stem}_strokes.csv")


def format_csv(
    program: Program,
    gun_speed_mm_s: float = GUN_SPEED_MM_S,
    timing: Timing | None = None,
    travel_speed_mm_s: float | None = None,
    standoff_mm: float = STANDOFF_MM,
) -> tuple[str, str]:
    """Texts of the pose CSV and the per-stroke CSV."""
    t = export_timing(timing, gun_speed_mm_s, travel_speed_mm_s)
    poses = [",".join(POSE_COLUMNS)] + [",".join(r) for r in _pose_rows(program, t, standoff_mm)]
    strokes = [",".join(STROKE_COLUMNS)]
    for s in stroke_times(program, t, standoff_mm):
        strokes.append(
            f"{s['stroke_id']},{s['num_poses']},{fmt(s['length_mm'], _POS_DEC)},"
            f"{fmt(s['start_s'], _TIME_DEC)},{fmt(s['duration_s'], _TIME_DEC)}"
        )
    return "\n".join(poses) + "\n", "\n".join(strokes) + "\n"


def write_csv(
    program: Program,
    path: str | Path,
    gun_speed_mm_s: float = GUN_SPEED_MM_S,
    **timing_options: Any,
) -> list[Path]:
    """Write ``path`` (poses) and ``<stem>_strokes.csv`` (per-stroke length and timing);
    ``timing_options``: ``timing``, ``travel_speed_mm_s``, ``standoff_mm``."""
    poses, strokes = format_csv(program, gun_speed_mm_s, **timing_options)
    atomic_write_text(path, poses)
    atomic_write_text(strokes_csv_path(path), strokes)
    return [Path(path), strokes_csv_path(path)]


def format_json(
    program: Program,
    gun_speed_mm_s: float = GUN_SPEED_MM_S,
    timing: Timing | None = None,
    travel_speed_mm_s: float | None = None,
    standoff_mm: float = STANDOFF_MM,
) -> str:
    """One JSON document: metadata, a ``strokes`` list and a ``poses`` list (one line each)."""
    t = export_timing(timing, gun_speed_mm_s, travel_speed_mm_s)
    head = {
        "format": "paintnet-poses",
        "version": 2,
        "units": {"position": "mm", "length": "mm", "duration": "s", "speed": "mm/s", "time": "s"},
        "frame": "part mesh frame; x, y, z = deposit point; tool x axis = spray direction",
        "timing": t.to_dict(),
        "gun_speed_mm_s": t.gun_speed_mm_s,
        "spray_time_s": round(t.spray_time_s(program), _TIME_DEC) + 0.0,
        "cycle_time_s": round(t.cycle_time_s(program, standoff_mm), _TIME_DEC) + 0.0,
        "num_strokes": program.num_strokes,
        "num_poses": program.num_poses,
    }
    strokes = []
    for s in stroke_times(program, t, standoff_mm):
        s = dict(s)
        s["length_mm"] = round(s["length_mm"], _POS_DEC) + 0.0
        s["start_s"] = round(s["start_s"], _TIME_DEC) + 0.0
        s["duration_s"] = round(s["duration_s"], _TIME_DEC) + 0.0
        strokes.append(json.dumps(s))
    poses = []
    for r in _pose_rows(program, t, standoff_mm):
        obj: dict[str, float] = {"stroke_id": int(r[0])}
        obj.update({k: float(v) for k, v in zip(POSE_COLUMNS[1:], r[1:])})
        poses.append(json.dumps(obj))
    lines = ["{"] + [f"  {json.dumps(k)}: {json.dumps(v)}," for k, v in head.items()]
    lines += ['  "strokes": [', ",\n".join(f"    {s}" for s in strokes), "  ],"]
    lines += ['  "poses": [', ",\n".join(f"    {p}" for p in poses), "  ]", "}"]
    return "\n".join(lines) + "\n"


def write_json(
    program: Program,
    path: str | Path,
    gun_speed_mm_s: float = GUN_SPEED_MM_S,
    **timing_options: Any,
) -> list[Path]:
    """Write the JSON pose table (see :func:`format_json`; ``timing_options`` as for CSV)."""
    atomic_write_text(path, format_json(program, gun_speed_mm_s, **timing_options))
    return [Path(path)]


def read_json_poses(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Back from JSON: poses ``(N, 6)`` and stroke ids ``(N,)`` (for round-trip checks)."""
    doc = json.loads(Path(path).read_text(encoding="utf-8"))
    rows = doc["poses"]
    poses = np.array([[r[k] for k in POSE_COLUMNS[1:7]] for r in rows], dtype=float)
    return poses, np.array([r["stroke_id"] for r in rows], dtype=np.int64)
