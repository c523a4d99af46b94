"""One check shared by every frozen-dataclass config's ``from_dict``: no unknown keys."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any

from paintnet.errors import InputError


def reject_unknown_keys(cls: type, d: Mapping[str, Any], what: str) -> None:
    """Raise :class:`InputError` naming the keys of ``d`` that ``cls`` has no field for.

    A typo in a saved config or an override then fails loudly instead of being ignored.
    """
    unknown = sorted(set(d) - {f.name for f in fields(cls)})
    if unknown:
        raise InputError(f"unknown {what} keys: {unknown}")
