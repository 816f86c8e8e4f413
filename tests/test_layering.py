"""Layering: which packages may import which, read from the source with ``ast``.

Every ``import`` statement counts, also those inside functions (lazy imports), and imports are
followed transitively through marsbullet's own modules — without importing anything.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "marsbullet"


def _module_file(name: str) -> Path | None:
    rel = Path(*name.split("."))
    for candidate in (PACKAGE.parent / rel / "__init__.py", PACKAGE.parent / f"{rel}.py"):
        if candidate.is_file():
            return candidate
    return None


def _package_of(name: str, path: Path) -> str:
    return name if path.name == "__init__.py" else name.rpartition(".")[0]


@cache
def direct_imports(name: str) -> frozenset[str]:
    """Modules ``name`` imports (absolute names; ``from a import b`` gives ``a`` and ``a.b``)."""
    path = _module_file(name)
    if path is None:
        return frozenset()
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = _package_of(name, path).split(".")
                parts = parts[: len(parts) - node.level + 1]
                base = ".".join([*parts, base] if base else parts)
            out.add(base)
            out.update(f"{base}.{alias.name}" for alias in node.names)
    return frozenset(out)


def imports_of(root: str) -> set[str]:
    """Everything the modules of package ``root`` import, transitively through marsbullet."""
    todo = [
        ".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts).removesuffix(".__init__")
        for p in (PACKAGE.parent / Path(*root.split("."))).rglob("*.py")
    ]
    seen: set[str] = set()
    found: set[str] = set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        for dep in direct_imports(name):
            found.add(dep)
            if dep.startswith("marsbullet") and _module_file(dep) is not None:
                # importing a.b.c runs a/__init__ and a/b/__init__ too
                parts = dep.split(".")
                todo.extend(".".join(parts[:k]) for k in range(2, len(parts) + 1))
    return found


def _hits(found: set[str], forbidden: tuple[str, ...]) -> list[str]:
    return sorted(d for d in found if any(d == f or d.startswith(f + ".") for f in forbidden))


@pytest.mark.parametrize(
    "root, forbidden",
    [
        (
            "marsbullet.brain",
            (
                "pybullet",
                "marsbullet.bodies",
                "marsbullet.missions",
                "marsbullet.report",
                "marsbullet.studies",
            ),
        ),
        ("marsbullet.report", ("marsbullet.missions", "marsbullet.bodies", "marsbullet.studies")),
        # the shared terrain layer serves both bodies: it depends on neither
        ("marsbullet.terrain", ("pybullet", "marsbullet.bodies", "marsbullet.brain")),
        # the learning environments sit on top: the simulation never needs their extra
        *(
            (root, ("marsbullet.envs", "pettingzoo", "gymnasium"))
            for root in (
                "marsbullet.core",
                "marsbullet.terrain",
                "marsbullet.brain",
                "marsbullet.episode",
                "marsbullet.bodies",
                "marsbullet.missions",
                "marsbullet.sweep",
                "marsbullet.report",
                "marsbullet.cli",
            )
        ),
    ],
)
def test_package_does_not_import(root, forbidden):
    assert _hits(imports_of(root), forbidden) == []


def test_the_walk_sees_lazy_and_transitive_imports():
    # missions.exploration imports PyBullet only inside a function, through bodies.physics
    found = imports_of("marsbullet.missions")
    assert "pybullet" in found and "marsbullet.bodies.physics.world" in found


def test_envs_wrap_a_missions_prepared_run_and_build_no_body_themselves():
    # direct imports only: through the missions an env does reach the bodies
    for path in (PACKAGE / "envs").glob("*.py"):
        name = f"marsbullet.envs.{path.stem}".removesuffix(".__init__")
        assert _hits(set(direct_imports(name)), ("pybullet", "marsbullet.bodies")) == [], name


def _module_graph() -> dict[str, set[str]]:
    """Module -> the marsbullet modules it imports (lazy and TYPE_CHECKING imports too). A
    module importing its own package's ``__init__`` is not an edge: running a submodule runs
    its package first anyway."""
    names = [
        ".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts).removesuffix(".__init__")
        for p in PACKAGE.rglob("*.py")
    ]
    graph: dict[str, set[str]] = {}
    for name in names:
        deps = set()
        for dep in direct_imports(name):
            path = _module_file(dep) if dep.startswith("marsbullet") else None
            if path is None or dep == name:
                continue
            if path.name == "__init__.py" and name.startswith(dep + "."):
                continue
            deps.add(dep)
        graph[name] = deps
    return graph


def import_circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                part.append(w)
                if w == v:
                    break
            if len(part) > 1:
                out.append(sorted(part))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_circles_in_the_package():
    assert import_circles(_module_graph()) == []


def test_the_circle_finder_finds_a_circle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert import_circles(graph) == [["a", "b", "c"]]
    assert import_circles({"a": {"b"}, "b": set()}) == []
