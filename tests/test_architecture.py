"""The package's import graph has no cycle (imports inside functions count)
and the code and its docs refer only to files inside the repository."""

import ast
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "python" / "granstab"


def module_name(path: pathlib.Path, package: pathlib.Path = PACKAGE) -> str:
    parts = path.relative_to(package.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph(package: pathlib.Path = PACKAGE) -> dict[str, set[str]]:
    """Module -> the modules of `package` it imports anywhere in its body.
    `from P import name` is an import of the submodule P.name when there is
    one (compiled ones, known by their .pyi stub, included), else of P
    itself: its __init__ must have run to define `name`. Edges to a
    module's own ancestor packages count (`from .. import x` inside the
    package needs the package's __init__ to have got that far: a cycle)."""
    modules = {module_name(p, package): p for p in package.rglob("*.py")}
    known = set(modules) | {module_name(p, package) for p in package.rglob("*.pyi")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        home = name if path.name == "__init__.py" else name.rpartition(".")[0]
        targets: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = home.split(".")[: len(home.split(".")) - node.level + 1]
                    source = ".".join(base + ([node.module] if node.module else []))
                else:
                    source = node.module or ""
                subs = {f"{source}.{a.name}" for a in node.names}
                targets.update(subs & known)
                if subs - known:
                    targets.add(source)
        graph[name] = {t for t in targets if t in modules and t != name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt) :], nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_the_checker_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_the_graph_sees_a_cycle_through_the_package_init(tmp_path):
    """A submodule that reads a name from its own package's __init__ (which
    imports that submodule) is a cycle; reading a sibling module through
    `from . import sibling`, a compiled one included, is not."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from .sub import run\nfrom ._native import f\n__version__ = '1'\n")
    (pkg / "_native.pyi").write_text("def f() -> None: ...\n")
    (pkg / "sub" / "__init__.py").write_text("from .run import run\n")
    (pkg / "sub" / "run.py").write_text("from .. import _native\nrun = 1\n")
    (pkg / "helper.py").write_text("x = 1\n")
    assert find_cycle(import_graph(pkg)) is None
    (pkg / "sub" / "run.py").write_text("from .. import _native\nfrom .. import __version__\nrun = 1\n")
    assert find_cycle(import_graph(pkg)) == ["pkg", "pkg.sub.run", "pkg"]
    (pkg / "sub" / "run.py").write_text("def later():\n    from pkg import __version__\n")
    assert find_cycle(import_graph(pkg)) == ["pkg", "pkg.sub.run", "pkg"]


def test_no_import_cycle():
    graph = import_graph()
    assert graph.get("granstab.aqs.run"), "the graph must see the package's imports"
    cycle = find_cycle(graph)
    assert cycle is None, " -> ".join(cycle or [])


def test_no_reference_outside_the_repository():
    """Code, docs and help cite docs/ pages, never a SPEC file or a machine path."""
    pattern = re.compile(r"SPEC(\.md| ?§)|/work/|\.\./shared")
    files = [*PACKAGE.rglob("*.py"), *(ROOT / "docs").glob("*.md"), ROOT / "README.md", *(ROOT / "rust").rglob("*.rs")]
    offenders = [
        f"{p.relative_to(ROOT)}:{i}"
        for p in files
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if pattern.search(line)
    ]
    assert not offenders, offenders


def documented_modules(text: str) -> dict[str, list[str]]:
    """Package -> the modules the tables of docs/architecture.md's Python
    section list for it: the first table is granstab's, each `### `pkg``
    heading starts the table of granstab.pkg."""
    section = text.split("## The Python package (`python/granstab`)", 1)[1].split("\n## ", 1)[0]
    tables: dict[str, list[str]] = {}
    package = "granstab"
    for line in section.splitlines():
        if heading := re.match(r"^### `([\w.]+)`", line):
            package = heading.group(1)
        elif row := re.match(r"^\| `(\w+)` \| (.+) \|$", line):
            assert row.group(2).strip(), f"{package}.{row.group(1)}: no job named"
            tables.setdefault(package, []).append(row.group(1))
    return tables


def actual_modules(package: pathlib.Path = PACKAGE) -> dict[str, list[str]]:
    """Package -> the modules and subpackages directly inside it."""
    out = {}
    for init in sorted(package.rglob("__init__.py")):
        here = init.parent
        name = module_name(init, package)
        out[name] = sorted(
            [p.stem for p in here.glob("*.py") if p.stem != "__init__"]
            + [d.name for d in here.iterdir() if (d / "__init__.py").exists()]
        )
    return out


def test_the_module_tables_of_the_docs_check_what_they_list():
    text = "## The Python package (`python/granstab`)\n| `a` | job a |\n### `granstab.p`\n| `b` | job b |\n"
    assert documented_modules(text) == {"granstab": ["a"], "granstab.p": ["b"]}


def test_docs_name_the_job_of_every_module_once():
    """docs/architecture.md lists every module of every package, each once,
    with its job in one line, and no module that is not there."""
    documented = documented_modules((ROOT / "docs" / "architecture.md").read_text())
    for package, modules in documented.items():
        assert len(modules) == len(set(modules)), f"{package}: listed twice: {modules}"
    assert {p: sorted(m) for p, m in documented.items()} == actual_modules()
