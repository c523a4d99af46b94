"""Frozen-dataclass configs as plain JSON, and the one check every ``from_dict`` shares.

:func:`config_to_dict` / :func:`config_from_dict` are the generic pair (nested configs as
dicts, tuples as lists and back, driven by the field annotations); :func:`reject_unknown_keys`
makes a typo in a saved config or an override fail loudly instead of being ignored;
:class:`JsonConfig` gives a config class the pair as ``to_dict`` / ``from_dict``.
:func:`setting` declares a field together with what the command line is generated from
(:mod:`paintnet.cli.fields`): help, choices and the valid range of its value.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from dataclasses import fields
from typing import Any, ClassVar, TypeVar

from paintnet.errors import InputError

T = TypeVar("T")
C = TypeVar("C", bound="JsonConfig")


def reject_unknown_keys(cls: type, d: Mapping[str, Any], what: str) -> None:
    """Raise :class:`InputError` naming the keys of ``d`` that ``cls`` has no field for.

    A typo in a saved config or an override then fails loudly instead of being ignored.
    """
    unknown = sorted(set(d) - {f.name for f in fields(cls)})
    if unknown:
        raise InputError(f"unknown {what} keys: {unknown}")


def setting(
    default: Any,
    help: str | None = None,
    *,
    choices: tuple[Any, ...] | None = None,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    cli: bool = True,
) -> Any:
    """A config field with what the command line needs: ``epochs: int = setting(1200, low=1)``.

    ``help`` is for fields without a docstring; ``choices`` the allowed values; ``low``/``high``
    bound a number (``*_open`` excludes the bound); ``cli=False`` keeps the field off generated
    command lines (:func:`paintnet.cli.fields.add_config_arguments`).
    """
    meta: dict[str, Any] = {"cli": cli}
    if help is not None:
        meta["help"] = help
    if choices is not None:
        meta["choices"] = tuple(choices)
    if low is not None or high is not None:
        meta["range"] = (low, high, low_open, high_open)
    return dataclasses.field(default=default, metadata=meta)


def config_to_dict(obj: Any) -> dict[str, Any]:
    """A dataclass config as a JSON-able dict: nested dataclasses as dicts, tuples as lists."""
    return {f.name: _plain(getattr(obj, f.name)) for f in fields(obj)}


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        to_dict = getattr(value, "to_dict", None)
        return to_dict() if callable(to_dict) else config_to_dict(value)
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    return value


def config_from_dict(cls: type[T], d: Mapping[str, Any], what: str) -> T:
    """Inverse of :func:`config_to_dict`: unknown keys are an :class:`InputError`, missing keys
    take their defaults, lists become tuples and dicts nested configs where the field says so."""
    if not isinstance(d, Mapping):
        raise InputError(f"{what} must be a JSON object, got {type(d).__name__}")
    reject_unknown_keys(cls, d, what)
    hints = typing.get_type_hints(cls)
    kwargs = {name: _typed(hints[name], value) for name, value in d.items()}
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as e:
        raise InputError(f"bad {what}: {e}") from None


def _typed(hint: Any, value: Any) -> Any:
    """``value`` (plain JSON) converted to the annotation ``hint`` where the shapes differ."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(hint) if a is not type(None)]
        if value is None or len(options) != 1:
            return value
        return _typed(options[0], value)
    if isinstance(hint, type) and dataclasses.is_dataclass(hint) and isinstance(value, Mapping):
        from_dict = getattr(hint, "from_dict", None)
        return (
            from_dict(value)
            if callable(from_dict)
            else config_from_dict(hint, value, hint.__name__)
        )
    if origin is tuple and isinstance(value, list | tuple):
        args = typing.get_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_typed(args[0], v) for v in value)
        if args and len(args) == len(value):
            return tuple(_typed(a, v) for a, v in zip(args, value, strict=True))
        return tuple(value)
    return value


class JsonConfig:
    """Base of the frozen dataclass configs saved as plain JSON: ``to_dict`` and ``from_dict``
    are :func:`config_to_dict` and :func:`config_from_dict`, and ``CONFIG_NAME`` is what the
    error of an unknown key calls the config (``unknown training config keys: [...]``)."""

    CONFIG_NAME: ClassVar[str] = "config"

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (nested configs as dicts, tuples as lists)."""
        return config_to_dict(self)

    @classmethod
    def from_dict(cls: type[C], d: Mapping[str, Any]) -> C:
        """Inverse of :meth:`to_dict`; unknown keys are an :class:`InputError` naming them,
        missing keys take their defaults."""
        return config_from_dict(cls, d, cls.CONFIG_NAME)
