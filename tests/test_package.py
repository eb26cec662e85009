"""The package surface: lazy, fast import; every export resolves; no display needed."""

from __future__ import annotations

import importlib
import subprocess
import sys

import biped_pin


def test_every_export_resolves() -> None:
    for name in biped_pin.__all__:
        assert getattr(biped_pin, name) is not None
    assert callable(biped_pin.simulate)
    importlib.import_module("biped_pin.sim.closed_loop")  # must not shadow the function

    assert (
        callable(biped_pin.simulate)
        and biped_pin.simulate.__module__ == "biped_pin.sim.closed_loop"
    )


def test_import_is_light() -> None:
    """`import biped_pin` loads neither Pinocchio, matplotlib, meshcat nor numba."""
    code = (
        "import sys, biped_pin; heavy = [m for m in ('pinocchio', 'matplotlib', 'meshcat', "
        "'numba', 'scipy') if m in sys.modules]; print(','.join(heavy))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={"PATH": "", "DISPLAY": ""},
    ).stdout.strip()
    assert out == ""


def test_typed_exports_match_the_lazy_ones_and_the_version_is_the_installed_one() -> None:
    """The TYPE_CHECKING block names every lazy export (as ``X as X``), each from the module
    the lazy table gives; __version__ is the installed distribution's; the errors users catch
    and WorkerLost derive from the one root."""
    import ast
    import importlib.metadata
    from pathlib import Path

    tree = ast.parse(Path(biped_pin.__file__).read_text("utf-8"))
    typed = {
        alias.asname: node.module
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and node.module and node.module != "__future__"
        for alias in node.names
        if alias.asname == alias.name
    }
    assert typed == biped_pin._EXPORTS
    assert biped_pin.__version__ == importlib.metadata.version("biped_pin")
    from biped_pin.errors import SweepError, WorkerLost

    for error in (biped_pin.DivergenceError, biped_pin.StepSizeError, WorkerLost):
        assert issubclass(error, biped_pin.BipedError)
    assert issubclass(WorkerLost, SweepError)
    assert biped_pin.load_config(None) == biped_pin.RunConfig()


def test_the_declared_licence_file_is_there() -> None:
    from pathlib import Path

    root = Path(__file__).parents[1]
    text = (root / "LICENSE").read_text("utf-8")
    assert 'license = { text = "BSD-3-Clause" }' in (root / "pyproject.toml").read_text("utf-8")
    assert "biped_pin developers" in text and "Redistribution and use in source" in text


def test_model_and_robots_do_not_import_each_other() -> None:
    """The loader (model) does not import the catalogue (robots); both read robot_files."""
    import ast
    from pathlib import Path

    def imports(module: str) -> set[str]:
        path = Path(biped_pin.__file__).parent / "model" / f"{module}.py"
        tree = ast.parse(path.read_text("utf-8"))
        return {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}

    assert "biped_pin.model.robots" not in imports("loader")
    assert "biped_pin.model.loader" not in imports("robot_files")
    assert "biped_pin.model.robots" not in imports("robot_files")


def test_the_dependency_page_names_every_declared_dependency() -> None:
    import re
    from pathlib import Path

    from biped_pin._toml import parse_toml
    from biped_pin.errors import ConfigError

    root = Path(__file__).parents[1]
    text = (root / "pyproject.toml").read_text("utf-8")
    project = parse_toml(text, error=ConfigError, source="pyproject.toml", hint="")["project"]
    declared = list(project["dependencies"])
    for extra in project["optional-dependencies"].values():
        declared += [d for d in extra if not d.startswith("biped_pin")]
    page = (root / "docs" / "dependencies.md").read_text("utf-8")
    for dep in declared:
        name = re.split(r"[<>=;\[ ]", dep, maxsplit=1)[0]
        assert f"`{name}`" in page, name
