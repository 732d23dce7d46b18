"""examples/*.ipynb run top to bottom, as a student would, in a kernel of this venv's python,
offline, each within its time limit; and none is committed with outputs.

Each notebook runs with nbclient in a fresh kernel started from a kernelspec that points at
`sys.executable` (JUPYTER_PATH first, so a user's own "python3" kernelspec cannot take over),
in a temporary working directory. A first cell, added in memory only, checks the kernel's
`sys.prefix` and makes every socket connection outside the loopback interface fail, so a
notebook that reached the network fails here. Run times (wall and CPU seconds of the kernel
and its worker processes) are written to test-output/notebook-times.json.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "examples").glob("*.ipynb"))
CELL_TIMEOUT = 300  # s, one cell
NOTEBOOK_TIMEOUT = 600  # s, a whole notebook (60 s on 2 idle cores; a shared machine is slower)
TIMES = ROOT / "test-output" / "notebook-times.json"

GUARD = f"""
import socket as _socket, sys as _sys
assert _sys.prefix == {sys.prefix!r}, f"kernel runs {{_sys.executable}}, not this venv's python"
_connect, _connect_ex = _socket.socket.connect, _socket.socket.connect_ex

def _loopback(address):
    if not isinstance(address, tuple):
        return True  # unix sockets
    host = str(address[0])
    return host in ("localhost", "::1") or host.startswith("127.")

def _guarded(original):
    def connect(self, address, *args):
        if not _loopback(address):
            raise OSError(f"examples run offline: connection to {{address}} refused by the test")
        return original(self, address, *args)
    return connect

_socket.socket.connect = _guarded(_connect)
_socket.socket.connect_ex = _guarded(_connect_ex)
"""


def test_there_are_examples():
    names = [p.name for p in EXAMPLES]
    assert len(names) >= 3, names


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_committed_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    dirty = [
        i
        for i, cell in enumerate(nb.cells)
        if cell.cell_type == "code" and (cell.get("outputs") or cell.get("execution_count"))
    ]
    assert not dirty, (
        f"{path.name}: cells {dirty} have outputs; clear them before committing "
        f"(python tools/clear_notebooks.py)"
    )
    assert "widgets" not in nb.metadata, f"{path.name}: widget state in the metadata"


def _kernelspec(tmp: Path) -> Path:
    spec = tmp / "jupyter" / "kernels" / "python3"
    spec.mkdir(parents=True)
    argv = [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"]
    spec.joinpath("kernel.json").write_text(
        json.dumps({"argv": argv, "display_name": "walker venv", "language": "python"})
    )
    return tmp / "jupyter"


#: added after the last cell: the CPU seconds of the kernel and of its reaped children (process
#: pools, Dask workers), printed for the record
CPU_CELL = """
import resource as _resource
print(sum(u.ru_utime + u.ru_stime for u in (_resource.getrusage(_resource.RUSAGE_SELF),
                                            _resource.getrusage(_resource.RUSAGE_CHILDREN))))
"""


def _record(name: str, seconds: float, cpu: float) -> None:
    """Wall time, the CPU time of the kernel and its workers (independent of the load), and the
    1-minute load average at the end."""
    TIMES.parent.mkdir(exist_ok=True)
    times = json.loads(TIMES.read_text()) if TIMES.exists() else {}
    times[name] = {"seconds": round(seconds, 1), "cpu_seconds": round(cpu, 1),
                   "load": round(os.getloadavg()[0], 1)}  # fmt: skip
    TIMES.write_text(json.dumps(times, indent=1, sort_keys=True))


@pytest.mark.timeout(NOTEBOOK_TIMEOUT)
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_runs_top_to_bottom(path, tmp_path, monkeypatch):
    monkeypatch.setenv("JUPYTER_PATH", str(_kernelspec(tmp_path)))
    monkeypatch.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")
    work = tmp_path / "work"
    work.mkdir()
    nb = nbformat.read(path, as_version=4)
    nb.cells.insert(0, nbformat.v4.new_code_cell(GUARD))
    nb.cells.append(nbformat.v4.new_code_cell(CPU_CELL))
    client = nbclient.NotebookClient(
        nb,
        timeout=CELL_TIMEOUT,
        kernel_name="python3",
        resources={"metadata": {"path": str(work)}},
    )
    start = time.perf_counter()
    client.execute()  # raises CellExecutionError with the failing cell and its traceback
    _record(path.name, time.perf_counter() - start, float(nb.cells[-1].outputs[0]["text"]))
    errors = [
        out
        for cell in nb.cells
        if cell.cell_type == "code"
        for out in cell.outputs
        if out.output_type == "error"
    ]
    assert not errors, errors
