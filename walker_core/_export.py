"""Writing a result to a file chosen by its extension (shared by Trajectory and StabilityMap)."""

from __future__ import annotations

from pathlib import Path


def save_by_extension(result, path: str | Path) -> None:
    """Call result.to_csv / to_json / to_npz for a .csv / .json / .npz path, else ValueError."""
    writers = {".csv": result.to_csv, ".json": result.to_json, ".npz": result.to_npz}
    suffix = Path(path).suffix.lower()
    if suffix not in writers:
        raise ValueError(f"path: unknown extension {suffix!r}; use .csv, .json or .npz")
    writers[suffix](path)
