"""The package's imports go downward only: no import cycle, no stage importing a stage above it.

Between stages every ``import paintnet...`` counts, including lazy imports inside functions and
``TYPE_CHECKING`` blocks: a lazy import still ties the two stages together. Between modules,
the imports run at import time must not form a cycle. A module belongs to
the longest prefix of :data:`LAYERS` that names it. Each top-level stage (``paintnet.<stage>``) as
a whole must not import itself back either (:func:`test_no_cycle_between_top_level_stages`): a run's
config and checkpoint file live in ``paintnet.model``, below both ``train`` and ``predict``.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path

import paintnet

PACKAGE = Path(paintnet.__file__).parent

LAYERS: tuple[tuple[str, ...], ...] = (
    # bottom: value types and rules every stage shares
    ("paintnet", "paintnet.errors", "paintnet.conventions", "paintnet.config_keys"),
    # local processes or Ray for the generator and the plan catalogue (imports errors only)
    ("paintnet.optional", "paintnet.program", "paintnet.runtime", "paintnet.parallel"),
    ("paintnet.geometry",),
    ("paintnet.io",),
    ("paintnet.data",),
    ("paintnet.losses",),
    ("paintnet.model",),
    ("paintnet.sim",),
    # pictures of programs and films, and the simulator's files: the 3-D view plays the film
    # from the simulator's own deposits
    ("paintnet.viz",),
    ("paintnet.planners", "paintnet.postprocess"),
    ("paintnet.export",),
    ("paintnet.robot",),
    # the generator's experts keep the robot's gun, wrist and forearm clear of the part
    # (robot/tool.py: the robot module's tool-line geometry, read by synth and plan)
    ("paintnet.synth",),
    ("paintnet.predict",),
    ("paintnet.train", "paintnet.eval"),
    ("paintnet.plan",),
    ("paintnet.experiments", "paintnet.demo"),
    ("paintnet.cli.options",),
    # top: the command line
    ("paintnet.cli", "paintnet.info", "paintnet.__main__"),
)


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _imports(path: Path, modules: dict[str, Path], eager: bool = False) -> set[str]:
    """The package modules ``path`` imports (``from pkg import name`` counts ``pkg.name`` if a
    module, else ``pkg``); ``eager``: only those run when the module is imported (module level,
    outside ``if TYPE_CHECKING``), the ones that make an import-time cycle."""

    def resolve(name: str) -> str:
        while name not in modules and "." in name:
            name = name.rpartition(".")[0]
        return name

    tree = ast.parse(path.read_text(encoding="utf-8"))
    nodes = list(ast.walk(tree)) if not eager else list(_module_level(tree.body))
    found = set()
    for node in nodes:
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if node.module.split(".")[0] == "paintnet":
                found |= {resolve(f"{node.module}.{a.name}") for a in node.names}
        elif isinstance(node, ast.Import):
            found |= {resolve(a.name) for a in node.names if a.name.split(".")[0] == "paintnet"}
        elif isinstance(node, ast.ImportFrom) and node.level:
            raise AssertionError(f"{path}: relative import (paintnet uses absolute imports)")
    return found


def _module_level(body: list[ast.stmt]) -> Iterator[ast.stmt]:
    """Statements run at import: the module body and its ``if``/``try`` blocks, not functions,
    classes or ``if TYPE_CHECKING:``."""
    for node in body:
        if isinstance(node, ast.If):
            if "TYPE_CHECKING" not in ast.unparse(node.test):
                yield from _module_level(node.body + node.orelse)
        elif isinstance(node, ast.Try):
            yield from _module_level(node.body + node.orelse + node.finalbody)
            for handler in node.handlers:
                yield from _module_level(handler.body)
        else:
            yield node


def _unit(module: str) -> tuple[int, str]:
    """``(layer index, prefix)`` of the longest :data:`LAYERS` prefix that names ``module``."""
    best: tuple[int, str] | None = None
    for i, layer in enumerate(LAYERS):
        for prefix in layer:
            # "paintnet" itself is the package's __init__ only, not a catch-all
            inside = module == prefix or (prefix != "paintnet" and module.startswith(prefix + "."))
            if inside and (best is None or len(prefix) > len(best[1])):
                best = (i, prefix)
    assert best is not None, f"{module} is in no layer: add it to LAYERS in {__file__}"
    return best


def _graph(eager: bool = False) -> dict[str, set[str]]:
    modules = _modules()
    return {m: _imports(p, modules, eager) - {m} for m, p in modules.items()}


def _cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``edges`` (as a path that returns to its start), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(v: str) -> list[str] | None:
        state[v] = 1
        path.append(v)
        for w in sorted(edges.get(v, ())):
            if state.get(w) == 1:
                return path[path.index(w) :] + [w]
            if w not in state and (found := visit(w)):
                return found
        path.pop()
        state[v] = 2
        return None

    for v in sorted(edges):
        if v not in state and (found := visit(v)):
            return found
    return None


def test_every_module_has_a_layer():
    for module in _modules():
        _unit(module)


def _upward(graph: dict[str, set[str]]) -> list[str]:
    found = []
    for src, targets in graph.items():
        (ls, us) = _unit(src)
        for dst in targets:
            (ld, ud) = _unit(dst)
            if ld > ls:
                found.append(f"{src} ({us}) imports {dst} ({ud}), a layer above it")
    return sorted(found)


def test_no_upward_import_between_stages():
    upward = _upward(_graph())
    assert not upward, "\n".join(upward)


def test_no_import_cycle_between_stages_or_at_import_time():
    eager = _graph(eager=True)
    assert _cycle(eager) is None, " -> ".join(_cycle(eager) or [])
    stages: dict[str, set[str]] = defaultdict(set)
    for src, targets in _graph().items():
        stages[_unit(src)[1]] |= {_unit(t)[1] for t in targets} - {_unit(src)[1]}
    assert _cycle(stages) is None, " -> ".join(_cycle(stages) or [])


def _stage(module: str) -> str:
    """The top-level stage of ``module``: ``paintnet.<stage>`` (``paintnet`` for the package)."""
    return ".".join(module.split(".")[:2])


def _stage_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the module graph ``graph`` seen by top-level stage, or None."""
    stages: dict[str, set[str]] = defaultdict(set)
    for src, targets in graph.items():
        stages[_stage(src)] |= {_stage(t) for t in targets} - {_stage(src)}
    return _cycle(stages)


def test_no_cycle_between_top_level_stages():
    """The import scan by ``paintnet.<stage>`` alone, without :data:`LAYERS`' finer units: the
    trainer uses predict's batched inference, and predict reads runs through ``paintnet.model``
    (the cycle ``paintnet.predict -> paintnet.train -> paintnet.predict`` of issue #24)."""
    cycle = _stage_cycle(_graph())
    assert cycle is None, " -> ".join(cycle or [])


def test_the_checks_can_fail():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None
    lazy = ast.parse(
        "import paintnet.io\nif TYPE_CHECKING:\n    import paintnet.sim\ndef f():\n    import paintnet.cli\n"
    )
    eager = {n.names[0].name for n in _module_level(lazy.body) if isinstance(n, ast.Import)}
    assert eager == {"paintnet.io"}
    assert (
        _unit("paintnet.model.runs")[0] < _unit("paintnet.predict")[0] < _unit("paintnet.train")[0]
    )
    assert _unit("paintnet.train.loop") == _unit("paintnet.train") == _unit("paintnet.train.config")
    assert _stage("paintnet.train.loop") == "paintnet.train" and _stage("paintnet") == "paintnet"
    old = {
        "paintnet.train.loop": {"paintnet.predict"},
        "paintnet.predict": {"paintnet.train.config"},
    }
    assert _stage_cycle(old) == ["paintnet.predict", "paintnet.train", "paintnet.predict"]
    assert _stage_cycle({**old, "paintnet.predict": {"paintnet.model.runs"}}) is None
    assert _upward({"paintnet.io.mesh": {"paintnet.train.loop"}, "paintnet.cli": {"paintnet.io"}})
    assert not _upward({"paintnet.train.loop": {"paintnet.predict", "paintnet.train.config"}})
