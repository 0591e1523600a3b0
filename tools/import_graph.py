"""The import graph of ``rfggd_cli``: every import statement (module level or inside a function)
between its modules, the import cycles, and the imports that climb the layer table.

    python tools/import_graph.py            # summary: modules, edges, lazy imports, cycles, climbs
    python tools/import_graph.py --edges    # also every edge, ``importer -> imported (line, kind)``
    python tools/import_graph.py --root ../other-checkout --contract tools/layers-13e0b2e.toml
                                            # another checkout, against another layer table

The layer table is read from the import-linter ``layers`` contract in ``pyproject.toml`` (the
first one whose ``containers`` is ``rfggd_cli``), so the script and CI check the same layering.
An import is *upward* when it goes from a lower layer to a higher one; the declared seams are the
contract's ``ignore_imports``. Cycles are the strongly connected components of the graph of
modules (an import of ``a.b.c`` also counts as importing the package ``a.b`` it lives in only
when the package's ``__init__`` runs code of ours, i.e. always: Python runs it).
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]  # the checkout analysed (--root)
PACKAGE = "rfggd_cli"
TREES = (PACKAGE, "bench")  # the package and the benchmarks that import it


@dataclass(frozen=True)
class Edge:
    importer: str
    imported: str
    line: int
    lazy: bool  # inside a function (or a TYPE_CHECKING block: then ``typing`` is True)
    typing: bool


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for tree in TREES for p in sorted((ROOT / tree).rglob("*.py"))}


def _resolve(name: str, known: dict[str, Path]) -> str | None:
    """The longest prefix of ``name`` that is one of our modules."""
    parts = name.split(".")
    while parts:
        candidate = ".".join(parts)
        if candidate in known:
            return candidate
        parts.pop()
    return None


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def edges_of(name: str, path: Path, known: dict[str, Path]) -> list[Edge]:
    tree = ast.parse(path.read_text(), str(path))
    is_package = path.name == "__init__.py"
    found: list[Edge] = []

    def targets(node: ast.Import | ast.ImportFrom) -> list[str]:
        if isinstance(node, ast.Import):
            return [alias.name for alias in node.names]
        base = node.module or ""
        if node.level:
            pkg = name.split(".") if is_package else name.split(".")[:-1]
            pkg = pkg[: len(pkg) - (node.level - 1)]
            base = ".".join([*pkg, base] if base else pkg)
        # ``from a.b import c`` imports the module a.b.c when there is one, else a.b
        return [f"{base}.{alias.name}" for alias in node.names] or [base]

    def visit(node: ast.AST, lazy: bool, typing: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                for target in targets(child):
                    resolved = _resolve(target, known)
                    if resolved is not None and resolved != name:
                        found.append(Edge(name, resolved, child.lineno, lazy, typing))
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                visit(child, True, typing)
            elif isinstance(child, ast.If) and _is_type_checking(child):
                visit(child, lazy, True)
            else:
                visit(child, lazy, typing)

    visit(tree, False, False)
    return found


def graph() -> tuple[dict[str, Path], list[Edge]]:
    known = modules()
    edges = [e for name, path in known.items() for e in edges_of(name, path, known)]
    return known, edges


def strongly_connected(nodes: list[str], adj: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's algorithm, iteratively; components of more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in nodes:
        if root in index:
            continue
        work = [(root, iter(sorted(adj[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, it = work[-1]
            for nxt in it:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(adj[nxt]))))
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        top = stack.pop()
                        on_stack.discard(top)
                        comp.append(top)
                        if top == node:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def _is_ancestor_package(a: str, b: str) -> bool:
    """``a`` is a package that contains ``b`` (importing ``b`` runs ``a/__init__``)."""
    return b.startswith(a + ".")


def cycles(known: dict[str, Path], edges: list[Edge], packages: bool = True) -> list[list[str]]:
    """Import cycles among modules, counting lazy imports too (a function-level import hides a
    cycle, it does not remove it) but not ``TYPE_CHECKING`` ones. Importing ``a.b.c`` runs the
    ``__init__`` of ``a`` and ``a.b`` first, so it counts as importing those packages as well
    (except the importer's own packages, which are already being imported)."""
    adj: dict[str, set[str]] = defaultdict(set)
    for e in edges:
        if e.typing:
            continue
        adj[e.importer].add(e.imported)
        if not packages:
            continue
        parts = e.imported.split(".")
        for i in range(1, len(parts)):
            package = ".".join(parts[:i])
            if package in known and not _is_ancestor_package(package, e.importer):
                adj[e.importer].add(package)
    for name in known:
        adj.setdefault(name, set())
    return strongly_connected(sorted(known), adj)


def layer_contract(path: Path | None = None) -> tuple[list[list[str]], set[tuple[str, str]]]:
    """The layers (top first, each a list of sibling modules) and the declared seams of the
    ``layers`` contract in ``path`` (default: the checkout's pyproject.toml)."""
    data = tomllib.loads((path or ROOT / "pyproject.toml").read_text())
    contracts = data.get("tool", {}).get("importlinter", {}).get("contracts", [])
    for contract in contracts:
        if contract.get("type") == "layers" and PACKAGE in contract.get("containers", [PACKAGE]):
            layers = [
                [part.strip() for part in layer.replace("|", ":").split(":")]
                for layer in contract["layers"]
            ]
            seams = set()
            for rule in contract.get("ignore_imports", []):
                a, b = (part.strip() for part in rule.split("->"))
                seams.add((a, b))
            return layers, seams
    return [], set()


def layer_of(module: str, layers: list[list[str]]) -> int | None:
    """0 is the top layer."""
    rel = module.removeprefix(PACKAGE + ".")
    for depth, siblings in enumerate(layers):
        for sibling in siblings:
            if rel == sibling or rel.startswith(sibling + "."):
                return depth
    return None


def climbs(edges: list[Edge], layers: list[list[str]], seams: set[tuple[str, str]]):
    """Imports from a lower layer to a higher one (one per importing and imported module),
    split into declared seams and the rest."""
    declared, undeclared = [], []
    seen: set[tuple[str, str]] = set()
    for e in edges:
        if e.typing or (e.importer, e.imported) in seen:
            continue
        seen.add((e.importer, e.imported))
        a, b = layer_of(e.importer, layers), layer_of(e.imported, layers)
        if a is None or b is None or b >= a:
            continue
        if any(_matches(e.importer, s) and _matches(e.imported, t) for s, t in seams):
            declared.append(e)
        else:
            undeclared.append(e)
    return declared, undeclared


def _matches(module: str, pattern: str) -> bool:
    if pattern.endswith(".**"):
        base = pattern[:-3]
        return module == base or module.startswith(base + ".")
    return module == pattern


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--edges", action="store_true", help="print every edge")
    parser.add_argument("--root", type=Path, help="the checkout to analyse (default: this one)")
    parser.add_argument("--contract", type=Path, help="a TOML file with the layers contract")
    args = parser.parse_args(argv)
    global ROOT
    if args.root is not None:
        ROOT = args.root.resolve()
    known, edges = graph()
    lazy = [e for e in edges if e.lazy and not e.typing]
    print(f"modules: {len(known)}")
    print(
        f"imported names between them: {len(edges)} ({len(lazy)} inside functions, "
        f"{sum(e.typing for e in edges)} for type checking only), "
        f"{len({(e.importer, e.imported) for e in edges})} importing/imported module pairs"
    )
    for packages in (False, True):
        found = cycles(known, edges, packages)
        how = "counting the package __init__ each import runs" if packages else "module to module"
        print(f"import cycles ({how}): {len(found)}")
        for comp in found:
            print("  " + " <-> ".join(m.removeprefix(PACKAGE + ".") for m in comp))
    layers, seams = layer_contract(args.contract)
    if layers:
        declared, undeclared = climbs(edges, layers, seams)
        print(
            f"upward imports: {len(declared) + len(undeclared)} "
            f"({len(declared)} declared seams, {len(undeclared)} undeclared)"
        )
        for e in declared + undeclared:
            tag = "seam" if e in declared else "UNDECLARED"
            print(f"  {tag}: {e.importer} -> {e.imported} (line {e.line})")
    if args.edges:
        for e in sorted(edges, key=lambda e: (e.importer, e.line)):
            kind = "typing" if e.typing else "lazy" if e.lazy else "top"
            print(f"{e.importer} -> {e.imported} ({e.line}, {kind})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
