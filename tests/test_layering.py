"""The house by layer: imports run one way, no cycle, no private name outside its package, no oversized module.

Read from the source with `ast` (nothing is imported), over every import statement, the ones inside functions too:
a function-level import cannot hide a cycle or an upward import from these checks. The layer order is the one of
`jaxprop/__init__.py` (docs/package.md draws it):

    _core -> models -> propeller -> analysis -> data -> fitting | sim -> export -> plots -> cli

A package may import from its own layer's package and from any earlier layer, never from a later one; `fitting` and
`sim` share a layer and never import each other. The data kinds live in `data`, below everything that fits, simulates
or exports them; every kind (model or data) is defined and registered in its own layer.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "jaxprop"

LAYERS = {
    "_core": 0,
    "models": 1,
    "propeller": 2,
    "analysis": 3,
    "data": 4,
    "fitting": 5,
    "sim": 5,
    "export": 6,
    "plots": 7,
    "cli": 8,
}
MAX_LINES = 520  # "no file over ~500 lines"
MAX_MODULES = 15  # "no folder of more than ~15 modules"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path) -> list[tuple[str, str, int, bool]]:
    """(imported module, imported name or '', line, inside a function) for every import of a jaxprop module."""
    module = _module_name(path) if path.is_relative_to(PACKAGE) else ""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    tree = ast.parse(path.read_text(), str(path))
    nested = {
        id(n) for f in ast.walk(tree) if isinstance(f, ast.FunctionDef | ast.AsyncFunctionDef) for n in ast.walk(f)
    }
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target == "jaxprop" or target.startswith("jaxprop."):
                for alias in node.names:
                    out.append((target, alias.name, node.lineno, id(node) in nested))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "jaxprop" or alias.name.startswith("jaxprop."):
                    out.append((alias.name, "", node.lineno, id(node) in nested))
    return out


def _library_files() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def _resolve(target: str, name: str, modules: set[str]) -> str:
    """The module an import statement loads: `from a import b` loads `a.b` when that is a module."""
    return f"{target}.{name}" if f"{target}.{name}" in modules else target


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def _graph() -> dict[str, set[str]]:
    modules = {_module_name(p) for p in _library_files()}
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for path in _library_files():
        me = _module_name(path)
        if me == "jaxprop":
            continue  # the top level loads its sub-packages lazily (PEP 562); it is no layer
        for target, name, _, _ in _imports(path):
            dep = _resolve(target, name, modules)
            if dep != me and dep != "jaxprop":
                graph[me].add(dep)
    return graph


def test_every_library_module_is_in_a_layer():
    """Every module below jaxprop/ lives in one of the layers' packages (the top level holds only __init__)."""
    stray = [
        _module_name(p) for p in _library_files() if _module_name(p) != "jaxprop" and _layer(_module_name(p)) is None
    ]
    assert stray == []


def test_imports_run_down_the_layers():
    """No import, at module level or inside a function, reaches a later layer, and fitting and sim never meet."""
    modules = {_module_name(p) for p in _library_files()}
    wrong = []
    for path in _library_files():
        me = _module_name(path)
        mine = _layer(me)
        if mine is None:
            continue
        for target, name, line, _ in _imports(path):
            theirs = _layer(_resolve(target, name, modules))
            if target == "jaxprop" and name == "__version__":
                continue  # the version string, not a layer
            if theirs is None and target == "jaxprop":
                wrong.append(f"{path.relative_to(ROOT)}:{line} imports the top-level jaxprop ({name})")
            elif theirs is not None and (
                LAYERS[theirs] > LAYERS[mine] or (theirs != mine and LAYERS[theirs] == LAYERS[mine])
            ):
                wrong.append(f"{path.relative_to(ROOT)}:{line}: {mine} imports {theirs}")
    assert wrong == []


def test_no_import_cycle():
    """The module graph (every import statement, function-level ones included) has no cycle."""
    graph = _graph()
    state: dict[str, int] = {}
    cycles = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for dep in sorted(graph.get(node, ())):
            if state.get(dep) == 1:
                cycles.append(" -> ".join([*stack[stack.index(dep) :], dep]))
            elif dep not in state:
                visit(dep, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    assert cycles == []


def test_function_level_imports_only_where_start_up_needs_them():
    """Inside the library, imports sit at the top of their module. The command line is the one exception: it
    parses and checks its arguments before loading JAX (a bad flag answers in milliseconds)."""
    nested = [
        f"{p.relative_to(ROOT)}:{line}"
        for p in _library_files()
        for _, _, line, inside in _imports(p)
        if inside and _layer(_module_name(p)) != "cli"
    ]
    assert nested == []


def _private_owners(target: str, name: str, modules: set[str]) -> list[str]:
    """The packages that must hold an importer of `name` from `target`: for each private part of the module loaded
    (`_x`), the package it sits in, and for a private name (`_y`), the package of the module that defines it. In a
    nested package that is the innermost one: `jaxprop.sim.control._loop` and `jaxprop.sim.control._Constant` are
    private to `jaxprop.sim.control`, `jaxprop.sim._vehicle._rates` to `jaxprop.sim` (its sub-packages included)."""
    dep = _resolve(target, name, modules)
    parts = dep.split(".")
    owners = [".".join(parts[:i]) for i, part in enumerate(parts) if part.startswith("_") and part != "__init__"]
    if name.startswith("_") and name != "__version__" and f"{target}.{name}" not in modules:
        owners.append(target.rpartition(".")[0] if target.rpartition(".")[2].startswith("_") else target)
    return owners


def _private_import_allowed(importer: str, target: str, name: str, modules: set[str]) -> bool:
    return all(importer == o or importer.startswith(o + ".") for o in _private_owners(target, name, modules))


@pytest.mark.parametrize("folder", ["jaxprop", "scripts", "benchmarks", "tests"])
def test_no_private_name_outside_its_package(folder):
    """A private module (`_x`) or a private name (`_y`) is imported only from inside the package that holds it (for
    a sub-package such as `jaxprop.sim.control`, from inside that sub-package). Scripts and benchmarks use public
    names only; tests too, but for the plumbing's own unit tests, which import `jaxprop._core` (its public names:
    never a private module inside it, nor a private name)."""
    modules = {_module_name(p) for p in _library_files()}
    wrong = []
    for path in sorted((ROOT / folder).rglob("*.py")):
        me = _module_name(path) if folder == "jaxprop" else ""
        for target, name, line, _ in _imports(path):
            if folder == "tests" and _resolve(target, name, modules) == "jaxprop._core" and not name.startswith("_"):
                continue
            if not _private_import_allowed(me, target, name, modules):
                dep = _resolve(target, name, modules)
                wrong.append(f"{path.relative_to(ROOT)}:{line}: {dep}{'' if dep.endswith(name) else '.' + name}")
    assert wrong == []


def test_private_names_of_a_sub_package_stay_in_it():
    """The rule above on nested packages: a sub-package's private modules and names are its own; the package
    around it may use its public names, and it may use the private names of the package around it."""
    modules = {
        "jaxprop.sim",
        "jaxprop.sim._thruster",
        "jaxprop.sim._vehicle",
        "jaxprop.sim.control",
        "jaxprop.sim.control._loop",
        "jaxprop.sim.control._law",
    }
    allowed = _private_import_allowed
    assert allowed("jaxprop.sim._thruster", "jaxprop.sim.control", "closed_loop_cost", modules)
    assert allowed("jaxprop.sim", "jaxprop.sim.control", "ClosedLoop", modules)
    assert not allowed("jaxprop.sim._thruster", "jaxprop.sim.control._loop", "closed_loop_cost", modules)
    assert not allowed("jaxprop.sim._thruster", "jaxprop.sim.control", "_loop", modules)
    assert not allowed("jaxprop.sim", "jaxprop.sim.control", "_loop", modules)
    assert not allowed("jaxprop.sim._thruster", "jaxprop.sim.control", "_Constant", modules)
    assert not allowed("jaxprop.sim._vehicle", "jaxprop.sim.control._law", "_Constant", modules)
    assert allowed("jaxprop.sim.control._loop", "jaxprop.sim._vehicle", "_rates", modules)
    assert allowed("jaxprop.sim.control._loop", "jaxprop.sim.control._law", "_Constant", modules)
    assert allowed("jaxprop.sim.control", "jaxprop.sim.control._loop", "closed_loop_cost", modules)
    assert not allowed("", "jaxprop.sim.control._loop", "closed_loop_cost", modules)  # a test


def _package_modules() -> set[str]:
    return {_module_name(p) for p in _library_files()}


def _private_attributes(path: Path) -> list[str]:
    """`m._x` where m is a name bound to a jaxprop module (`import jaxprop as jp`, `from jaxprop import data`, `from
    jaxprop.sim import control`), also through a chain (`jp.data._x`, `jp.sim.control._x`)."""
    tree = ast.parse(path.read_text(), str(path))
    aliases: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            aliases |= {a.asname or a.name.split(".")[0] for a in node.names if a.name.split(".")[0] == "jaxprop"}
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "jaxprop" and not node.level:
            # Any module bound by name: a layer (`from jaxprop import data`) or a sub-package (`from jaxprop.sim
            # import control`).
            aliases |= {a.asname or a.name for a in node.names if f"{node.module}.{a.name}" in _package_modules()}

    def rooted(node: ast.expr) -> bool:
        while isinstance(node, ast.Attribute):
            node = node.value
        return isinstance(node, ast.Name) and node.id in aliases

    return [
        f"{path.relative_to(ROOT)}:{node.lineno}: .{node.attr}"
        for node in ast.walk(tree)
        if isinstance(node, ast.Attribute)
        and node.attr.startswith("_")
        and not node.attr.startswith("__")
        and rooted(node.value)
    ]


@pytest.mark.parametrize("folder", ["scripts", "benchmarks", "tests"])
def test_no_private_attribute_of_the_library(folder):
    """Outside the library nothing reaches a private name through a module object either."""
    wrong = [hit for path in sorted((ROOT / folder).rglob("*.py")) for hit in _private_attributes(path)]
    assert wrong == []


def test_module_and_folder_sizes():
    """No module over ~500 lines, no folder of more than ~15 modules (every folder: sub-packages count on their own,
    and their modules do not count in the folder around them)."""
    long = [
        f"{p.relative_to(ROOT)}: {n}" for p in _library_files() if (n := len(p.read_text().splitlines())) > MAX_LINES
    ]
    crowded = {
        str(d.relative_to(ROOT)): n
        for d in [PACKAGE, *[p for p in PACKAGE.rglob("*") if p.is_dir() and p.name != "__pycache__"]]
        if (n := len(list(d.glob("*.py")))) > MAX_MODULES
    }
    assert long == [] and crowded == {}


def _packages() -> list[Path]:
    """Every package folder below jaxprop/ (layers and their sub-packages)."""
    return sorted(p.parent for p in PACKAGE.rglob("__init__.py") if "__pycache__" not in p.parts)


def test_no_family_of_modules_outside_a_sub_package():
    """Three or more modules of one folder whose names share a prefix (`_foo.py`, `_foo_bar.py`, `_foo_baz.py`) are
    a family: it lives in a sub-package of its own (`foo/_bar.py`, ...), not spelled out in file names."""
    families = {}
    for folder in _packages():
        prefixes: dict[str, list[str]] = {}
        for module in sorted(folder.glob("_*.py")):
            if module.name != "__init__.py":
                prefixes.setdefault(module.stem.lstrip("_").split("_")[0], []).append(module.name)
        families |= {f"{folder.relative_to(ROOT)}/_{k}*": v for k, v in prefixes.items() if len(v) >= 3}
    assert families == {}


def test_every_package_states_its_public_names():
    """Each package, layer or sub-package, has one public face: an `__init__` with `__all__`, every listed name
    defined there. A sub-package's names are also its layer's (the same objects): `jaxprop.sim.control.ClosedLoop`
    is `jaxprop.sim.ClosedLoop`."""
    import importlib

    packages = [_module_name(p / "__init__.py") for p in _packages()]
    assert {f"jaxprop.{layer}" for layer in LAYERS} <= set(packages)
    for name in packages:
        if name == "jaxprop":
            continue
        module = importlib.import_module(name)
        assert isinstance(module.__all__, list) and module.__all__, name
        missing = [n for n in module.__all__ if not hasattr(module, n)]
        assert missing == [], (name, missing)
        parent = importlib.import_module(name.rpartition(".")[0])
        if parent.__name__ != "jaxprop":
            not_lifted = [
                n for n in module.__all__ if n not in parent.__all__ or getattr(parent, n) is not getattr(module, n)
            ]
            assert not_lifted == [], (name, not_lifted)


def test_import_jaxprop_loads_no_sub_package():
    """`import jaxprop` is cheap: in a fresh process it loads none of the sub-packages (nor equinox, which they
    need); the first attribute access loads just what it names (PEP 562)."""
    import subprocess
    import sys

    code = (
        "import sys, jaxprop; first = sorted(m for m in sys.modules if m.startswith('jaxprop.')); "
        "eqx = 'equinox' in sys.modules; jaxprop.LModel; "
        "print(first, eqx, 'jaxprop.models' in sys.modules, 'jaxprop.fitting' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[] False True False"


def _import_module_calls(path: Path) -> list[tuple[int, str | None]]:
    """(line, the module named as a plain or f-string, None if it is computed) of every `import_module` call."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Call) and (getattr(node.func, "attr", None) or getattr(node.func, "id", None)) in {
            "import_module",
            "__import__",
        }:
            arg = node.args[0] if node.args else None
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                out.append((node.lineno, arg.value))
            elif isinstance(arg, ast.JoinedStr):
                out.append(
                    (node.lineno, "".join(str(v.value) if isinstance(v, ast.Constant) else "{}" for v in arg.values))
                )
            else:
                out.append((node.lineno, None))
    return out


def test_no_dynamic_import_of_a_higher_layer():
    """`importlib.import_module` cannot hide an upward import: inside a layer it names a module of the same or an
    earlier layer as a literal; only the top-level `jaxprop/__init__.py` loads its sub-packages by name (PEP 562)."""
    wrong = []
    for path in _library_files():
        me = _module_name(path)
        if me == "jaxprop":
            continue
        for line, target in _import_module_calls(path):
            theirs = None if target is None else _layer(target.replace("{}", ""))
            mine = _layer(me)
            if target is None or "{}" in target or (theirs is not None and mine and LAYERS[theirs] > LAYERS[mine]):
                wrong.append(f"{path.relative_to(ROOT)}:{line}: import_module({target})")
    assert wrong == []


def test_kinds_are_registered_in_their_own_layer():
    """Every model kind of the library is defined (and so registered) in `jaxprop.models`, every data kind in
    `jaxprop.data`; importing the higher layers registers no kind, so `model_kinds()` answers the same before and
    after (in a fresh process)."""
    import subprocess
    import sys

    code = """
import jaxprop.models as m
before = set(m.model_kinds())
import jaxprop.cli, jaxprop.data as d, jaxprop.export, jaxprop.fitting, jaxprop.plots, jaxprop.sim
after = m.model_kinds()
def kinds(c):
    return [c, *(k for s in c.__subclasses__() for k in kinds(s))]
print(set(after) == before, all(c.__module__.startswith("jaxprop.models.") for c in after.values()))
print([c.__module__ for c in kinds(d.DataSet) if not c.__module__.startswith("jaxprop.data.")])
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["True", "True", "[]"]


def test_one_array_type():
    """The annotations' array type is defined once (`jaxprop._core.Array`), not again in each module."""
    again = [
        f"{p.relative_to(ROOT)}:{node.lineno}"
        for p in _library_files()
        for node in ast.parse(p.read_text()).body
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "Array" for t in node.targets)
    ]
    assert again == ["jaxprop/_core/_numerics.py:14"]


def test_one_list_of_top_level_names():
    """The top level's lazy table (`_NAMES`), its `__all__` and its typing block name the same things: each name
    once, from the sub-package the table says, and every one of them real."""
    import jaxprop

    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    table = next(
        ast.literal_eval(n.value)
        for n in tree.body
        if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "_NAMES"
    )
    listed = next(
        ast.literal_eval(n.value)
        for n in tree.body
        if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "__all__"
    )
    typing_block = next(n for n in tree.body if isinstance(n, ast.If) and ast.unparse(n.test) == "TYPE_CHECKING")
    typed = {
        (node.module, a.name)
        for node in typing_block.body
        if isinstance(node, ast.ImportFrom) and node.module
        for a in node.names
    }
    lazy = {(package, name) for package, names in table.items() for name in names}
    assert typed == lazy
    assert len(listed) == len(set(listed))
    assert set(listed) == {"SUBPACKAGES", "__version__", *jaxprop.SUBPACKAGES, *(name for _, name in lazy)}
    assert all(getattr(jaxprop, name) is getattr(getattr(jaxprop, package), name) for package, name in lazy)
