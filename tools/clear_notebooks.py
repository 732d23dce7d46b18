"""Clear the outputs of examples/*.ipynb (or the notebooks given) before committing them:
`python tools/clear_notebooks.py [NOTEBOOK ...]`. tests/test_notebooks.py fails on outputs."""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parent.parent


def clear(path: Path) -> bool:
    """Remove outputs, execution counts and widget state; True if the file changed."""
    nb = nbformat.read(path, as_version=4)
    before = nbformat.writes(nb)
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
        cell.metadata.pop("execution", None)
    nb.metadata.pop("widgets", None)
    after = nbformat.writes(nb)
    if after != before:
        path.write_text(after)
    return after != before


def main(argv: list[str]) -> None:
    paths = [Path(a) for a in argv] or sorted((ROOT / "examples").glob("*.ipynb"))
    for path in paths:
        print(f"{path}: {'cleared' if clear(path) else 'clean'}")


if __name__ == "__main__":
    main(sys.argv[1:])
