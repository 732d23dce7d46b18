"""Mutation check: apply each mutant of `tools/mutants.toml` to a copy of the tree, one at a time,
run only that mutant's test files, and report which mutants the tests kill.

    .venv/bin/python tools/mutants.py                 # every mutant (`make mutants`)
    .venv/bin/python tools/mutants.py --only ID,ID    # a few
    .venv/bin/python tools/mutants.py --list          # the list, nothing run

A mutant is one exact text replacement (`find` must occur exactly once in `file`) with the test
files that should notice it. It is *killed* when those tests fail (or time out) and *survives*
when they pass. A survivor marked `equivalent = "why"` in the data file is an equivalent mutant
(no test can tell it from the original); every other survivor is a gap in the tests.

The copy lives at a fixed path under the temp directory (`$TMPDIR/walker-mutants-<checkout>/tree`,
<checkout> a hash of this checkout's path, so worktrees do not share it), so the
numba cache of the unmutated kernels (`.../numba-base`, filled by the baseline run) is reused
between runs. A mutant of a compiled (numba) module gets its own cache: the base cache minus every
entry of the mutated module and of the compiled modules that import it (their cached machine code
holds the old, possibly inlined, code). Exit status 0 when the killed fraction of the
non-equivalent mutants reaches `--target` (default 0.9) and no survivor is unexplained.
"""

from __future__ import annotations

import argparse
import ast
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tools" / "mutants.toml"
# one work folder per checkout, so two checkouts (git worktrees) can run their mutants at once
_CHECKOUT = hashlib.sha1(str(ROOT).encode()).hexdigest()[:8]
WORK = Path(
    os.environ.get(
        "WALKER_MUTANTS_DIR", Path(tempfile.gettempdir()) / f"walker-mutants-{_CHECKOUT}"
    )
)
TREE = WORK / "tree"
BASE_CACHE = WORK / "numba-base"
PYTHON = ROOT / ".venv" / "bin" / "python"


@dataclass(frozen=True)
class Mutant:
    id: str
    file: str
    find: str
    replace: str
    tests: tuple[str, ...]
    k: str = ""  # optional pytest -k expression
    equivalent: str = ""  # why no test can kill it (an explained survivor)
    note: str = ""


@dataclass
class Outcome:
    mutant: Mutant
    killed: bool
    seconds: float
    detail: str = ""
    recompiled: tuple[str, ...] = field(default_factory=tuple)


def load(path: Path = DATA) -> list[Mutant]:
    data = tomllib.loads(path.read_text())
    mutants = []
    for entry in data["mutant"]:
        entry = dict(entry)
        entry["tests"] = tuple(entry["tests"])
        mutants.append(Mutant(**entry))
    ids = [m.id for m in mutants]
    if len(ids) != len(set(ids)):
        raise SystemExit(f"{path}: duplicate mutant ids")
    for m in mutants:
        text = (ROOT / m.file).read_text()
        count = text.count(m.find)
        if count != 1:
            raise SystemExit(f"{path}: mutant {m.id}: `find` occurs {count} times in {m.file}")
        if m.find.count("\n") != m.replace.count("\n"):
            raise SystemExit(f"{path}: mutant {m.id}: replace must keep the line count")
        for t in m.tests:
            if not (ROOT / t).exists():
                raise SystemExit(f"{path}: mutant {m.id}: no test file {t}")
    return mutants


# ----- compiled modules and their dependents ------------------------------------------------


def _is_compiled(path: Path) -> bool:
    text = path.read_text()
    return "njit" in text or "numba" in text


def compiled_dependents(module_file: str) -> set[str]:
    """Stems of the compiled walker_core modules whose numba cache a change of `module_file`
    makes stale: the module itself and every compiled module importing it, transitively."""
    pkg = ROOT / "walker_core"
    imports: dict[str, set[str]] = {}
    for f in pkg.glob("*.py"):
        deps = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                if node.module:
                    deps.add(node.module.split(".")[0])
                else:
                    deps.update(a.name for a in node.names)
        imports[f.stem] = deps
    target = Path(module_file).stem
    stale, changed = {target}, True
    while changed:
        changed = False
        for mod, deps in imports.items():
            if mod not in stale and deps & stale:
                stale.add(mod)
                changed = True
    return {m for m in stale if _is_compiled(pkg / f"{m}.py")}


def mutant_cache(m: Mutant) -> tuple[Path | None, tuple[str, ...]]:
    """(NUMBA_CACHE_DIR for this mutant, stems recompiled); None: the base cache will do."""
    if not (m.file.startswith("walker_core/") and _is_compiled(ROOT / m.file)):
        return None, ()
    stale = compiled_dependents(m.file)
    cache = Path(tempfile.mkdtemp(prefix="numba-", dir=WORK))
    if BASE_CACHE.exists():
        for src in BASE_CACHE.rglob("*"):
            if src.is_file() and src.name.split(".")[0] not in stale:
                dst = cache / src.relative_to(BASE_CACHE)
                dst.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dst)
    return cache, tuple(sorted(stale))


# ----- the copy of the tree -----------------------------------------------------------------


def tracked_files() -> list[str]:
    out = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard"],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return [f for f in out.splitlines() if (ROOT / f).is_file() or (ROOT / f).is_symlink()]


def make_tree() -> None:
    """Copy the project's files to TREE (mtimes kept, so the numba cache stays valid)."""
    WORK.mkdir(parents=True, exist_ok=True)
    files = set(tracked_files())
    if TREE.exists():
        for f in TREE.rglob("*"):
            rel = f.relative_to(TREE).as_posix()
            if (f.is_file() or f.is_symlink()) and "__pycache__" not in rel and rel not in files:
                f.unlink()
    for rel in files:
        src, dst = ROOT / rel, TREE / rel
        if src.is_symlink():  # e.g. server/webui -> ../webui
            if not dst.is_symlink() or os.readlink(dst) != os.readlink(src):
                dst.parent.mkdir(parents=True, exist_ok=True)
                if dst.is_symlink() or dst.exists():
                    dst.unlink()
                os.symlink(os.readlink(src), dst)
            continue
        same = dst.exists() and dst.stat().st_mtime == src.stat().st_mtime
        if same and dst.stat().st_size == src.stat().st_size:
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(src, dst)


def run_tests(tests: tuple[str, ...], cache: Path, k: str, timeout: float) -> tuple[int, str]:
    env = dict(
        os.environ, PYTHONPATH=str(TREE), NUMBA_CACHE_DIR=str(cache), PYTHONDONTWRITEBYTECODE="1"
    )
    cmd = [
        str(PYTHON),
        "-m",
        "pytest",
        "-x",
        "-q",
        "-p",
        "no:cacheprovider",
        "-p",
        "no:randomly",
        "--no-header",
        *tests,
    ]
    if k:
        cmd += ["-k", k]
    try:
        proc = subprocess.run(
            cmd, cwd=TREE, env=env, capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return -1, "timeout"
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    failed = [ln for ln in lines if ln.startswith(("FAILED", "ERROR"))]
    return proc.returncode, (failed[0] if failed else (lines[-1] if lines else proc.stderr[-300:]))


def check_imports_the_copy() -> None:
    env = dict(os.environ, PYTHONPATH=str(TREE))
    out = subprocess.run(
        [
            str(PYTHON),
            "-c",
            "import walker_core, server; print(walker_core.__file__); print(server.__file__)",
        ],
        cwd=TREE,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    for path in out:
        if not path.startswith(str(TREE)):
            raise SystemExit(f"the copy is not what gets imported: {path}")


def run_mutant(m: Mutant, timeout: float) -> Outcome:
    target = TREE / m.file
    original = ROOT / m.file
    cache, stale = mutant_cache(m)
    start = time.perf_counter()
    try:
        target.write_text(original.read_text().replace(m.find, m.replace, 1))
        code, detail = run_tests(m.tests, cache or BASE_CACHE, m.k, timeout)
    finally:
        shutil.copy2(original, target)  # restores the mtime too: the base cache stays valid
        if cache is not None:
            shutil.rmtree(cache, ignore_errors=True)
    seconds = time.perf_counter() - start
    if code == 5:
        raise SystemExit(f"mutant {m.id}: no test selected ({m.tests}, -k {m.k!r})")
    return Outcome(m, killed=code != 0, seconds=seconds, detail=detail, recompiled=stale)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="comma-separated mutant ids")
    ap.add_argument("--list", action="store_true", help="list the mutants and exit")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated run")
    ap.add_argument("--timeout", type=float, default=900.0, help="per mutant, s (timeout = kill)")
    ap.add_argument("--target", type=float, default=0.9, help="killed fraction needed")
    args = ap.parse_args(argv)

    mutants = load()
    if args.only:
        wanted = set(args.only.split(","))
        unknown = wanted - {m.id for m in mutants}
        if unknown:
            raise SystemExit(f"unknown mutant ids: {sorted(unknown)}")
        mutants = [m for m in mutants if m.id in wanted]
    if args.list:
        for m in mutants:
            print(f"{m.id:32s} {m.file:34s} {' '.join(m.tests)}")
        print(f"{len(mutants)} mutants")
        return 0

    t0 = time.perf_counter()
    make_tree()
    check_imports_the_copy()
    if not args.no_baseline:
        # each test file once, restricted to the -k expressions of its mutants when all have one
        filters: dict[str, set[str]] = {}
        for m in mutants:
            for t in m.tests:
                filters.setdefault(t, set()).add(m.k)
        print(f"baseline: {len(filters)} test files, unmutated ...", flush=True)
        tb = time.perf_counter()
        BASE_CACHE.mkdir(parents=True, exist_ok=True)
        for t, ks in sorted(filters.items()):
            k = "" if "" in ks else " or ".join(f"({e})" for e in sorted(ks))
            code, detail = run_tests((t,), BASE_CACHE, k, 4 * args.timeout)
            if code != 0:
                print(f"the unmutated tests fail: {t}: {detail}")
                return 2
        print(f"baseline passes ({time.perf_counter() - tb:.0f} s)", flush=True)

    outcomes = []
    for i, m in enumerate(mutants, 1):
        o = run_mutant(m, args.timeout)
        outcomes.append(o)
        verdict = "killed  " if o.killed else ("equival." if m.equivalent else "SURVIVED")
        extra = f" (recompiled {','.join(o.recompiled)})" if o.recompiled else ""
        print(
            f"[{i:2d}/{len(mutants)}] {verdict} {m.id:32s} {o.seconds:6.1f} s{extra}"
            f"  {o.detail[:110]}",
            flush=True,
        )

    killed = [o for o in outcomes if o.killed]
    survivors = [o for o in outcomes if not o.killed]
    explained = [o for o in survivors if o.mutant.equivalent]
    unexplained = [o for o in survivors if not o.mutant.equivalent]
    scored = len(outcomes) - len(explained)
    fraction = len(killed) / scored if scored else 1.0
    total = time.perf_counter() - t0
    print()
    share = 100 * len(killed) / len(outcomes)
    print(
        f"killed {len(killed)} of {len(outcomes)} mutants ({share:.1f} %);"
        f" {len(explained)} equivalent; killed fraction of the others {100 * fraction:.1f} %"
        f" (target {100 * args.target:.0f} %); {total / 60:.1f} min"
    )
    for o in explained:
        print(f"  equivalent: {o.mutant.id} ({o.mutant.file}): {o.mutant.equivalent}")
    for o in unexplained:
        print(f"  SURVIVOR:   {o.mutant.id} ({o.mutant.file}): {o.mutant.note or o.mutant.find}")
    return 0 if fraction >= args.target and not unexplained else 1


if __name__ == "__main__":
    sys.exit(main())
