"""A painting *program*: the ordered strokes of one part (flat poses plus stroke indices) and
its :class:`Timing`, the value types every stage shares (so they sit below ``io``)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from paintnet.config_keys import reject_unknown_keys
from paintnet.conventions import AIR_SPEED_MM_S, GUN_SPEED_MM_S, POSE_DIM, STANDOFF_MM
from paintnet.errors import InputError


@dataclass(frozen=True, eq=False)
class Program:
    """Strokes of one part.

    ``poses`` is ``(N, 6)`` float64 (deposit point in mm, unit spray direction), strokes stored
    contiguously in execution order; ``stroke_index`` ``(N,)`` gives each pose's 0-based stroke
    index (non-decreasing, contiguous); ``stroke_ids`` ``(S,)`` keeps the ids the strokes had in
    their file, so they can be written back unchanged.
    """

    poses: np.ndarray
    stroke_index: np.ndarray
    stroke_ids: np.ndarray

    def __post_init__(self) -> None:
        p = np.asarray(self.poses, dtype=np.float64).reshape(-1, POSE_DIM)
        si = np.asarray(self.stroke_index, dtype=np.int64).reshape(-1)
        ids = np.asarray(self.stroke_ids, dtype=np.int64).reshape(-1)
        if len(si) != len(p):
            raise ValueError(f"{len(p)} poses but {len(si)} stroke indices")
        if len(p):
            if si[0] != 0 or np.any(np.diff(si) < 0) or np.any(np.diff(si) > 1):
                raise ValueError("stroke_index must be 0-based, contiguous and non-decreasing")
            if si[-1] + 1 != len(ids):
                raise ValueError(f"{si[-1] + 1} strokes but {len(ids)} stroke ids")
        elif len(ids):
            raise ValueError("an empty program has no stroke ids")
        object.__setattr__(self, "poses", p)
        object.__setattr__(self, "stroke_index", si)
        object.__setattr__(self, "stroke_ids", ids)

    @classmethod
    def from_strokes(
        cls, strokes: Sequence[np.ndarray], stroke_ids: Sequence[int] | None = None
    ) -> Program:
        """Build from a list of ``(n_i, 6)`` arrays; empty strokes are skipped."""
        kept = [np.asarray(s, dtype=np.float64).reshape(-1, POSE_DIM) for s in strokes]
        ids_in = list(range(len(kept))) if stroke_ids is None else list(stroke_ids)
        if len(ids_in) != len(kept):
            raise ValueError("one stroke id per stroke is needed")
        pairs = [(s, i) for s, i in zip(kept, ids_in, strict=True) if len(s)]
        if not pairs:
            return cls.empty()
        poses = np.concatenate([s for s, _ in pairs])
        index = np.concatenate([np.full(len(s), k) for k, (s, _) in enumerate(pairs)])
        return cls(poses, index, np.array([i for _, i in pairs]))

    @classmethod
    def empty(cls) -> Program:
        return cls(np.zeros((0, POSE_DIM)), np.zeros(0, np.int64), np.zeros(0, np.int64))

    @property
    def num_poses(self) -> int:
        return len(self.poses)

    @property
    def num_strokes(self) -> int:
        return len(self.stroke_ids)

    @property
    def stroke_lengths(self) -> np.ndarray:
        """Poses per stroke, ``(S,)``."""
        return np.bincount(self.stroke_index, minlength=self.num_strokes)

    @property
    def stroke_starts(self) -> np.ndarray:
        """Index of each stroke's first pose, ``(S,)``."""
        return np.concatenate([[0], np.cumsum(self.stroke_lengths)[:-1]]).astype(np.int64)

    def strokes(self) -> list[np.ndarray]:
        """The strokes as a list of ``(n_i, 6)`` views."""
        bounds = np.cumsum(self.stroke_lengths)[:-1]
        return list(np.split(self.poses, bounds)) if self.num_poses else []

    def stroke_path_lengths_mm(self) -> np.ndarray:
        """Polyline length of each stroke's deposit points, ``(S,)`` mm."""
        out = np.zeros(self.num_strokes)
        for k, s in enumerate(self.strokes()):
            out[k] = np.linalg.norm(np.diff(s[:, :3], axis=0), axis=1).sum()
        return out

    def with_poses(self, poses: np.ndarray) -> Program:
        """Same strokes, new pose values (e.g. after smoothing)."""
        return Program(poses, self.stroke_index, self.stroke_ids)


TIMING_RULES: tuple[str, ...] = ("constant-speed", "per-pose", "per-stroke-speed", "per-pose-speed")
_RULE_VALUE = {
    "constant-speed": "gun_speed_mm_s",
    "per-pose": "seconds_per_pose",
    "per-stroke-speed": "stroke_speeds_mm_s",
    "per-pose-speed": "pose_speeds_mm_s",
}


@dataclass(frozen=True)
class Timing:
    """How a program is meant to be executed: time along every stroke and between strokes.

    PaintNet ``trajectory.txt`` has no time column, so a program's timing travels beside it (in
    the sidecar JSON of predictions and plans, and in the richer export formats).

    Rules:
        ``constant-speed``: the deposit point travels every stroke at ``gun_speed_mm_s``.
        ``per-pose``: consecutive poses of a stroke are ``seconds_per_pose`` apart, so the pose
            spacing carries the speed (PaintNet data is resampled uniformly in time).
        ``per-stroke-speed``: stroke ``k`` is travelled at ``stroke_speeds_mm_s[k]``.
        ``per-pose-speed``: the interval from pose ``i`` to ``i + 1`` is travelled at
            ``pose_speeds_mm_s[i]`` (one value per pose; a stroke's last pose carries the speed
            it arrives at, so every value is a real speed and a subset of poses keeps its
            speeds). Planned programs: a stroke's speed varies along it to level the film.

    Gun-off moves between strokes go straight from nozzle to nozzle at ``air_speed_mm_s``.
    """

    rule: str = "constant-speed"
    gun_speed_mm_s: float | None = GUN_SPEED_MM_S
    seconds_per_pose: float | None = None
    stroke_speeds_mm_s: tuple[float, ...] | None = None
    air_speed_mm_s: float = AIR_SPEED_MM_S
    pose_speeds_mm_s: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.rule not in TIMING_RULES:
            raise ValueError(f"unknown timing rule {self.rule!r}; use one of {TIMING_RULES}")
        needed = _RULE_VALUE[self.rule]
        if getattr(self, needed) is None:
            raise ValueError(f"timing rule {self.rule!r} needs {needed}")
        # only the rule's own value is kept, so a saved timing cannot be read two ways
        for name in _RULE_VALUE.values():
            if name != needed:
                object.__setattr__(self, name, None)
        for name in ("stroke_speeds_mm_s", "pose_speeds_mm_s"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))
        values = [self.air_speed_mm_s]
        values += [v for v in (self.gun_speed_mm_s, self.seconds_per_pose) if v is not None]
        values += list(self.stroke_speeds_mm_s or ()) + list(self.pose_speeds_mm_s or ())
        if not all(math.isfinite(v) and v > 0 for v in values):
            raise ValueError(f"timing values must be positive and finite: {self}")

    @classmethod
    def constant_speed(
        cls, gun_speed_mm_s: float = GUN_SPEED_MM_S, air_speed_mm_s: float = AIR_SPEED_MM_S
    ) -> Timing:
        return cls("constant-speed", gun_speed_mm_s=gun_speed_mm_s, air_speed_mm_s=air_speed_mm_s)

    @classmethod
    def per_pose(cls, seconds_per_pose: float, air_speed_mm_s: float = AIR_SPEED_MM_S) -> Timing:
        return cls(
            "per-pose",
            gun_speed_mm_s=None,
            seconds_per_pose=seconds_per_pose,
            air_speed_mm_s=air_speed_mm_s,
        )

    @classmethod
    def per_stroke_speed(
        cls, stroke_speeds_mm_s: Sequence[float], air_speed_mm_s: float = AIR_SPEED_MM_S
    ) -> Timing:
        return cls(
            "per-stroke-speed",
            gun_speed_mm_s=None,
            stroke_speeds_mm_s=tuple(stroke_speeds_mm_s),
            air_speed_mm_s=air_speed_mm_s,
        )

    @classmethod
    def per_pose_speed(
        cls, pose_speeds_mm_s: Sequence[float], air_speed_mm_s: float = AIR_SPEED_MM_S
    ) -> Timing:
        return cls(
            "per-pose-speed",
            gun_speed_mm_s=None,
            pose_speeds_mm_s=tuple(pose_speeds_mm_s),
            air_speed_mm_s=air_speed_mm_s,
        )

    def per_stroke_view(self, program: Program) -> Timing:
        """A per-stroke-speed timing with each stroke's spray time (its mean speed); the timing
        itself for the other rules. For code that times strokes as wholes (base placement)."""
        if self.rule != "per-pose-speed":
            return self
        dur = self.interval_durations_s(program)
        t = np.bincount(program.stroke_index[:-1], dur, minlength=program.num_strokes)
        length = program.stroke_path_lengths_mm()
        first = np.asarray(self.pose_speeds_mm_s)[program.stroke_starts]
        speeds = np.where((t > 0) & (length > 0), length / np.where(t > 0, t, 1.0), first)
        return Timing.per_stroke_speed(speeds.tolist(), self.air_speed_mm_s)

    def interval_durations_s(self, program: Program) -> np.ndarray:
        """Seconds from pose ``i`` to pose ``i + 1``, ``(N - 1,)``; 0 across stroke boundaries."""
        si = program.stroke_index
        same = si[1:] == si[:-1]
        step = np.linalg.norm(np.diff(program.poses[:, :3], axis=0), axis=1)
        if self.rule == "per-pose":
            dur = np.full(len(step), float(self.seconds_per_pose or 0.0))
        elif self.rule == "constant-speed":
            dur = step / float(self.gun_speed_mm_s or 1.0)
        elif self.rule == "per-pose-speed":
            speeds = np.asarray(self.pose_speeds_mm_s, dtype=np.float64)
            if len(speeds) != program.num_poses:
                raise InputError(
                    f"timing has {len(speeds)} pose speeds for {program.num_poses} poses"
                )
            dur = step / speeds[:-1]
        else:
            speeds = np.asarray(self.stroke_speeds_mm_s, dtype=np.float64)
            if len(speeds) != program.num_strokes:  # e.g. a plan.json beside another program
                raise InputError(
                    f"timing has {len(speeds)} stroke speeds for {program.num_strokes} strokes"
                )
            dur = step / speeds[si[:-1]] if len(step) else step
        return np.where(same, dur, 0.0)

    def spray_time_s(self, program: Program) -> float:
        """Gun-on time of the whole program (single-pose strokes count 0 here)."""
        return float(self.interval_durations_s(program).sum())

    def air_moves_mm(self, program: Program, standoff_mm: float = STANDOFF_MM) -> np.ndarray:
        """Nozzle-to-nozzle distance of each move between consecutive strokes, ``(S - 1,)``."""
        if program.num_strokes < 2:
            return np.zeros(0)
        nozzle = program.poses[:, :3] - standoff_mm * program.poses[:, 3:]
        starts = program.stroke_starts
        ends = starts + program.stroke_lengths - 1
        return np.linalg.norm(nozzle[starts[1:]] - nozzle[ends[:-1]], axis=1)

    def air_time_s(self, program: Program, standoff_mm: float = STANDOFF_MM) -> float:
        return float(self.air_moves_mm(program, standoff_mm).sum() / self.air_speed_mm_s)

    def cycle_time_s(self, program: Program, standoff_mm: float = STANDOFF_MM) -> float:
        """Spray time plus straight air moves between strokes."""
        return self.spray_time_s(program) + self.air_time_s(program, standoff_mm)

    def pose_times_s(self, program: Program, standoff_mm: float = STANDOFF_MM) -> np.ndarray:
        """Seconds from program start at which the gun reaches each pose (air moves included)."""
        if program.num_poses == 0:
            return np.zeros(0)
        steps = self.interval_durations_s(program).copy()
        boundary = np.flatnonzero(program.stroke_index[1:] != program.stroke_index[:-1])
        steps[boundary] = self.air_moves_mm(program, standoff_mm) / self.air_speed_mm_s
        return np.concatenate([[0.0], np.cumsum(steps)])

    def to_dict(self) -> dict[str, object]:
        d = asdict(self)
        if d["pose_speeds_mm_s"] is None:  # files written before the rule keep their keys
            del d["pose_speeds_mm_s"]
        for name in ("stroke_speeds_mm_s", "pose_speeds_mm_s"):
            if d.get(name) is not None:
                d[name] = list(d[name])
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, object]) -> Timing:
        """Inverse of :meth:`to_dict`; anything malformed is an :class:`InputError`."""
        if not isinstance(d, Mapping):
            raise InputError(f"timing must be a JSON object, got {type(d).__name__}")
        reject_unknown_keys(cls, d, "timing")
        try:
            return cls(**d)  # type: ignore[arg-type]
        except (TypeError, ValueError) as e:
            raise InputError(f"bad timing {dict(d)}: {e}") from None

    def describe(self) -> dict[str, object]:
        """The rule and its one value, as reports state them (``timing`` + the value's key)."""
        key = _RULE_VALUE[self.rule]
        value = getattr(self, key)
        return {"timing": self.rule, key: list(value) if isinstance(value, tuple) else value}

    def summary(self, program: Program, standoff_mm: float = STANDOFF_MM) -> dict[str, object]:
        """:meth:`describe` plus the program's spray, air and cycle time (sidecars, reports)."""
        return {
            **self.describe(),
            "air_speed_mm_s": self.air_speed_mm_s,
            "spray_time_s": self.spray_time_s(program),
            "air_time_s": self.air_time_s(program, standoff_mm),
            "cycle_time_s": self.cycle_time_s(program, standoff_mm),
        }

    def label(self) -> str:
        """One line for tables and logs, e.g. ``per-pose (0.0123 s/pose)``."""
        if self.rule == "per-pose":
            return f"per-pose ({self.seconds_per_pose:.4g} s/pose)"
        if self.rule == "constant-speed":
            return f"constant speed ({self.gun_speed_mm_s:.4g} mm/s)"
        if self.rule == "per-pose-speed":
            v = np.asarray(self.pose_speeds_mm_s)
            return f"per-pose speed ({v.min():.4g}-{v.max():.4g} mm/s)"
        return f"per-stroke speed ({len(self.stroke_speeds_mm_s or ())} strokes)"


def read_timing(path: str | Path) -> Timing:
    """The ``"timing"`` key of a sidecar JSON (``prediction.json``, ``plan.json``, ...).

    Every sidecar that travels with a program stores its :class:`Timing` there
    (``Timing.to_dict()``); a file without it is an :class:`InputError`, never a silent default.
    """
    import json

    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise InputError(f"cannot read timing ({e})", path) from None
    if not isinstance(doc, dict) or "timing" not in doc:
        raise InputError('no "timing" key (expected a sidecar written by paintnet)', path)
    try:
        return Timing.from_dict(doc["timing"])
    except InputError as e:
        raise InputError(e.message, path) from None


def choose_timing(
    rule: str | None = None,
    seconds_per_pose: float | None = None,
    gun_speed_mm_s: float | None = None,
    from_file: Timing | None = None,
    default_gun_speed_mm_s: float = GUN_SPEED_MM_S,
) -> Timing:
    """The timing a command runs a program with, from its options (the ``--timing`` flags).

    ``rule`` None takes the rule of ``from_file`` (a sidecar's timing), else constant speed —
    the default for files without time. Values given explicitly win over the file's; a value
    that the rule does not use is an :class:`InputError` rather than silently ignored.
    """
    try:
        return _choose_timing(
            rule, seconds_per_pose, gun_speed_mm_s, from_file, default_gun_speed_mm_s
        )
    except InputError:
        raise
    except ValueError as e:  # a non-positive or non-finite value
        raise InputError(str(e)) from None


def _choose_timing(
    rule: str | None,
    seconds_per_pose: float | None,
    gun_speed_mm_s: float | None,
    from_file: Timing | None,
    default_gun_speed_mm_s: float,
) -> Timing:
    f = from_file
    rule = rule or (f.rule if f is not None else "constant-speed")
    air = f.air_speed_mm_s if f is not None else AIR_SPEED_MM_S
    if rule == "per-pose":
        s = seconds_per_pose
        if s is None and f is not None and f.rule == "per-pose":
            s = f.seconds_per_pose
        if s is None:
            raise InputError(
                "per-pose timing needs --seconds-per-pose S or --timing-from a sidecar that "
                "stores seconds_per_pose (e.g. a prediction.json)"
            )
        return Timing.per_pose(s, air)
    if seconds_per_pose is not None:
        raise InputError(f"--seconds-per-pose only applies to per-pose timing, not {rule}")
    if rule == "constant-speed":
        v = gun_speed_mm_s
        if v is None and f is not None and f.rule == "constant-speed":
            v = f.gun_speed_mm_s
        return Timing.constant_speed(v if v is not None else default_gun_speed_mm_s, air)
    if rule in ("per-stroke-speed", "per-pose-speed") and f is not None and f.rule == rule:
        return f
    raise InputError(f"timing {rule!r} can only come from a sidecar (--timing-from)")


def carry_timing(before: Program, after: Program, timing: Timing) -> Timing:
    """The timing of ``after``, a program derived from ``before`` by stroke modifiers.

    Per-pose timing survives modifiers that keep every stroke's pose count (reordering,
    dropping, smoothing); when a stroke's poses change (resampling), per-pose time would change
    its speed, so each stroke keeps its mean speed instead (``per-stroke-speed``, matched by
    stroke id). Constant speed needs no change; per-stroke speeds follow their stroke ids.
    """
    if timing.rule == "constant-speed":
        return timing
    ids = {int(i): k for k, i in enumerate(before.stroke_ids)}
    if any(int(i) not in ids for i in after.stroke_ids):
        raise ValueError("modified program has strokes its source did not have")
    n_before = before.stroke_lengths
    keep = [ids[int(i)] for i in after.stroke_ids]
    if timing.rule == "per-pose" and np.array_equal(n_before[keep], after.stroke_lengths):
        return timing
    dur = timing.interval_durations_s(before)
    per_stroke = np.bincount(before.stroke_index[1:], weights=dur, minlength=before.num_strokes)
    length = before.stroke_path_lengths_mm()
    fallback = GUN_SPEED_MM_S
    speed = np.where(
        (per_stroke > 0) & (length > 0), length / np.where(per_stroke > 0, per_stroke, 1), fallback
    )
    return Timing.per_stroke_speed([float(speed[k]) for k in keep], timing.air_speed_mm_s)
