"""The packages' import graph: dependencies run one way and nothing imports in a circle.

Read from the source with ``ast`` (nothing is imported), counting every import statement, the ones inside
functions too: a lazy import hides a cycle from the interpreter, not from the design.

- the host package (``fusegrasp``) imports neither the simulator (``fusegrasp_sim``) nor the training
  package (``fusegrasp_models``); the simulator may import the host, the training package both;
- package code imports no test or script module and never edits ``sys.path``;
- there is no cycle among the modules of the three packages;
- every import of a project module names one that exists (an import inside a function fails only when
  it runs: a moved module leaves such imports behind).
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: package name -> its folder; the order is the allowed direction (a package may import those before it)
PACKAGES = {"fusegrasp": ROOT / "host" / "fusegrasp",
            "fusegrasp_sim": ROOT / "tools" / "fusegrasp_sim",
            "fusegrasp_models": ROOT / "models" / "fusegrasp_models"}
ALLOWED = {"fusegrasp": {"fusegrasp"},
           "fusegrasp_sim": {"fusegrasp", "fusegrasp_sim"},
           "fusegrasp_models": {"fusegrasp", "fusegrasp_sim", "fusegrasp_models"}}


def modules() -> dict[str, Path]:
    """Dotted module name -> source file, for every module of the three packages."""
    out = {}
    for pkg, folder in PACKAGES.items():
        for f in sorted(folder.rglob("*.py")):
            parts = list(f.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([pkg, *parts])] = f
    return out


def _resolve(mod: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = mod.split(".") if is_pkg else mod.split(".")[:-1]
    base = base[:len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(mod: str, path: Path, known: dict[str, Path]) -> list[tuple[str, int]]:
    """(imported module, line) for each import in ``path``; ``from X import y`` names X.y when that is a
    module, else X."""
    tree = ast.parse(path.read_text(), str(path))
    is_pkg = path.name == "__init__.py"
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(mod, is_pkg, node)
            subs = [f"{target}.{a.name}" for a in node.names if f"{target}.{a.name}" in known]
            out += [(s, node.lineno) for s in subs] or [(target, node.lineno)]
    return out


def _path_reaches(path: Path) -> list[tuple[str, int]]:
    """``something / "scripts"`` and the like: package code building a path into a folder that is not
    shipped (running a script or reading a test file)."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if (isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div) and isinstance(node.right, ast.Constant)
                and node.right.value in ("scripts", "studies", "tests", "hil_tests")):
            out.append((node.right.value, node.lineno))
    return out


def graph() -> tuple[dict[str, set[str]], list[str]]:
    """The edges among the packages' modules, and the violations of the rules above."""
    known = modules()
    edges: dict[str, set[str]] = {m: set() for m in known}
    bad = []
    for mod, path in known.items():
        pkg = mod.split(".")[0]
        where = path.relative_to(ROOT)
        if "sys.path" in path.read_text():
            bad.append(f"{where}: package code edits sys.path")
        bad += [f"{where}:{line}: package code reaches into {name}/" for name, line in _path_reaches(path)]
        for target, line in imports_of(mod, path, known):
            top = target.split(".")[0]
            if top in PACKAGES and top not in ALLOWED[pkg]:
                bad.append(f"{where}:{line}: {pkg} imports {target}")
            if top in ("tests", "scripts", "studies", "conftest", "hil_tests") or target.startswith("bench_"):
                bad.append(f"{where}:{line}: package code imports {target}")
            if top in PACKAGES and target not in known:    # imports_of names modules only
                bad.append(f"{where}:{line}: imports {target}, which is no module of the project")
            while target and target not in known:     # `import a.b.c` of a non-module attribute: its module
                target = target.rpartition(".")[0]
            if target and target != mod:
                edges[mod].add(target)
    return edges, bad


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]
    for root in edges:
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(edges[w]))))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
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
    return out


def test_every_package_is_found():
    mods = modules()
    for pkg in PACKAGES:
        assert pkg in mods, f"package {pkg} not found at {PACKAGES[pkg]}"


def test_dependencies_run_one_way():
    _, bad = graph()
    assert not bad, "import rules broken:\n" + "\n".join(bad)


def test_no_import_cycles():
    found = cycles(graph()[0])
    assert not found, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in found)


def test_the_checker_sees_a_cycle_and_a_reverse_import(tmp_path, monkeypatch):
    """The checks themselves can fail: a two-module cycle, a host module importing the simulator, and
    package code importing a script are all reported."""
    host, sim = tmp_path / "fusegrasp", tmp_path / "fusegrasp_sim"
    for d in (host, sim):
        d.mkdir()
        (d / "__init__.py").write_text("")
    (host / "a.py").write_text("def f():\n    from . import b\n")
    (host / "b.py").write_text("from .a import f\nimport fusegrasp_sim.x\n")
    (sim / "x.py").write_text("import bench_sar\nfrom pathlib import Path\nP = Path('.') / 'scripts'\n"
                              "def g():\n    from .gone import h\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGES", {"fusegrasp": host, "fusegrasp_sim": sim,
                                                            "fusegrasp_models": tmp_path / "none"})
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    edges, bad = graph()
    assert cycles(edges) == [["fusegrasp.a", "fusegrasp.b"]]
    assert any("fusegrasp imports fusegrasp_sim.x" in b for b in bad)
    assert any("package code imports bench_sar" in b for b in bad)
    assert any("reaches into scripts/" in b for b in bad)
    assert any("imports fusegrasp_sim.gone, which is no module" in b for b in bad)
