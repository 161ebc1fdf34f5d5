"""The house's imports run downhill (docs/machines.md, "The house"): the foundation (parameters, tables,
trajectories, figures, the generic closed-chain loader) imports no machine and no capability; the
machines' rooms import the foundation and each other, never a capability above them; nothing but the
CLI imports the CLI. Read from the source by ``ast`` (every import, also those inside functions), so
a lazy import that climbs is caught too."""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "src" / "motionbase"

FOUNDATION = {"params", "tables", "trajectory", "figures", "pinocchio_model"}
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
