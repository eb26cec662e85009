"""The notebooks: committed without outputs, and each runs headless in under a minute.

Executed with nbclient on the ``python3`` kernel (timeout 120 s per cell); a live meshcat
viewer started in a notebook must be gone when its kernel has finished.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import pytest

from conftest import IN_CI

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))
EXPECTED = {"01_model_and_errata", "02_gait_tracking"}
BUDGET = 60.0  # [s] per notebook, here


def _require(module: str) -> Any:
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        if IN_CI:
            pytest.fail(f"CI=true but {module} is missing: install the [test] extra")
        pytest.skip(f"{module} is not installed (pip install -e '.[test]')")


def test_the_notebooks_are_there() -> None:
    assert {p.stem for p in NOTEBOOKS} >= EXPECTED


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_committed_without_outputs(path: Path) -> None:
    nb = json.loads(path.read_text(encoding="utf-8"))
    dirty = [
        i
        for i, cell in enumerate(nb["cells"])
        if cell["cell_type"] == "code" and (cell.get("outputs") or cell.get("execution_count"))
    ]
    assert dirty == [], f"{path.name}: cells {dirty} hold outputs; clear them before committing"
    assert nb["metadata"].get("kernelspec", {}).get("name") == "python3"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_runs_headless_in_under_a_minute(path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    nbformat = _require("nbformat")
    nbclient = _require("nbclient")
    _require("ipykernel")
    from biped_pin.viz import server_processes

    before = {pid for pid, _ in server_processes()}
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}}
    )
    start = time.perf_counter()
    client.execute()
    elapsed = time.perf_counter() - start
    assert elapsed < BUDGET, f"{path.name} took {elapsed:.1f} s (budget {BUDGET:.0f} s)"
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = sum("image/png" in o.get("data", {}) for o in outputs)
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    if path.stem == "01_model_and_errata":
        assert images >= 1 and "max |Pinocchio - closed form| for M" in text
        assert "printed M indefinite" in text
    if path.stem == "02_gait_tracking":
        assert images >= 7 and "server stopped: True" in text
        frames = [o for o in outputs if "srcdoc=" in o.get("data", {}).get("text/html", "")]
        assert len(frames) == 1
    if path.stem == "05_treadmill_sizing":
        assert images >= 1 and "3 runs: ['ok', 'ok', 'ok']" in text
        assert "RMS motor torque [N m]" in text and "60 %" in text
    if path.stem == "04_app":
        assert "done: 3.000 s simulated" in text and "same summary: True" in text
        panels = [
            o for o in outputs if "application/vnd.holoviews_exec.v0+json" in o.get("data", {})
        ]
        shown = [o["data"].get("text/html", "") for o in panels]  # Bokeh documents
        assert any("biped-run" in t for t in shown) and any("biped-plot" in t for t in shown)
    deadline = time.monotonic() + 5.0
    while {pid for pid, _ in server_processes()} - before and time.monotonic() < deadline:
        time.sleep(0.1)
    assert {pid for pid, _ in server_processes()} <= before
