"""The package's layering, read from the source with `ast` (nothing is imported but streams).

(a) no import cycles among noisecontact modules, counting imports inside functions
    (imports under `if TYPE_CHECKING:` are for annotations only and do not count);
(b) the layers: contact/ and rates/ import only contact/, rates/, errors and rows;
    langevin/ imports none of methods/, config, store/, sweep/, the CLI; store/ no sweep/;
(c) no module uses another module's private names (`from x import _name`, `alias._name`
    with alias an imported noisecontact module);
(d) top-level class and function names are unique across the package;
(e) the random-stream tags in streams.py are distinct.
"""
from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "noisecontact"
ROOT = "noisecontact"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(PKG.rglob("*.py"))}
PACKAGES = {_module_name(p) for p in PKG.rglob("__init__.py")}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _runtime_nodes(tree: ast.AST):
    """Every node except those under `if TYPE_CHECKING:`."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child.test):
                stack.extend(child.orelse)
                continue
            stack.append(child)


def _resolve(module: str, level: int, name: str | None) -> str:
    """The absolute module of `from <level dots><name> import ...` inside `module`."""
    if level == 0:
        return name or ""
    base = module.split(".")
    if module not in PACKAGES:
        base = base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


class Imports:
    """What one module imports: (target module, line), the names it takes from each, and
    the local aliases that stand for noisecontact modules."""

    def __init__(self, module: str, tree: ast.AST):
        self.module = module
        self.edges: list[tuple[str, int]] = []
        self.private: list[tuple[str, str, int]] = []  # (from module, name, line)
        self.module_aliases: dict[str, str] = {}
        for node in _runtime_nodes(tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    if a.name == ROOT or a.name.startswith(ROOT + "."):
                        self.edges.append((a.name, node.lineno))
                        if a.asname:
                            self.module_aliases[a.asname] = a.name
            elif isinstance(node, ast.ImportFrom):
                target = _resolve(module, node.level, node.module)
                if not (target == ROOT or target.startswith(ROOT + ".")):
                    continue
                if not self._is_ancestor(target):
                    self.edges.append((target, node.lineno))
                for a in node.names:
                    sub = f"{target}.{a.name}"
                    if sub in MODULES:  # `from pkg import submodule`
                        self.edges.append((sub, node.lineno))
                        self.module_aliases[a.asname or a.name] = sub
                    elif a.name.startswith("_") and not a.name.startswith("__") and target != module:
                        self.private.append((target, a.name, node.lineno))

    def _is_ancestor(self, target: str) -> bool:
        """A package above this module: already imported before this module runs."""
        return self.module.startswith(target + ".")


def _parse_all():
    out = {}
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        out[name] = (tree, Imports(name, tree))
    return out


PARSED = _parse_all()


def _graph() -> dict[str, set[str]]:
    g = defaultdict(set)
    for name, (_, imp) in PARSED.items():
        for target, _line in imp.edges:
            if target in MODULES and target != name:
                g[name].add(target)
    return g


def _cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, on, stack, out = {}, {}, set(), [], []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(g.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(set(g) | {w for ws in g.values() for w in ws}):
        if v not in index:
            visit(v)
    return out


def _in(module: str, *prefixes: str) -> bool:
    return any(module == f"{ROOT}.{p}" or module.startswith(f"{ROOT}.{p}.") for p in prefixes)


def test_no_import_cycles():
    cycles = _cycles(_graph())
    assert not cycles, "import cycles (counting imports inside functions):\n" + "\n".join(
        " <-> ".join(c) for c in cycles)


def test_layers_import_downward_only():
    bad = []
    for name, (_, imp) in PARSED.items():
        for target, line in imp.edges:
            if target == ROOT:
                continue
            if _in(name, "contact", "rates") and not _in(target, "contact", "rates", "errors", "rows"):
                bad.append(f"{name}:{line} imports {target} (physics imports only contact, rates, errors, rows)")
            if _in(name, "langevin") and _in(target, "methods", "config", "store", "sweep", "cli", "cli_collapse",
                                             "cli_merge"):
                bad.append(f"{name}:{line} imports {target} (the engine never imports methods, config, store, "
                           "sweep or the CLI)")
            if _in(name, "store") and _in(target, "sweep"):
                bad.append(f"{name}:{line} imports {target} (the store never imports the sweep)")
    assert not bad, "\n".join(bad)


def test_no_module_uses_another_modules_private_names():
    bad = []
    for name, (tree, imp) in PARSED.items():
        for target, attr, line in imp.private:
            bad.append(f"{name}:{line} imports {target}.{attr}")
        for node in _runtime_nodes(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in imp.module_aliases and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                bad.append(f"{name}:{node.lineno} uses {imp.module_aliases[node.value.id]}.{node.attr}")
    assert not bad, "private names used across modules:\n" + "\n".join(bad)


def _top_level_defs(tree: ast.Module):
    stack = list(tree.body)
    while stack:
        node = stack.pop(0)
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            yield node
        elif isinstance(node, (ast.If, ast.Try)):  # definitions under a top-level if/try
            stack.extend(getattr(node, "body", []) + getattr(node, "orelse", [])
                         + [n for h in getattr(node, "handlers", []) for n in h.body]
                         + getattr(node, "finalbody", []))


#: The stepper modules share one interface on purpose (diffrax style: one file per
#: integrator, the same entry points in each: run_batch, its bounded form run_chunk, step),
#: so their interface names may repeat.
STEPPER_INTERFACE = {"run_batch", "run_chunk", "step"}


def test_top_level_names_are_unique():
    where = defaultdict(list)
    for name, (tree, _) in PARSED.items():
        for node in _top_level_defs(tree):
            if node.name.startswith("__"):
                continue
            if name.startswith("noisecontact.langevin.steppers.") and node.name in STEPPER_INTERFACE:
                continue
            where[node.name].append(f"{name}:{node.lineno}")
    dups = {k: v for k, v in where.items() if len(v) > 1}
    assert not dups, "top-level names defined more than once:\n" + "\n".join(
        f"{k}: {', '.join(v)}" for k, v in sorted(dups.items()))


def test_stream_tags_are_distinct_and_all_listed():
    from noisecontact import streams

    tags = dict(streams.STREAM_TAGS)
    assert len(set(tags.values())) == len(tags), tags
    constants = {k: v for k, v in vars(streams).items() if k.isupper() and isinstance(v, int)}
    assert sorted(constants.values()) == sorted(tags.values()), "every tag constant is in STREAM_TAGS once"
    assert all(0 <= v < 2**32 for v in tags.values())  # one SeedSequence word each


def test_the_checks_see_real_imports():
    """The checks would catch what they look for (guards against a parser that sees nothing)."""
    imp = Imports("noisecontact.rates.x", ast.parse(
        "from ..methods import _m\nimport noisecontact.sweep.run as r\ndef f():\n    from .. import store\n"
        "if TYPE_CHECKING:\n    from ..config import Config\n"))
    targets = [t for t, _ in imp.edges]
    assert "noisecontact.methods" in targets and "noisecontact.sweep.run" in targets
    assert "noisecontact.store" in targets and "noisecontact.config" not in targets
    assert imp.private == [("noisecontact.methods", "_m", 1)] and imp.module_aliases["r"] == "noisecontact.sweep.run"
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert len(MODULES) > 40 and "noisecontact.methods.table" in MODULES
