"""The joint table sits outside every import circle: it is data every other part reads, so nothing it
imports (at the top of a module, or inside its own functions, where it finds the sections' owners)
may import it back. Read from the sources with :mod:`ast`, so that no import order hides a circle."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "devlearn"


def modules() -> dict[str, Path]:
    out = {}
    for f in PACKAGE.rglob("*.py"):
        parts = list(f.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def _is_type_checking(node: ast.AST) -> bool:
    return isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING"


def top_level_imports(tree: ast.Module) -> list[ast.Import | ast.ImportFrom]:
    """The imports run when the module is imported: its body's, those of its try/if blocks, not
    those under ``if TYPE_CHECKING:`` nor inside functions and classes."""
    found: list[ast.Import | ast.ImportFrom] = []

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                found.append(node)
            elif isinstance(node, ast.If) and not _is_type_checking(node):
                visit(node.body)
                visit(node.orelse)
            elif isinstance(node, ast.Try):
                visit(node.body)
                for h in node.handlers:
                    visit(h.body)
                visit(node.orelse)
                visit(node.finalbody)

    visit(tree.body)
    return found


def targets(module: str, path: Path, node: ast.Import | ast.ImportFrom, known: dict[str, Path]) -> set[str]:
    """The devlearn modules an import statement runs: the named module, each package above it that
    is not already being imported (the importer's own packages), and a submodule named in a ``from``."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        if node.level:
            base = package.split(".")[: len(package.split(".")) - node.level + 1]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        names = [f"{target}.{a.name}" if f"{target}.{a.name}" in known else target for a in node.names]
    out = set()
    for name in names:
        parts = name.split(".")
        for k in range(1, len(parts) + 1):
            q = ".".join(parts[:k])
            if q in known and q != module and not (module + ".").startswith(q + "."):
                out.add(q)
    return out


def import_graph(all_imports_of: str = "devlearn.joints") -> dict[str, set[str]]:
    """Each module's top-level imports; every import of ``all_imports_of``, its functions' included."""
    known = modules()
    graph = {}
    for m, f in known.items():
        tree = ast.parse(f.read_text())
        nodes = ([n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))]
                 if m == all_imports_of else top_level_imports(tree))
        graph[m] = set().union(*(targets(m, f, n, known) for n in nodes))
    return graph


def path_back(graph: dict[str, set[str]], start: str) -> list[str] | None:
    """A chain of imports from ``start`` back to it, None when there is none."""
    seen, stack = set(), [(start, [start])]
    while stack:
        node, chain = stack.pop()
        for nxt in sorted(graph[node]):
            if nxt == start:
                return [*chain, start]
            if nxt not in seen:
                seen.add(nxt)
                stack.append((nxt, [*chain, nxt]))
    return None


def test_nothing_the_joint_table_imports_imports_it_back():
    graph = import_graph()
    assert graph["devlearn.joints"], "the graph reads joints.py's imports"  # it finds the registry, the options
    assert path_back(graph, "devlearn.joints") is None, " -> ".join(path_back(graph, "devlearn.joints") or [])


def test_the_motor_space_imports_no_primitive():
    """The layout finds its default primitive by name: the maturational constraint owes nothing to
    the CPG (its period range is the CPG's option), and the primitives import the table, not it."""
    graph = import_graph()
    assert not {m for m in graph["devlearn.maturation"] if m.startswith("devlearn.primitives")}


def test_the_graph_sees_a_circle_where_there_is_one(tmp_path):
    """The check can fail: two modules importing each other at top level are found."""
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert path_back(graph, "a") == ["a", "b", "c", "a"] and path_back(graph, "d") is None
