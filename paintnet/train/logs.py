"""Training logs: a CSV file always, TensorBoard event files when tensorboard is installed.

Only rank 0 writes. The CSV is rewritten atomically on every row so that it is always complete
and readable; TensorBoard is imported lazily and skipped (with one log line) when missing.
"""

from __future__ import annotations

import csv
import io
import logging
from pathlib import Path
from typing import Any

from paintnet.io.atomic import atomic_write_text

log = logging.getLogger(__name__)


class MetricsLog:
    """Append rows of scalars to ``RUN/log.csv`` (+ ``RUN/tb/`` for TensorBoard)."""

    def __init__(self, run_dir: str | Path, tensorboard: bool = True, resume: bool = False):
        self.path = Path(run_dir) / "log.csv"
        self.rows: list[dict[str, Any]] = []
        if resume and self.path.is_file():
            with open(self.path, encoding="utf-8", newline="") as f:
                self.rows = list(csv.DictReader(f))
        self._tb = None
        if tensorboard:
            from paintnet.optional import available

            if available("tensorboard", f"TensorBoard event files (logging to {self.path} only)"):
                try:
                    from torch.utils.tensorboard import SummaryWriter

                    self._tb = SummaryWriter(str(Path(run_dir) / "tb"))
                except Exception as e:  # e.g. a protobuf that this tensorboard cannot use
                    log.warning("tensorboard cannot start (%s): logging to %s only", e, self.path)

    def truncate_after(self, epoch: int) -> None:
        """Drop rows logged after ``epoch`` (a resumed run repeats them)."""
        self.rows = [r for r in self.rows if int(float(r["epoch"])) <= epoch]

    def write(self, row: dict[str, Any]) -> None:
        self.rows.append(dict(row))
        keys: list[str] = []
        for r in self.rows:
            keys.extend(k for k in r if k not in keys)
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
        w.writeheader()
        for r in self.rows:
            w.writerow({k: r.get(k, "") for k in keys})
        atomic_write_text(self.path, buf.getvalue())
        if self._tb is not None:
            step = int(row.get("epoch", len(self.rows)))
            for k, v in row.items():
                if k != "epoch" and isinstance(v, int | float):
                    self._tb.add_scalar(k, v, step)
            self._tb.flush()

    def close(self) -> None:
        if self._tb is not None:
            self._tb.close()
            self._tb = None
