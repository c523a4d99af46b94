"""The PaintNet dataset layout on disk.

::

    ROOT/                       # --data DIR or $PAINTNET_ROOT
      <category>/               # e.g. cuboids (synthetic) or cuboids-v1 (real)
        train_split.json        # JSON array of sample names
        test_split.json
        <name>/<name>.obj       # the part, mm
        <name>/trajectory.txt   # the expert program (no time column: PaintNet records every 4 ms)
      paintnet_generate.json    # only in generated roots: the pose interval (paintnet.io.generated)
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from paintnet.errors import InputError

SPLITS = ("train", "test")


def resolve_root(data: str | Path | None) -> Path:
    """The dataset root: ``data`` if given, else ``$PAINTNET_ROOT``."""
    if data is None:
        env = os.environ.get("PAINTNET_ROOT")
        if not env:
            raise InputError("no dataset root: pass --data DIR or set PAINTNET_ROOT")
        data = env
    root = Path(data)
    if not root.is_dir():
        raise InputError("dataset root is not a directory", root)
    return root


@dataclass(frozen=True)
class SamplePaths:
    """Where one sample's files are."""

    name: str
    category: str
    folder: Path

    @property
    def mesh(self) -> Path:
        return self.folder / f"{self.name}.obj"

    @property
    def trajectory(self) -> Path:
        return self.folder / "trajectory.txt"


def is_category_folder(folder: str | Path) -> bool:
    """A folder holding a split file (``train_split.json`` / ``test_split.json``)."""
    return any((Path(folder) / f"{s}_split.json").is_file() for s in SPLITS)


def dataset_tree_of(path: str | Path) -> Path | None:
    """The dataset folder that ``path`` (which need not exist) lies in, or None.

    A category folder is one holding a split file; its parent is a dataset root. ``path`` is in
    a dataset tree when it is, or lies inside, a category folder (its samples included) or a
    dataset root. Returns the outermost such folder found.
    """
    p = Path(path).resolve()
    found = None
    for folder in (p, *p.parents):
        if not folder.is_dir():
            continue
        if is_category_folder(folder) or _is_root(folder):
            found = folder
    return found


def _is_root(folder: Path) -> bool:
    try:
        return any(c.is_dir() and is_category_folder(c) for c in folder.iterdir())
    except OSError:
        return False


def split_file(root: Path, category: str, split: str) -> Path:
    return Path(root) / category / f"{split}_split.json"


def read_split(root: str | Path, category: str, split: str, check_files: bool = True) -> list[str]:
    """Sample names of ``split`` in ``ROOT/category``; validates that each sample exists."""
    if split not in SPLITS:
        raise InputError(f"unknown split {split!r}; expected one of {SPLITS}")
    cat_dir = Path(root) / category
    if not cat_dir.is_dir():
        raise InputError(f"category folder {category!r} not found", cat_dir)
    path = split_file(Path(root), category, split)
    if not path.is_file():
        raise InputError(f"split file missing ({split})", path)
    try:
        names = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise InputError(f"not valid JSON ({e.msg})", path, e.lineno) from None
    if not isinstance(names, list):
        raise InputError("split file must hold a JSON array of sample names", path)
    names = [str(n) for n in names]
    if len(set(names)) != len(names):
        raise InputError("split file lists a sample twice", path)
    if check_files:
        for n in names:
            sp = sample_paths(root, category, n)
            for f in (sp.mesh, sp.trajectory):
                if not f.is_file():
                    raise InputError(f"split names sample {n!r} but {f.name} is missing", path)
    return names


def sample_paths(root: str | Path, category: str, name: str) -> SamplePaths:
    return SamplePaths(name=name, category=category, folder=Path(root) / category / name)


def list_samples(root: str | Path, categories: list[str] | str, split: str) -> list[SamplePaths]:
    """All samples of ``split`` over one or several categories, in split-file order."""
    cats = [categories] if isinstance(categories, str) else list(categories)
    out: list[SamplePaths] = []
    for c in cats:
        out.extend(sample_paths(root, c, n) for n in read_split(root, c, split))
    return out


def parse_categories(spec: str | list[str]) -> list[str]:
    """``"cuboids,windows"`` -> ``["cuboids", "windows"]``."""
    cats = spec.split(",") if isinstance(spec, str) else list(spec)
    cats = [c.strip() for c in cats if c.strip()]
    if not cats:
        raise InputError("no category given")
    return cats
