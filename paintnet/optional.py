"""Optional extras: find out once whether one is installed, and say which extra to install.

A core command never dies because an extra is missing: the part that needs it (a picture, event
files) is skipped with one warning naming the extra, or, where the user asked for exactly that
output, refused with one :class:`~paintnet.errors.InputError` line.
"""

from __future__ import annotations

import importlib
import logging

from paintnet.errors import InputError

log = logging.getLogger(__name__)

EXTRAS = {"matplotlib": "viz", "tensorboard": "track", "cascadio": "cad", "ray": "cluster"}
"""Module -> the paintnet extra (``pip install 'paintnet[<extra>]'``) that installs it."""


def _hint(module: str) -> str:
    extra = EXTRAS.get(module)
    return f"the {extra} extra: pip install 'paintnet[{extra}]'" if extra else module


def available(module: str, skipping: str | None = None) -> bool:
    """Whether ``module`` imports; if not and ``skipping`` names what is left out, warn once."""
    try:
        importlib.import_module(module)
    except Exception:  # ImportError, or a broken install that fails while importing
        if skipping:
            log.warning("%s is not installed: skipping %s (install %s)", module, skipping,
                        _hint(module))  # fmt: skip
        return False
    return True


def require(module: str, needed_for: str) -> None:
    """Raise a one-line :class:`InputError` when ``module`` is missing for ``needed_for``."""
    if not available(module):
        raise InputError(f"{needed_for} needs {module}, which is not installed ({_hint(module)})")
