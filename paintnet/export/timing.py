"""The timing side of the exporters: when each pose is reached and how fast each move goes.

Every writer takes the program's :class:`~paintnet.program.Timing` (``timing=``; without it,
constant ``gun_speed_mm_s`` with air moves at ``travel_speed_mm_s``, as before timing existed).
Tables get each pose's time from program start (``t_s``, air moves included); robot programs get
one speed per painting move. Robots command the *nozzle* (TCP), so a move's TCP speed is the
nozzle's distance over the move's duration — the deposit point then arrives when the timing
says, also where the gun swings about an edge. A move whose nozzle does not travel but that the
timing gives time (the gun held, or turning about its nozzle) is a timed move in RAPID
(``\\T``) and a ``WAIT SEC`` in KRL.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from paintnet.conventions import AIR_SPEED_MM_S, GUN_SPEED_MM_S
from paintnet.program import Program, Timing

STILL_MM = 1e-3
"""Nozzle travel below which a move is treated as standing still (timed instead of sped)."""


def export_timing(
    timing: Timing | None = None,
    gun_speed_mm_s: float | None = None,
    travel_speed_mm_s: float | None = None,
) -> Timing:
    """The timing a writer uses: ``timing`` (its air speed replaced by ``travel_speed_mm_s``
    when that is given), else constant ``gun_speed_mm_s``."""
    if gun_speed_mm_s is not None and not gun_speed_mm_s > 0:
        raise ValueError(f"gun_speed_mm_s must be positive, got {gun_speed_mm_s}")
    if timing is None:
        return Timing.constant_speed(
            GUN_SPEED_MM_S if gun_speed_mm_s is None else gun_speed_mm_s,
            AIR_SPEED_MM_S if travel_speed_mm_s is None else travel_speed_mm_s,
        )
    if travel_speed_mm_s is not None:
        return replace(timing, air_speed_mm_s=float(travel_speed_mm_s))
    return timing


def stroke_times(
    program: Program, timing: Timing, standoff_mm: float
) -> list[dict[str, float | int]]:
    """Per stroke: id, pose count, deposit-path length (mm), start time and duration (s)."""
    lengths = program.stroke_path_lengths_mm()
    t = timing.pose_times_s(program, standoff_mm)
    starts = program.stroke_starts
    ends = starts + program.stroke_lengths - 1
    return [
        {
            "stroke_id": int(i),
            "num_poses": int(n),
            "length_mm": float(length),
            "start_s": float(t[a]),
            "duration_s": float(t[b] - t[a]),
        }
        for i, n, length, a, b in zip(
            program.stroke_ids, program.stroke_lengths, lengths, starts, ends, strict=True
        )
    ]


def move_speeds(
    program: Program, timing: Timing, standoff_mm: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For the move *into* each pose (``(N,)``; entry 0 of each stroke is unused): duration (s),
    nozzle (TCP) speed (mm/s; 0 where the nozzle stands still) and turning rate (deg/s).

    Entry 0 of the program and of each stroke follows an air move and is not a painting move.
    """
    p = program.poses
    nozzle = p[:, :3] - standoff_mm * p[:, 3:]
    dur = np.concatenate([[0.0], timing.interval_durations_s(program)])
    dist = np.concatenate([[0.0], np.linalg.norm(np.diff(nozzle, axis=0), axis=1)])
    d = p[:, 3:] / np.linalg.norm(p[:, 3:], axis=1, keepdims=True)
    cos = np.clip(np.einsum("ij,ij->i", d[1:], d[:-1]), -1.0, 1.0)
    angle = np.concatenate([[0.0], np.degrees(np.arccos(cos))])
    safe = np.where(dur > 0, dur, 1.0)
    speed = np.where((dist > STILL_MM) & (dur > 0), dist / safe, 0.0)
    # the timing gives no time to a nozzle move whose deposit point stands still (the gun
    # swinging about an edge at constant speed): it runs at the gun (else air) speed
    untimed = (dist > STILL_MM) & (dur <= 0)
    speed[untimed] = timing.gun_speed_mm_s or timing.air_speed_mm_s
    turn = np.where(dur > 0, angle / safe, 0.0)
    return dur, speed, turn


@dataclass(frozen=True)
class RobotMotion:
    """What a robot-program writer needs of a program: its timing, per-stroke times, the speed
    of each move and the approach/retract poses."""

    timing: Timing
    strokes: list[dict[str, float | int]]
    """:func:`stroke_times` of the program."""
    durations_s: np.ndarray
    tcp_speeds_mm_s: np.ndarray
    turn_deg_s: np.ndarray
    path_mm: float
    """Length of the whole deposit path."""
    approach: np.ndarray
    retract: np.ndarray


def robot_motion(
    program: Program,
    timing: Timing | None,
    gun_speed_mm_s: float | None,
    travel_speed_mm_s: float | None,
    standoff_mm: float,
    clearance_mm: float,
) -> RobotMotion:
    """The :class:`RobotMotion` of a non-empty ``program`` (RAPID and KRL share it)."""
    from paintnet.postprocess.modifiers import approach_retract_poses

    if program.num_poses == 0:
        raise ValueError("cannot export an empty program")
    t = export_timing(timing, gun_speed_mm_s, travel_speed_mm_s)
    stats = stroke_times(program, t, standoff_mm)
    dur, tcp, turn = move_speeds(program, t, standoff_mm)
    approach, retract = approach_retract_poses(program, clearance_mm)
    total = float(sum(s["length_mm"] for s in stats))
    return RobotMotion(t, stats, dur, tcp, turn, total, approach, retract)
