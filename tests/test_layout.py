"""The import graph of walker_core and server, read with ast (nothing is executed): imports point
one way (cli -> app, api, dashboard, report -> figures -> walker_core), and only `server.cli`
parses argv. A new arrow fails here: add it to ALLOWED only if the layout (README, "Project
layout") says it is right."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("walker_core", "server")
ROOMS = ("server.api", "server.dashboard", "server.report", "server.cli", "server.figures",
         "server.app", "server.notebook", "walker_core")  # fmt: skip

#: room -> the rooms it may import from (besides itself)
ALLOWED: dict[str, set[str]] = {
    "walker_core": set(),
    "server.figures": {"walker_core"},
    "server.api": {"walker_core"},
    "server.report": {"walker_core", "server.figures"},
    "server.dashboard": {"walker_core", "server.figures", "server.api"},
    "server.app": {"walker_core", "server.api", "server.dashboard"},
    "server.cli": {"walker_core", "server.api", "server.app", "server.figures", "server.report"},
    # Jupyter helpers: wraps the figures (and the report's set) as plotly Figures and shows the
    # dashboard's 3D export inline (their own functions, not copies); nothing imports it
    "server.notebook": {"walker_core", "server.figures", "server.dashboard", "server.report"},
}
#: what the dashboard may use of the API, never its routes: the request models and JSON encoding,
#: the server-wide limits, byte accounting (cache.held_bytes), bounded streaming (flow) and
#: security headers, the same simulate call as POST /api/simulate (one place maps a request to
#: walker_core), the same branches call and cache entry as POST /api/branches (`cached_branches`,
#: for the gait-branches figure), and the app's runtime (to draw the figure of a finished map job
#: by its id)
DASHBOARD_USES_OF_API = {
    "server.api.schemas",
    "server.api.encoding",
    "server.api.limits",
    "server.api.cache",
    "server.api.flow",
    "server.api.security",
    "server.api.simulate",
    "server.api.branches",
    "server.api.runtime",
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _room(module: str) -> str | None:
    for room in ROOMS:
        if module == room or module.startswith(room + "."):
            return room
    return None


def _imports(path: Path) -> list[str]:
    """Absolute names of every module imported by path (relative imports resolved)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    here = _module_name(path)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                prefix = ".".join(base)
                mod = f"{prefix}.{node.module}" if node.module else prefix
            else:
                mod = node.module or ""
            out.append(mod)
            # `from . import figures` imports the module server.figures
            out.extend(f"{mod}.{alias.name}" for alias in node.names)
    return out


def _sources() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def _arrows() -> dict[tuple[str, str], list[str]]:
    arrows: dict[tuple[str, str], list[str]] = {}
    for path in _sources():
        src_room = _room(_module_name(path))
        if src_room is None:  # server/__init__.py: a docstring only
            continue
        for target in _imports(path):
            dst_room = _room(target)
            if dst_room is not None and dst_room != src_room:
                arrows.setdefault((src_room, dst_room), []).append(
                    f"{path.relative_to(ROOT)} imports {target}"
                )
    return arrows


def test_every_module_belongs_to_a_room():
    stray = [str(p.relative_to(ROOT)) for p in _sources() if _room(_module_name(p)) is None]
    assert stray == ["server/__init__.py"], stray


def test_imports_point_one_way():
    bad = [
        where
        for (src, dst), wheres in _arrows().items()
        if dst not in ALLOWED[src]
        for where in wheres
    ]
    assert not bad, "imports against the layout:\n" + "\n".join(bad)


def test_dashboard_uses_only_the_apis_shared_pieces():
    used = {
        target
        for path in (ROOT / "server" / "dashboard").rglob("*.py")
        for target in _imports(path)
        if _room(target) == "server.api" and target != "server.api"
    }
    # `from ..api.schemas import X` also yields server.api.schemas.X: compare module prefixes
    modules = {".".join(t.split(".")[:3]) for t in used}
    assert modules <= DASHBOARD_USES_OF_API, modules


def test_server_package_init_imports_nothing():
    tree = ast.parse((ROOT / "server" / "__init__.py").read_text())
    assert not [n for n in ast.walk(tree) if isinstance(n, ast.Import | ast.ImportFrom)]


def test_only_the_cli_parses_argv():
    offenders = []
    for path in _sources():
        if _room(_module_name(path)) == "server.cli":
            continue
        text = path.read_text()
        if "argparse" in _imports(path) or "sys.argv" in text:
            offenders.append(str(path.relative_to(ROOT)))
    assert not offenders, offenders


def test_each_package_says_what_lives_there():
    for pkg in ("walker_core", "server", "server/api", "server/api/schemas", "server/dashboard",
                "server/report", "server/cli"):  # fmt: skip
        doc = ast.get_docstring(ast.parse((ROOT / pkg / "__init__.py").read_text()))
        assert doc and len(doc.splitlines()) >= 3, pkg


def test_the_graph_walker_sees_a_planted_arrow(tmp_path):
    """The check itself can fail: a report module importing the dashboard is flagged."""
    fake_root = tmp_path
    for pkg in PACKAGES:
        (fake_root / pkg).mkdir()
        (fake_root / pkg / "__init__.py").write_text('"""x"""\n')
    (fake_root / "server" / "report").mkdir()
    (fake_root / "server" / "report" / "__init__.py").write_text("from ..dashboard import scene\n")
    (fake_root / "server" / "dashboard").mkdir()
    (fake_root / "server" / "dashboard" / "__init__.py").write_text('"""x"""\n')
    globals()["ROOT"], saved = fake_root, ROOT
    try:
        arrows = _arrows()
    finally:
        globals()["ROOT"] = saved
    assert ("server.report", "server.dashboard") in arrows
