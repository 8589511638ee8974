"""The architecture as an import graph, built from the sources' syntax trees: one-way dependencies between
the packages (``elastowear -> wear -> bem``; ``validation`` may use all of them and ``fem_check``;
``fem_check`` imports none of the others; ``bem`` knows nothing of ``wear`` or ``elastowear``) and no
import cycle between modules. Imports under ``if TYPE_CHECKING:`` are annotations only and are left out;
imports inside functions count for the package rule (they are dependencies) but not for cycles (they run
after every module has finished importing)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("bem", "wear", "elastowear", "fem_check", "validation")
#: Package -> the project packages it may import.
ALLOWED = {
    "bem": {"bem"},
    "wear": {"wear", "bem"},
    "elastowear": {"elastowear", "wear", "bem", "fem_check", "validation"},
    "fem_check": {"fem_check"},
    "validation": {"validation", "elastowear", "wear", "bem", "fem_check"},
}
#: The command line is the one composition point: it alone may reach fem_check and validation (lazily).
COMPOSITION = {"elastowear.cli"}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _imports(tree: ast.Module, module: str, is_package: bool) -> tuple[set[str], set[str]]:
    """(top-level imports, all imports) of a module, as absolute module names of this project."""
    top: set[str] = set()
    every: set[str] = set()

    def names(node: ast.AST) -> list[str]:
        if isinstance(node, ast.Import):
            return [a.name for a in node.names]
        assert isinstance(node, ast.ImportFrom)
        if node.level:
            base = module.split(".")
            base = base[: len(base) - node.level + (1 if is_package else 0)]
            prefix = ".".join(base + ([node.module] if node.module else []))
        else:
            prefix = node.module or ""
        # "from pkg import sub" may name a submodule: then the dependency is the submodule (the package is
        # being imported already); otherwise the names are attributes of the module ``prefix``
        subs = [f"{prefix}.{a.name}" for a in node.names if f"{prefix}.{a.name}" in MODULES]
        return subs if subs else [prefix]

    def visit(node: ast.AST, at_top: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                for orelse in child.orelse:
                    visit(orelse, at_top)
                continue
            if isinstance(child, ast.Import | ast.ImportFrom):
                found = [n for n in names(child) if n.split(".")[0] in PACKAGES]
                every.update(found)
                if at_top:
                    top.update(found)
            inner = at_top and not isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
            visit(child, inner)

    visit(tree, True)
    return top, every


MODULES = {_module_name(p) for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")}


def _graph() -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    files = [p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")]
    mods = {_module_name(p): p for p in files}
    top, every = {}, {}
    for name, path in mods.items():
        t, e = _imports(ast.parse(path.read_text()), name, path.name == "__init__.py")
        top[name] = {m for m in t if m in mods and m != name}
        every[name] = {m for m in e if m in mods and m != name}
    return top, every


def test_packages_depend_one_way():
    _, every = _graph()
    bad = []
    for mod, deps in every.items():
        pkg = mod.split(".")[0]
        for dep in deps:
            other = dep.split(".")[0]
            if other not in ALLOWED[pkg]:
                bad.append(f"{mod} imports {dep}")
            elif pkg == "elastowear" and other in {"fem_check", "validation"} and mod not in COMPOSITION:
                bad.append(f"{mod} imports {dep} (only {sorted(COMPOSITION)} composes them)")
    assert not bad, "\n".join(sorted(bad))


def test_no_import_cycle():
    top, _ = _graph()
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def dfs(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(top[m]):
            if state.get(d) == 1:
                cycles.append(stack[stack.index(d):] + [d])
            elif d not in state:
                dfs(d)
        stack.pop()
        state[m] = 2

    for m in sorted(top):
        if m not in state:
            dfs(m)
    # a package's __init__ importing its own submodules is not a cycle of design: drop init -> child edges
    real = [c for c in cycles if not all(b.startswith(a + ".") for a, b in zip(c, c[1:], strict=False))]
    assert not real, "\n".join(" -> ".join(c) for c in real)


def test_the_graph_sees_real_imports():
    """Guards the checks above against an empty graph (a wrong root or a parser that finds nothing)."""
    top, every = _graph()
    assert "bem.solver.active_set" in top["bem.solver.contact"]
    assert "bem.plan.regions" in every["elastowear.scene.model"] | every["elastowear.scene.base"]
    assert len(top) > 60


def test_no_module_over_600_lines():
    long = {str(p.relative_to(ROOT)): n for pkg in ("bem", "wear", "elastowear", "fem_check")
            for p in (ROOT / pkg).rglob("*.py") if (n := len(p.read_text().splitlines())) > 600}
    assert not long, long
