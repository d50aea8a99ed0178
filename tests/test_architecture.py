"""The layers, the seams and the public surface (docs/architecture.md)."""

import ast
import importlib
import inspect
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import robust_impedance as ri
from robust_impedance import compat

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "robust_impedance"


@pytest.mark.skipif(shutil.which("lint-imports") is None, reason="import-linter is in the test extra")
def test_layers_contract_holds():
    out = subprocess.run(["lint-imports"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "1 kept, 0 broken" in out.stdout


def _function_imports():
    """(module, line, imported) for each import of the package inside a function."""
    found = []
    for path in SRC.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for fn in ast.walk(tree):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("robust_impedance"):
                    found.append((path.relative_to(SRC).as_posix(), node.lineno, node.module))
    return found


def test_no_function_level_import_of_the_package_outside_the_cli():
    # the CLI imports late to keep --help fast; the sweep's Dask plugin needs the optional extra
    allowed = {"studies/sweeps.py:robust_impedance.studies._dask_workers"}
    bad = [f for f in _function_imports() if not f[0].startswith("cli/") and f"{f[0]}:{f[2]}" not in allowed]
    assert bad == []


_DUCK = re.compile(
    r"\b(?:getattr|hasattr)\(\s*(?:ctl|controller|the_controller|plant|the_plant|env|environment|wall|exc)\b"
)


def test_no_duck_typing_on_controllers_plants_environments_or_errors():
    hits = [
        f"{p.relative_to(SRC)}:{i}"
        for p in SRC.rglob("*.py")
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if _DUCK.search(line)
    ]
    assert hits == []


#: Concrete classes generic code must not test for outside the module that defines them: it
#: asks their contracts (Environment.surface, touches, state_determined; Controller.loop_spec,
#: in_layer, sign_axes).
_CONCRETE = {
    "loop/environments.py": ("ElasticWall", "RigidWall", "FreeSpace"),
    "controllers/vsmrc.py": ("VSMRCController",),
}
#: Where a test for a concrete class is allowed anyway (none left).
_LEFT: set[str] = set()


def test_generic_code_asks_contracts_not_concrete_classes():
    hits = []
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC).as_posix()
        tree = ast.parse(path.read_text())
        scopes = {}
        for fn in ast.walk(tree):
            if isinstance(fn, ast.FunctionDef):
                for node in ast.walk(fn):
                    scopes.setdefault(id(node), fn.name)
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)):
                continue
            if node.func.id not in ("isinstance", "require") or len(node.args) < 2:
                continue
            named = {n.id for n in ast.walk(node.args[1]) if isinstance(n, ast.Name)}
            for owner, classes in _CONCRETE.items():
                if owner != rel and named & set(classes):
                    where = f"{rel}:{scopes.get(id(node), '')}"
                    if rel not in _LEFT and where not in _LEFT:
                        hits.append(f"{where} (line {node.lineno}): {sorted(named & set(classes))}")
    assert hits == []


def test_old_module_paths_forward_to_the_new_ones_with_a_warning():
    code = (
        "import warnings; warnings.simplefilter('error')\n"
        "import robust_impedance as ri\n"
        "try:\n    import robust_impedance.sampled\nexcept DeprecationWarning as w: print('warned', w)\n"
        "warnings.simplefilter('ignore')\n"
        "from robust_impedance.sampled import check, designed_controller, sub_box, with_loop_rate, constrained_axes\n"
        "from robust_impedance.simulation import simulate, Envelope\n"
        "from robust_impedance.scenarios.build import Built, reading_ages\n"
        "import robust_impedance.scenarios.build\n"
        "assert simulate is ri.simulate and ri.scenarios.build is ri.build, 'the same objects'\n"
        "assert ri.bounds.Rel is ri.Rel\n"
        "print('ok', designed_controller is ri.designed_controller)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "warned robust_impedance.sampled is now" in out.stdout and "goes in robust_impedance 0.3" in out.stdout
    assert "ok True" in out.stdout


def test_every_old_path_is_importable():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for old, new in compat.MOVED.items():
            mod = importlib.import_module(old)
            for name in getattr(importlib.import_module(new), "__all__", [])[:3]:
                assert getattr(mod, name) is getattr(importlib.import_module(new), name)


def test_every_export_is_documented_and_in_the_docs():
    text = (ROOT / "README.md").read_text() + "".join(p.read_text() for p in (ROOT / "docs").glob("*.md"))
    missing_doc, missing_text = [], []
    for name in ri.__all__:
        obj = getattr(ri, name)
        if (inspect.isclass(obj) or inspect.isfunction(obj) or inspect.ismodule(obj)) and not inspect.getdoc(obj):
            missing_doc.append(name)
        if not re.search(rf"\b{re.escape(name)}\b", text):
            missing_text.append(name)
    assert missing_doc == [] and missing_text == []


def test_all_is_grouped_and_sorted_within_groups():
    src = (SRC / "api.py").read_text()
    block = src[src.index("__all__ = [") :]
    groups, current = [], []
    for line in block.splitlines()[1:]:
        line = line.strip()
        if line.startswith("#") or line == "]":
            if current:
                groups.append(current)
            current = []
            if line == "]":
                break
        elif line:
            current.append(line.strip('",'))
    assert len(groups) >= 4
    assert all(g == sorted(g) for g in groups)
    assert sorted(n for g in groups for n in g) == sorted(ri.__all__) and len(set(ri.__all__)) == len(ri.__all__)


def test_every_test_file_names_its_layer():
    from conftest import LAYERS

    files = {p.name for p in (ROOT / "tests").glob("test_*.py")}
    assert files == set(LAYERS)


#: What the size limits leave out (docs/architecture.md, "Sizes"): the compiled kernels (numba
#: functions take their arrays one by one, and a module of them is one unit) and the CLI's
#: argparse table.
SIZE_EXEMPT_MODULES = ("controllers/kernel.py", "loop/kernel.py")
SIZE_EXEMPT_FUNCTIONS = ("cli/__init__.py:build_parser",)


def test_no_function_over_ten_parameters_or_eighty_lines_and_no_module_over_seven_hundred():
    import ast

    long_modules, wide, long = [], [], []
    for path in sorted(SRC.rglob("*.py")):
        rel = path.relative_to(SRC).as_posix()
        if rel in SIZE_EXEMPT_MODULES:
            continue
        text = path.read_text()
        if text.count("\n") > 700:
            long_modules.append(f"{rel}: {text.count(chr(10))} lines")
        for node in ast.walk(ast.parse(text)):
            if (
                not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
                or f"{rel}:{node.name}" in SIZE_EXEMPT_FUNCTIONS
            ):
                continue
            a = node.args
            count = (
                len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs) + (a.vararg is not None) + (a.kwarg is not None)
            )
            count -= bool(a.args) and a.args[0].arg in ("self", "cls")
            if count > 10:
                wide.append(f"{rel}:{node.lineno} {node.name} ({count} parameters)")
            if node.end_lineno - node.lineno + 1 > 80:
                long.append(f"{rel}:{node.lineno} {node.name} ({node.end_lineno - node.lineno + 1} lines)")
    assert long_modules == [] and wide == [] and long == []


def test_help_and_version_import_none_of_the_numeric_stack():
    """``--help`` and ``--version`` (and a bare ``import robust_impedance``) load none of numba,
    Pinocchio, scipy or MuJoCo: the package's names load on first use (robust_impedance.api)."""
    import subprocess
    import sys

    probe = (
        "import sys, contextlib, io\n"
        "from robust_impedance.cli import main\n"
        "for argv in (['--help'], ['--version']):\n"
        "    with contextlib.redirect_stdout(io.StringIO()):\n"
        "        try:\n"
        "            main(argv)\n"
        "        except SystemExit:\n"
        "            pass\n"
        "print(sorted(m for m in ('numba', 'pinocchio', 'scipy', 'mujoco') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out
    names = subprocess.run(
        [sys.executable, "-c", "import robust_impedance as ri, sys; ri.load_robot; print('pinocchio' in sys.modules)"],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    assert names.strip() == "True"  # a name's first use loads the layers


def test_the_cli_s_controller_kinds_are_the_builder_s():
    from robust_impedance.cli import CONTROLLERS as said
    from robust_impedance.studies.scenarios.builder import CONTROLLERS

    assert said == CONTROLLERS


def test_a_program_that_imports_only_the_controllers_still_gets_the_start_check():
    """The loop-rate check at a controller's first start comes from the analysis layer above it;
    with only the controllers' modules imported, the controller loads it by name."""
    import subprocess
    import sys

    probe = (
        "import sys\n"
        "from robust_impedance.controllers.vsmrc_state import registered_start_check\n"
        "before = 'robust_impedance.analysis.conditions' in sys.modules\n"
        "check = registered_start_check()\n"
        "print(before, check.__module__)\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "robust_impedance.analysis.conditions"]


def test_one_version_story():
    """The package's version, the CHANGELOG's next release and the deprecations' removal agree:
    the next release is the minor after the installed one, and its deprecations go in the one after."""
    from robust_impedance._version import __version__
    from robust_impedance.compat import DEPRECATED, REMOVED_IN

    major, minor = (int(x) for x in __version__.split(".")[:2])
    text = (ROOT / "CHANGELOG.md").read_text()
    assert f"## Unreleased: {major}.{minor + 1}.0" in text and f"## {__version__}" in text
    assert REMOVED_IN == f"{major}.{minor + 2}"
    assert {release for _, release in DEPRECATED.values()} == {REMOVED_IN}
