"""Command-line flags generated from a config dataclass, so the CLI never copies a config by hand.

:func:`add_config_arguments` adds one ``--field-name`` per chosen field of a frozen-dataclass
config: the type comes from the annotation, the help from the field's docstring (the string
literal under it, or its line in the class's ``Attributes:`` section; ``metadata["help"]``
overrides both), choices and the valid range from the metadata :func:`paintnet.config_keys.option`
writes. Ranges become the range-checked argparse types of :mod:`paintnet.cli.options`, so a bad
value is one argparse line and exit status 2. Every generated flag defaults to ``None`` ("not
given"), and :func:`given_values` collects the ones the user did give.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import functools
import inspect
import re
import textwrap
import types
import typing
from collections.abc import Callable, Iterable
from typing import Any

from paintnet.cli.options import Range


def flag(name: str) -> str:
    """``--field-name`` of field ``field_name``."""
    return "--" + name.replace("_", "-")


@functools.cache
def field_docs(cls: type) -> dict[str, str]:
    """Each field's documentation: its attribute docstring, else its ``Attributes:`` line(s)."""
    docs = _attributes_section(inspect.getdoc(cls) or "")
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError):  # no source (frozen app): the help stays empty
        return docs
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    for node, nxt in zip(body, body[1:], strict=False):
        if (
            isinstance(node, ast.AnnAssign)
            and isinstance(node.target, ast.Name)
            and isinstance(nxt, ast.Expr)
            and isinstance(nxt.value, ast.Constant)
            and isinstance(nxt.value.value, str)
        ):
            docs[node.target.id] = " ".join(inspect.cleandoc(nxt.value.value).split())
    return docs


def _attributes_section(doc: str) -> dict[str, str]:
    """``name: text`` entries of a Google-style ``Attributes:`` section (continuations joined)."""
    out: dict[str, str] = {}
    lines = doc.splitlines()
    if "Attributes:" not in (line.strip() for line in lines):
        return out
    start = [line.strip() for line in lines].index("Attributes:") + 1
    current = None
    for line in lines[start:]:
        if line and not line.startswith(" "):
            break  # the section ended
        m = re.match(r"^ {4}(\w+): (.*)$", line)
        if m:
            current = m.group(1)
            out[current] = m.group(2).strip()
        elif current and line.strip():
            out[current] += " " + line.strip()
    return out


def _plain_text(doc: str) -> str:
    """A docstring as ``--help`` text: no reST literals, no final full stop."""
    doc = re.sub(r":\w+:`~?([^`]+)`", r"\1", doc)  # :mod:`x` -> x
    return doc.replace("``", "").strip().rstrip(".")


def _scalar_type(hint: Any) -> type:
    """``int``/``float``/``str``/``bool`` of an annotation (``X | None`` gives ``X``)."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if len(args) == 1:
            return _scalar_type(args[0])
    if hint in (int, float, str, bool):
        return hint
    raise TypeError(f"no command-line type for annotation {hint!r}")


def _arg_type(kind: type, meta: dict[str, Any]) -> Callable[[str], Any]:
    if "range" in meta:
        low, high, low_open, high_open = meta["range"]
        return Range(kind, low, high, low_open, high_open)
    return kind


def add_config_arguments(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    cls: type,
    names: Iterable[str] | None = None,
    *,
    exclude: Iterable[str] = (),
    show_defaults: bool = False,
) -> list[str]:
    """Add ``--flag`` for each field of ``cls`` in ``names`` (default: every field whose metadata
    does not say ``cli=False``, minus ``exclude``); returns the field names added.

    ``show_defaults`` appends the class's default value to each help text (for configs whose
    defaults are the command's defaults; a preset-driven command leaves it off).
    """
    hints = typing.get_type_hints(cls)
    by_name = {f.name: f for f in dataclasses.fields(cls)}
    if names is None:
        chosen = [n for n, f in by_name.items() if f.metadata.get("cli", True)]
    else:
        chosen = list(names)
    skip = set(exclude)
    added = []
    for name in chosen:
        if name in skip:
            continue
        f = by_name[name]
        meta = dict(f.metadata)
        text = _plain_text(meta.get("help") or field_docs(cls).get(name, ""))
        if show_defaults and f.default is not dataclasses.MISSING:
            text = f"{text} (default {f.default})" if text else f"default {f.default}"
        kind = _scalar_type(hints[name])
        kw: dict[str, Any] = {"dest": name, "default": None, "help": text or None}
        if kind is bool:
            kw["action"] = "store_true"
        else:
            kw["type"] = _arg_type(kind, meta)
            if "choices" in meta:
                kw["choices"] = meta["choices"]
        parser.add_argument(flag(name), **kw)
        added.append(name)
    return added


def given_values(args: argparse.Namespace, names: Iterable[str]) -> dict[str, Any]:
    """The values of ``names`` the user gave (generated flags are ``None`` when not given)."""
    return {n: getattr(args, n) for n in names if getattr(args, n, None) is not None}
