"""Synthetic PaintNet: generate samples and write them in the exact PaintNet layout.

Every sample is a pure function of ``(category, seed, index)``: its random generator is
``np.random.default_rng(np.random.SeedSequence([seed, CATEGORY_CODES[category], index]))``, so one
sample can be regenerated alone and a full run is deterministic (byte-identical files). The 80/20
train/test split is a seeded permutation of the indices.

Written layout (see :mod:`paintnet.io.layout`)::

    OUT/<category>/train_split.json, test_split.json   # JSON arrays of names
    OUT/<category>/<name>/<name>.obj                    # mm
    OUT/<category>/<name>/trajectory.txt                # a pose every dt_s (4 ms default)
    OUT/paintnet_generate.json                          # dt_s, seeds, counts (io.generated)

Each sample folder is built under a hidden temporary name and renamed into place, so a sample
folder is complete or absent; split files are written last, then the root's generator record
(:mod:`paintnet.io.generated`): the PaintNet files carry no time, so the record is what tells
training the interval between poses. A root records one interval: generating a category at
another ``dt_s`` next to categories already recorded is refused before anything is written.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from paintnet.conventions import CATEGORIES, SAMPLE_DT_S, STANDOFF_MM
from paintnet.errors import InputError
from paintnet.geometry.normalize import max_vertex_distance_mm
from paintnet.io.atomic import atomic_write_text
from paintnet.io.generated import add_generated_category, check_generate_dt
from paintnet.io.trajectory import format_trajectory
from paintnet.program import Program
from paintnet.synth import containers, cuboids, mixed, shelves, windows
from paintnet.synth.part import SynthPart
from paintnet.synth.paths import execute

log = logging.getLogger(__name__)

SYNTH_CATEGORIES: tuple[str, ...] = (*CATEGORIES, "mixed")
"""What ``generate`` can make: the paper's four and ``mixed`` (CAD-like parts,
:mod:`paintnet.synth.mixed`); ``--category all`` means the paper's four only."""
CATEGORY_CODES: dict[str, int] = {c: k for k, c in enumerate(SYNTH_CATEGORIES)}
PAPER_COUNTS: dict[str, int] = {"cuboids": 300, "windows": 145, "shelves": 312, "containers": 88}
"""Samples per category in the real PaintNet dataset (paper Table II)."""
DEFAULT_COUNTS: dict[str, int] = {**PAPER_COUNTS, "mixed": 300}
"""Default ``--num-samples``: the paper's counts; 300 for ``mixed`` (no paper count)."""
BUILDERS: dict[str, Callable[[np.random.Generator], SynthPart]] = {
    "cuboids": cuboids.build,
    "windows": windows.build,
    "shelves": shelves.build,
    "containers": containers.build,
    "mixed": mixed.build,
}
SPEED_RANGE_MM_S = (300.0, 500.0)
TRAIN_FRACTION = 0.8
SPLIT_STREAM = 2**31 - 1  # SeedSequence entry of the split permutation (never a sample index)
POSITION_DECIMALS = 3
"""Deposit points are rounded to 1 µm: shorter files, and the text reads back to the same floats."""


def check_category(category: str) -> None:
    if category not in CATEGORY_CODES:
        raise InputError(
            f"unknown category {category!r}; expected one of {', '.join(SYNTH_CATEGORIES)}"
        )


def sample_rng(category: str, seed: int, index: int) -> np.random.Generator:
    """The generator of one sample: independent of every other sample."""
    check_category(category)
    if int(seed) < 0 or int(index) < 0:
        raise InputError(f"seed and index must be non-negative integers, got {seed}, {index}")
    return np.random.default_rng(
        np.random.SeedSequence([int(seed), CATEGORY_CODES[category], int(index)])
    )


def round_positions(poses: np.ndarray) -> np.ndarray:
    """Round xyz to ``POSITION_DECIMALS``. ``rint(x·10^k) / 10^k`` is the double nearest to the
    decimal, so ``repr`` writes the short decimal and reading it back gives the same float."""
    out = poses.copy()
    scale = 10.0**POSITION_DECIMALS
    out[:, :3] = np.rint(poses[:, :3] * scale) / scale
    return out


def build_part(category: str, seed: int, index: int) -> tuple[SynthPart, np.random.Generator]:
    """The part and taught strokes of one sample (before timing), and its generator, which
    :func:`generate_sample` goes on drawing the gun speeds from."""
    rng = sample_rng(category, seed, index)
    return BUILDERS[category](rng).centred(), rng


def generate_sample(
    category: str, seed: int, index: int, dt_s: float = SAMPLE_DT_S
):  # -> tuple[trimesh.Trimesh, Program, str]
    """Build sample ``index`` of ``category`` for ``seed``: its mesh (mm, bounding box centred on
    the origin), its expert program (poses every ``dt_s`` at a per-stroke gun speed drawn from
    300–500 mm/s) and its name (``NNNN_<design>``)."""
    import trimesh

    if dt_s <= 0:
        raise InputError(f"--dt-s must be positive, got {dt_s}")
    part, rng = build_part(category, seed, index)
    speeds = rng.uniform(*SPEED_RANGE_MM_S, size=len(part.strokes))
    strokes = [
        execute(*w.arrays(), speed_mm_s=float(v), dt_s=dt_s, standoff_mm=STANDOFF_MM)
        for w, v in zip(part.strokes, speeds, strict=True)
    ]
    program = Program.from_strokes([round_positions(s) for s in strokes])
    vertices = np.rint(part.mesh.vertices * 1e6) / 1e6  # what the OBJ's 6 decimals hold
    mesh = trimesh.Trimesh(vertices, part.mesh.faces, process=False)
    return mesh, program, f"{index:04d}_{part.name}"


def format_obj(mesh) -> str:
    """Minimal OBJ text (vertices with 6 decimals, 1-based faces), in vertex order."""
    v = np.char.mod("%.6f", mesh.vertices)
    f = np.char.mod("%d", np.asarray(mesh.faces) + 1)
    lines = ["# paintnet synthetic part, mm"]
    lines += ["v " + " ".join(r) for r in v]
    lines += ["f " + " ".join(r) for r in f]
    return "\n".join(lines) + "\n"


def split_names(names: list[str], category: str, seed: int) -> tuple[list[str], list[str]]:
    """Seeded 80/20 split (train gets ``round(0.8 n)``), each list in index order."""
    rng = sample_rng(category, seed, SPLIT_STREAM)
    perm = rng.permutation(len(names))
    n_train = int(round(TRAIN_FRACTION * len(names)))
    train, test = sorted(perm[:n_train]), sorted(perm[n_train:])
    return [names[i] for i in train], [names[i] for i in test]


@dataclass
class CategoryStats:
    """Per-category statistics of a generated dataset (returned and logged)."""

    category: str
    samples: int
    strokes_mean: float
    strokes_std: float
    strokes_min: int
    strokes_max: int
    poses_mean: float
    faces_mean: float
    max_vertex_distance_mm_mean: float
    train_scale_mm: float
    bytes_written: int

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def summary(self) -> str:
        return (
            f"{self.category}: {self.samples} samples, strokes {self.strokes_mean:.1f} ± "
            f"{self.strokes_std:.1f} (min {self.strokes_min}, max {self.strokes_max}), "
            f"poses/sample {self.poses_mean:.0f}, faces/sample {self.faces_mean:.0f}, "
            f"max vertex distance {self.max_vertex_distance_mm_mean:.0f} mm "
            f"(train scale {self.train_scale_mm:.0f} mm), {self.bytes_written / 1e6:.1f} MB"
        )


def write_sample(cat_dir: Path, name: str, mesh, program: Program) -> int:
    """Write one sample folder atomically (temp folder + rename); returns bytes written."""
    obj = format_obj(mesh).encode()
    traj = format_trajectory(program).encode()
    return write_sample_files(cat_dir, name, obj, traj)


def write_sample_files(cat_dir: Path, name: str, obj: bytes, traj: bytes) -> int:
    """:func:`write_sample` of the files' bytes (``<name>.obj``, ``trajectory.txt``)."""
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}.", suffix=".tmp", dir=cat_dir))
    try:
        (tmp / f"{name}.obj").write_bytes(obj)
        (tmp / "trajectory.txt").write_bytes(traj)
        final = cat_dir / name
        if final.exists():
            old = cat_dir / f".{name}.old"
            shutil.rmtree(old, ignore_errors=True)
            os.rename(final, old)
            os.rename(tmp, final)
            shutil.rmtree(old)
        else:
            os.rename(tmp, final)
        return len(obj) + len(traj)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _build_one(job: tuple[str, int, int, float]) -> tuple[str, bytes, bytes, int, int, int, float]:
    """Build sample ``index`` (a task of any backend): its name, its OBJ and trajectory.txt
    bytes, strokes, poses, faces and largest vertex distance; the caller writes it."""
    category, seed, index, dt_s = job
    mesh, program, name = generate_sample(category, seed, index, dt_s)
    obj = format_obj(mesh).encode()
    traj = format_trajectory(program).encode()
    dist = max_vertex_distance_mm(mesh.vertices)
    return name, obj, traj, program.num_strokes, program.num_poses, len(mesh.faces), dist


def prepare_category_dir(out_root: Path, category: str, overwrite: bool) -> Path:
    """Create ``OUT/<category>``; refuse a non-empty one unless ``overwrite``; with
    ``overwrite``, remove the samples the old split files listed."""
    if Path(out_root).exists() and not Path(out_root).is_dir():
        raise InputError("--out names a file; the dataset root must be a folder", out_root)
    cat_dir = Path(out_root) / category
    if cat_dir.exists() and not cat_dir.is_dir():
        raise InputError("output exists and is not a folder", cat_dir)
    if cat_dir.is_dir() and any(cat_dir.iterdir()):
        if not overwrite:
            raise InputError("output category folder is not empty (use --overwrite)", cat_dir)
        for split in ("train", "test"):
            f = cat_dir / f"{split}_split.json"
            try:
                old = json.loads(f.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            for n in old if isinstance(old, list) else []:
                d = cat_dir / str(n)
                if d.is_dir() and d.resolve().parent == cat_dir.resolve():
                    shutil.rmtree(d)
            f.unlink()
    cat_dir.mkdir(parents=True, exist_ok=True)
    return cat_dir


def generate_dataset(
    out_root: str | Path,
    category: str,
    num_samples: int | None = None,
    seed: int = 0,
    dt_s: float = SAMPLE_DT_S,
    overwrite: bool = False,
    progress: Callable[[int], None] | None = None,
    workers: int | None = 1,
    ray: str | None = None,
) -> CategoryStats:
    """Generate ``num_samples`` (default: the paper's count) samples of ``category`` into
    ``out_root/<category>/`` in the PaintNet layout. ``progress(1)`` is called per sample.

    ``workers > 1`` builds samples in that many processes, ``ray`` (``"local"``: a Ray instance
    of ``workers`` CPUs, None: all cores; or a cluster address) as Ray tasks
    (:mod:`paintnet.parallel`); this process writes each sample as it comes back. The files are
    the same bytes as with one worker (each sample depends on ``(category, seed, index)`` only,
    and the split files and statistics are assembled in index order)."""
    check_category(category)
    sample_rng(category, seed, 0)  # validates the seed before anything is written
    n = DEFAULT_COUNTS[category] if num_samples is None else int(num_samples)
    if n < 1:
        raise InputError(f"--num-samples must be at least 1, got {n}")
    if not dt_s > 0:
        raise InputError(f"--dt-s must be positive, got {dt_s}")
    from paintnet.parallel import Backend, run_tasks

    backend = Backend(workers=workers, ray=ray)  # validates --workers and --ray
    check_generate_dt(out_root, category, dt_s)
    cat_dir = prepare_category_dir(Path(out_root), category, overwrite)
    jobs = [(category, seed, i, dt_s) for i in range(n)]
    found: list[tuple | None] = [None] * n
    for i, built, error in run_tasks(_build_one, jobs, backend):
        if error is not None:
            raise RuntimeError(f"generating sample {i} of {category} failed: {error}")
        name, obj, traj, *figures = built
        found[i] = (name, write_sample_files(cat_dir, name, obj, traj), *figures)
        if progress is not None:
            progress(1)
    rows = [r for r in found if r is not None]
    names = [r[0] for r in rows]
    nbytes = sum(r[1] for r in rows)
    strokes, poses, faces, dist = ([r[k] for r in rows] for k in range(2, 6))
    train, test = split_names(names, category, seed)
    atomic_write_text(cat_dir / "train_split.json", json.dumps(train, indent=1) + "\n")
    atomic_write_text(cat_dir / "test_split.json", json.dumps(test, indent=1) + "\n")
    add_generated_category(out_root, category, n, seed, dt_s)
    train_idx = [names.index(t) for t in train]
    st = np.asarray(strokes)
    stats = CategoryStats(
        category=category,
        samples=n,
        strokes_mean=float(st.mean()),
        strokes_std=float(st.std()),
        strokes_min=int(st.min()),
        strokes_max=int(st.max()),
        poses_mean=float(np.mean(poses)),
        faces_mean=float(np.mean(faces)),
        max_vertex_distance_mm_mean=float(np.mean(dist)),
        train_scale_mm=float(np.mean([dist[i] for i in train_idx])) if train_idx else float("nan"),
        bytes_written=nbytes,
    )
    log.debug("%s", stats.summary())
    return stats
