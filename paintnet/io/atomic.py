"""Writes that never leave a half-written file: write a sibling temp file, then rename."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO, Any


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """Open a temp file next to ``path``; on success it replaces ``path`` atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file normal permissions
    try:
        with open(tmp, mode, **kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str) -> None:
    with atomic_open(path, "w", encoding="utf-8", newline="\n") as f:
        f.write(text)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    with atomic_open(path, "wb") as f:
        f.write(data)


def atomic_save_npy(path: str | Path, array: Any) -> None:
    import numpy as np

    with atomic_open(path, "wb") as f:
        np.save(f, array)


def ensure_outside(
    out: str | Path, protected: list[str | Path], writes: Iterable[str] = ()
) -> None:
    """Refuse an output that would land inside a dataset tree or overwrite an input file.

    Writing next to an input file is normal. ``out`` is a file or a folder; ``protected`` are
    the command's inputs (files or folders); ``writes`` names the files the command creates
    inside a folder ``out``, so that e.g. ``--out`` the folder of an input ``trajectory.txt``
    is refused only by a command that writes a ``trajectory.txt`` there. A dataset tree is a
    dataset root, a category folder (one with split files) or anything inside them.
    """
    from paintnet.errors import InputError
    from paintnet.io.layout import dataset_tree_of

    o = Path(out).resolve()
    tree = dataset_tree_of(o)
    if tree is not None:
        raise InputError(
            f"refusing to write inside the dataset tree {tree} (a folder with split files or "
            "category folders); choose an output outside it",
            path=out,
        )
    targets = {o, *(o / w for w in writes)}
    for p in protected:
        pr = Path(p).resolve()
        if pr.is_file() and pr in targets:
            raise InputError(f"refusing to overwrite the input file {pr}", path=out)
