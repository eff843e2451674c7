"""The layout a newcomer relies on (STYLE.md, issue #28): no import circles, nothing loose at the package top,
no services module over 400 lines, and the stage registry as the one source of the stages' names."""

from __future__ import annotations

import sys
from pathlib import Path

import grimp

import anatomocap
from anatomocap.api.schemas.jobs import ProcessIn
from anatomocap.services.stages import registry

PACKAGE = Path(anatomocap.__file__).parent


def import_circles(graph: grimp.ImportGraph) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    circles: list[list[str]] = []

    def visit(module: str) -> None:
        index[module] = low[module] = len(index)
        stack.append(module)
        on_stack.add(module)
        for imported in graph.find_modules_directly_imported_by(module):
            if imported not in index:
                visit(imported)
                low[module] = min(low[module], low[imported])
            elif imported in on_stack:
                low[module] = min(low[module], index[imported])
        if low[module] == index[module]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == module:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10_000))
    try:
        for module in sorted(graph.modules):
            if module not in index:
                visit(module)
    finally:
        sys.setrecursionlimit(limit)
    return circles


def test_import_circles_are_found():
    """The finder itself: a graph with a circle of three modules and a tail reports exactly that circle."""
    graph = grimp.ImportGraph()
    for importer, imported in (("a", "b"), ("b", "c"), ("c", "a"), ("c", "d")):
        graph.add_import(importer=importer, imported=imported)
    assert import_circles(graph) == [["a", "b", "c"]]


def test_no_import_circles():
    """No module imports itself through others, function-level imports included."""
    graph = grimp.build_graph("anatomocap", "anatomocap_workers", cache_dir=None)
    assert import_circles(graph) == []


def test_nothing_loose_at_the_package_top():
    """Every module belongs to the package of its layer (pipeline/, cli/, services/, …)."""
    loose = {p.name for p in PACKAGE.glob("*.py")}
    assert loose <= {"__init__.py", "__main__.py", "settings.py"}


def test_no_services_module_over_400_lines():
    lengths = {str(p.relative_to(PACKAGE)): len(p.read_text(encoding="utf-8").splitlines())
               for p in (PACKAGE / "services").rglob("*.py")}
    assert {name: n for name, n in lengths.items() if n > 400} == {}


def test_the_registry_is_the_source_of_the_stage_names():
    """The API's stage enum and default stages are the registry's, in its order; each stage is declared once,
    in the module named after it, and requires only stages before it."""
    schema = ProcessIn.model_json_schema()
    assert tuple(schema["properties"]["stages"]["items"]["enum"]) == registry.STAGES
    assert tuple(ProcessIn().stages) == registry.DEFAULT_STAGES
    for position, (name, stage) in enumerate(registry.REGISTRY.items()):
        assert stage.name == name
        assert (PACKAGE / "services" / "stages" / f"{name}.py").is_file()
        assert set(stage.requires) <= set(registry.STAGES[:position])
