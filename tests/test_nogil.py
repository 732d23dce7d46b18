"""Every compiled kernel of walker_core releases the GIL (`walker_core._jit.njit`), so a run in a
server thread never stalls the event loop or another tab's run for its whole length."""

import importlib
import pkgutil

from numba.core.registry import CPUDispatcher

import walker_core


def _dispatchers():
    for info in pkgutil.iter_modules(walker_core.__path__):
        module = importlib.import_module(f"walker_core.{info.name}")
        for name, value in vars(module).items():
            if isinstance(value, CPUDispatcher) and value.__module__ == module.__name__:
                yield f"{module.__name__}.{name}", value


def test_every_kernel_releases_the_gil():
    kernels = dict(_dispatchers())
    assert len(kernels) > 30  # the engine, the integrator, the gait and running searches
    held = sorted(name for name, d in kernels.items() if not d.targetoptions.get("nogil"))
    assert held == []


def test_the_engine_entry_points_are_among_them():
    kernels = dict(_dispatchers())
    for name in ("run", "run_flat", "run_ground", "run_to_section"):
        assert f"walker_core._engine.{name}" in kernels
