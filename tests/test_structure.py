"""The package's shape: modules under 500 lines, no import circle, the stages never import the glue."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "langcompo"
STAGES = ("sim", "segment", "scene", "motion")
ABOVE_STAGES = ("pipeline", "evaluate", "trial", "shell")


def modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        name = ".".join(("langcompo", *path.relative_to(PACKAGE).with_suffix("").parts))
        out[name.removesuffix(".__init__")] = path
    return out


def imports(path: Path, known: dict[str, Path]) -> set[str]:
    """The langcompo modules ``path`` imports, lazily or not, outside ``if TYPE_CHECKING:`` blocks."""
    tree = ast.parse(path.read_text())
    guarded = [node for node in ast.walk(tree)
               if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)]
    skip = {id(n) for node in guarded for n in ast.walk(node)}
    found = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("langcompo"):
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                found.add(sub if sub in known else node.module)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("langcompo")}
    return {m for m in found if m in known}


def test_no_module_is_over_500_lines():
    long = {name: n for name, path in modules().items() if (n := len(path.read_text().splitlines())) > 500}
    assert long == {}


def test_no_import_circle_among_the_modules():
    known = modules()
    graph = {name: imports(path, known) - {name} for name, path in known.items()}
    # a package's __init__ re-exports its modules: the edge module -> own package is not a circle
    graph = {name: {d for d in deps if not name.startswith(d + ".")} for name, deps in graph.items()}
    state: dict[str, int] = {}
    circles = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for dep in graph[node]:
            if state.get(dep) == 1:
                circles.append([*stack[stack.index(dep):], dep])
            elif dep not in state:
                visit(dep, stack)
        stack.pop()
        state[node] = 2

    for node in graph:
        if node not in state:
            visit(node, [])
    assert circles == []


def test_the_stages_never_import_the_glue():
    known = modules()
    bad = {name: sorted(d for d in imports(path, known) if d.split(".")[1] in ABOVE_STAGES)
           for name, path in known.items() if name.split(".")[1:2] and name.split(".")[1] in STAGES}
    assert {k: v for k, v in bad.items() if v} == {}


def test_the_datasets_need_no_simulator():
    """``langcompo.data`` reads and writes demonstrations without ManiSkill, SAPIEN or torch."""
    import subprocess
    import sys

    code = ("import sys, langcompo.data.dataset; "
            "print(sorted(m for m in ('mani_skill', 'sapien', 'torch', 'gymnasium') if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert loaded.stdout.strip() == "[]"
