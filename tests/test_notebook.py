"""The tour notebook runs top to bottom, headless, in a kernel of this very Python.

The kernel spec is written into a temporary JUPYTER_PATH pointing at ``sys.executable``, so the test
needs only ``pip install -e .[test]`` (nbclient, nbformat, ipykernel), no registered kernel."""

import json
import sys
import time
from pathlib import Path

import pytest

_NEEDS = "needs the test extras nbclient, nbformat, ipykernel (pip install -e '.[test]')"
nbformat = pytest.importorskip("nbformat", reason=_NEEDS)
nbclient = pytest.importorskip("nbclient", reason=_NEEDS)
pytest.importorskip("ipykernel", reason=_NEEDS)

NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "knee_drake_tour.ipynb"
KERNEL = "knee-drake-test"


@pytest.fixture
def kernel_name(tmp_path, monkeypatch):
    spec = tmp_path / "jupyter" / "kernels" / KERNEL
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": f"Python ({sys.executable})", "language": "python"}))
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter"))
    # Keep the kernel's connection files and IPython profile out of $HOME (read-only on some CI).
    monkeypatch.setenv("JUPYTER_RUNTIME_DIR", str(tmp_path / "runtime"))
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    return KERNEL


def test_notebook_runs_headless(kernel_name, tmp_path):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name=kernel_name, allow_errors=False,
                                     resources={"metadata": {"path": str(NOTEBOOK.parent)}})
    t0 = time.perf_counter()
    try:
        client.execute()
    finally:
        nbformat.write(nb, tmp_path / "executed.ipynb")  # kept for inspection on failure
    wall = time.perf_counter() - t0
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert not [o for o in outputs if o.output_type == "error"]
    assert "Meshcat: http://localhost:" in text
    assert "reached" in text and ("OUTSIDE" in text or "inside" in text)
    assert "aPCL, pPCL, aMCL" in text  # the no-ACL run lists its bundles without aACL/pACL
    assert len(images) >= 5  # four experiment figures + the comparison
    assert wall < 180, f"notebook took {wall:.0f} s (keep it under ~60 s)"
