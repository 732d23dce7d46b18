"""Optional PNG export of the report's figures through kaleido and a local Chromium."""

from __future__ import annotations

from pathlib import Path


class PngExportUnavailable(RuntimeError):
    """PNG export is not possible here (no kaleido, no Chromium, or the export failed)."""


def find_chromium() -> str | None:
    """The Chromium kaleido would use (BROWSER_PATH or one on PATH); None if there is none.
    Never downloads a browser."""
    try:
        from choreographer.browsers.chromium import Chromium
    except ImportError:
        return None
    try:
        return Chromium.find_browser(skip_local=True)
    except Exception:  # noqa: BLE001 best effort: any failure means "not available"
        return None


def write_pngs(figures: dict[str, dict], directory: Path, scale: float = 2.0) -> list[Path]:
    """Each figure as DIRECTORY/<key>.png through kaleido; PngExportUnavailable says why not."""
    try:
        import kaleido  # noqa: F401
        import plotly.io as pio
    except ImportError as exc:
        raise PngExportUnavailable(f"kaleido is not installed ({exc})") from exc
    browser = find_chromium()
    if browser is None:
        raise PngExportUnavailable(
            "no Chromium found for kaleido (Debian: apt-get install chromium, or set BROWSER_PATH)"
        )
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PngExportUnavailable(f"cannot create {directory}: {exc.strerror}") from exc
    keys = list(figures)
    paths = [directory / f"{key}.png" for key in keys]
    sizes = {"fig3": (1000, 800), "map": (900, 650)}
    try:
        pio.write_images(
            [figures[k] for k in keys],
            paths,
            format="png",
            scale=scale,
            width=[sizes.get(k, (1000, 500))[0] for k in keys],
            height=[sizes.get(k, (1000, 500))[1] for k in keys],
        )
    except Exception as exc:  # noqa: BLE001 kaleido/Chromium failures are reported, not raised raw
        raise PngExportUnavailable(f"kaleido with {browser} failed: {exc}") from exc
    return paths
