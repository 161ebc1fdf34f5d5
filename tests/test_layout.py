"""The house's imports run downhill (docs/machines.md, "The house"): the foundation (parameters, tables,
trajectories, figures, the generic closed-chain loader) imports no machine and no capability; the
machines' rooms import the foundation and each other, never a capability above them; nothing but the
CLI imports the CLI. Read from the source by ``ast`` (every import, also those inside functions), so
a lazy import that climbs is caught too."""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "src" / "motionbase"

FOUNDATION = {"params", "tables", "trajectory", "figures", "pinocchio_model", "jit"}
CAPABILITIES = {"cueing", "control", "live", "identification", "sweep", "cli", "guard", "viz",
                "compare_machines", "study", "bench", "sizing", "workspace"}


def _module(path: Path) -> list[str]:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def _imports(path: Path, skip_functions: frozenset[str] = frozenset()) -> list[tuple[int, str]]:
    """``(line, absolute module)`` of every import in ``path``, outside the functions named in
    ``skip_functions``."""
    tree = ast.parse(path.read_text(), str(path))
    here = _module(path)
    package = here if path.name == "__init__.py" else here[:-1]
    out = []

    def visit(node):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef) and child.name in skip_functions:
                continue
            if isinstance(child, ast.Import):
                out.extend((child.lineno, a.name) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package[: len(package) - (child.level - 1)]
                    mod = ".".join(base + ([child.module] if child.module else []))
                else:
                    mod = child.module or ""
                out.append((child.lineno, mod))
                if not child.module:   # from . import x: x may be a module
                    out.extend((child.lineno, f"{mod}.{a.name}") for a in child.names)
            visit(child)

    visit(tree)
    return out


def _top(mod: str) -> str | None:
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "motionbase" else None


def test_the_foundation_imports_no_machine_and_no_capability():
    bad = []
    for name in sorted(FOUNDATION):
        path = PKG / f"{name}.py"
        # pinocchio_model's __getattr__ keeps the old name MotionBaseModel importable, lazily
        for line, mod in _imports(path, frozenset({"__getattr__"})):
            if _top(mod) in CAPABILITIES | {"machines"}:
                bad.append(f"{path.name}:{line} imports {mod}")
    assert not bad, "\n".join(bad)


def test_the_machines_rooms_import_no_capability():
    files = sorted((PKG / "machines").rglob("*.py"))
    assert len(files) > 20   # both rooms and the shared pieces are read
    bad = [f"{p.relative_to(PKG)}:{line} imports {mod}" for p in files for line, mod in _imports(p)
           if _top(mod) in CAPABILITIES]
    assert not bad, "\n".join(bad)


def test_only_the_cli_imports_the_cli():
    bad = [f"{p.relative_to(PKG)}:{line} imports {mod}" for p in sorted(PKG.rglob("*.py"))
           if "cli" not in p.relative_to(PKG).parts and p.name != "__main__.py"
           for line, mod in _imports(p) if _top(mod) == "cli"]
    assert not bad, "\n".join(bad)


def test_the_checker_sees_a_climbing_import(tmp_path):
    """The reader resolves relative imports: a room that imports a capability is caught."""
    room = tmp_path / "motionbase" / "machines" / "room"
    room.mkdir(parents=True)
    p = room / "bad.py"
    p.write_text("def f():\n    from ...cueing import washout\n    from .. import ups\n")
    global PKG
    saved, PKG = PKG, tmp_path / "motionbase"
    try:
        mods = [m for _, m in _imports(p)]
    finally:
        PKG = saved
    assert "motionbase.cueing" in mods and "motionbase.machines.ups" in mods
    assert _top("motionbase.cueing") in CAPABILITIES


def _graph(root: Path) -> dict[str, set[str]]:
    """Module -> the package's modules it imports (every import, those inside functions too; ``from
    pkg import name`` counts ``pkg.name`` when that is a module, else ``pkg``)."""
    files = {".".join(_module(p)): p for p in sorted(root.rglob("*.py"))}
    edges: dict[str, set[str]] = {m: set() for m in files}
    for mod, path in files.items():
        found = _imports(path)
        # "from . import x" names the package and the module x: the edge is to x
        found = [(line, m) for line, m in found
                 if not any(l2 == line and m2.startswith(m + ".") for l2, m2 in found)]
        for _, target in found:
            while target and target not in files:   # a name inside a module: the module
                target = target.rpartition(".")[0]
            if target and target != mod:
                edges[mod].add(target)
    return edges


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v, counter=[0]):  # noqa: B006 - a counter shared by the recursion
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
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

    import sys

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10_000))
    try:
        for v in edges:
            if v not in index:
                visit(v)
    finally:
        sys.setrecursionlimit(limit)
    return out


def test_no_import_circle():
    """No module of the package reaches itself through imports (a lazy one inside a function counts:
    it is a circle all the same when it runs)."""
    cycles = _cycles(_graph(PKG))
    assert not cycles, "\n".join(" -> ".join(c) for c in cycles)


def test_the_circle_finder_sees_a_circle(tmp_path):
    """A circle of three modules, one import lazy, is found (the finder is not blind)."""
    pkg = tmp_path / "motionbase"
    (pkg / "a").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a" / "__init__.py").write_text("")
    (pkg / "a" / "x.py").write_text("from . import y\n")
    (pkg / "a" / "y.py").write_text("from ..z import thing\n")
    (pkg / "z.py").write_text("def thing():\n    from .a.x import name\n")
    global PKG
    saved, PKG = PKG, pkg
    try:
        cycles = _cycles(_graph(pkg))
    finally:
        PKG = saved
    assert cycles == [["motionbase.a.x", "motionbase.a.y", "motionbase.z"]]


# ---------------------------------------------------------------------------
# capabilities ask the machine: no machine's name, no room import, no proxy above machines/
# ---------------------------------------------------------------------------
ROOM_NAMES = ("rph3", "stewart6", "rotary6")

#: modules that may name a machine: the top-level compatibility names of the paper's machine, the
#: paper's own study and the per-machine benchmarks
EXEMPT = {"motionbase", "motionbase.noc", "motionbase.fast", "motionbase.kinematics", "motionbase.urdf",
          "motionbase.mjcf", "motionbase.study", "motionbase.cli.study", "motionbase.bench.stewart6",
          "motionbase.bench.dynamics", "motionbase.pinocchio_model"}


def _name_tests(path: Path) -> list[str]:
    """What in ``path`` tells machines apart: a string constant that is a machine's name, a comparison
    with ``n_dof`` or ``.name`` of a machine (a proxy), the name ``machine_name``, an import of a room
    (``motionbase.machines.<room>``)."""
    tree = ast.parse(path.read_text(), str(path))
    out = []
    for line, mod in _imports(path):
        parts = mod.split(".")
        if parts[:2] == ["motionbase", "machines"] and len(parts) > 2 and parts[2] in ROOM_NAMES:
            out.append(f"{line}: imports {mod}")
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in ROOM_NAMES:
            out.append(f"{node.lineno}: the literal {node.value!r}")
        elif isinstance(node, ast.Name) and node.id == "machine_name":
            out.append(f"{node.lineno}: machine_name")
        elif isinstance(node, ast.alias) and node.name == "machine_name":
            out.append(f"{getattr(node, 'lineno', 0)}: imports machine_name")
        elif isinstance(node, ast.Compare):
            sides = [node.left, *node.comparators]
            if any(isinstance(s, ast.Attribute) and s.attr == "n_dof" for s in sides) and any(
                    isinstance(s, ast.Constant) and isinstance(s.value, int) for s in sides):
                out.append(f"{node.lineno}: n_dof compared with a number")
    return out


#: modules not yet converted, with the number of name tests each may still have (none today: every
#: capability asks the machine; a module that must wait for a conversion is listed here with its count)
PENDING: dict[str, int] = {}


def _above_machines() -> dict[str, Path]:
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        mod = ".".join(_module(p))
        top = _top(mod)
        if top in ("machines",) or top in FOUNDATION or mod in EXEMPT:
            continue
        out[mod] = p
    return out


def test_no_capability_tells_machines_apart():
    """Above ``machines/`` (the CLI included) nothing names a machine, tests its name, uses a proxy such
    as ``n_dof == 3`` or imports one machine's room: it asks the machine (its model, its limits, its
    parts, :func:`motionbase.machines.part`). Modules still :data:`PENDING` may keep at most their
    recorded count."""
    bad, over = [], []
    for mod, p in _above_machines().items():
        found = _name_tests(p)
        allowed = PENDING.get(mod, 0)
        if len(found) > allowed:
            listed = "\n    ".join(found)
            (over if allowed else bad).append(f"{mod} ({len(found)} > {allowed}):\n    {listed}")
    assert not bad and not over, "\n".join(bad + over)
    stale = [m for m in PENDING if m not in _above_machines()]
    assert not stale, f"PENDING names modules that are gone: {stale}"


def test_the_name_rule_sees_a_name_test(tmp_path):
    """Mutation check: each kind of name test put into a module is found."""
    global PKG
    (tmp_path / "motionbase").mkdir()
    p = tmp_path / "motionbase" / "m.py"
    saved, PKG = PKG, tmp_path / "motionbase"
    try:
        _mutations(p)
    finally:
        PKG = saved


def _mutations(p: Path) -> None:
    for src in ('def f(m):\n    return m.name == "stewart6"\n',
                "def f(plant):\n    return 1 if plant.n_dof == 3 else 2\n",
                "from motionbase.machines import machine_name\n",
                "def f():\n    from motionbase.machines.rph3 import noc\n"):
        p.write_text(src)
        assert _name_tests(p), src
    p.write_text('def f(m):\n    """Works on rph3 and stewart6 alike."""\n    return m.part("plan")\n')
    assert not _name_tests(p)
