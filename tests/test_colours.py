"""Colour-blind check of the dashboard's colours: every two colours that share a figure (and the
3D scene's legs, mass and event markers) stay apart for protan, deutan and tritan vision.

Simulation: Machado, Oliveira and Fernandes (2009), severity 1 (dichromacy), on linear sRGB;
distance: CIE76 Delta E in CIELAB. A Delta E above about 10 is a clearly visible difference; we
ask for 20 (leg 1 red against leg 2 black is about 47 for a protanope)."""

from __future__ import annotations

import itertools
from types import SimpleNamespace

import numpy as np
import pytest

from server import figures
from server.dashboard import scene
from walker_core import WalkerParams, simulate

MIN_DELTA_E = 20.0
MACHADO = {
    "protan": [[0.152286, 1.052583, -0.204868], [0.114503, 0.786281, 0.099216],
               [-0.003882, -0.048116, 1.051998]],
    "deutan": [[0.367322, 0.860646, -0.227968], [0.280085, 0.672501, 0.047413],
               [-0.011820, 0.042940, 0.968881]],
    "tritan": [[1.255528, -0.076749, -0.178779], [-0.078411, 0.930809, 0.147602],
               [0.004733, 0.691367, 0.303900]],
}  # fmt: skip


def _linear(rgb) -> np.ndarray:
    c = np.asarray(rgb, float) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _lab(linear: np.ndarray) -> np.ndarray:
    m = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
    f = (m @ linear) / np.array([0.95047, 1.0, 1.08883])
    f = np.where(f > 0.008856, np.cbrt(f), 7.787 * f + 16 / 116)
    return np.array([116 * f[1] - 16, 500 * (f[0] - f[1]), 200 * (f[1] - f[2])])


def delta_e(a, b, vision: str | None = None) -> float:
    la, lb = _linear(a), _linear(b)
    if vision is not None:
        m = np.array(MACHADO[vision])
        la, lb = np.clip(m @ la, 0, 1), np.clip(m @ lb, 0, 1)
    return float(np.linalg.norm(_lab(la) - _lab(lb)))


def _rgb(colour: str) -> tuple[int, int, int]:
    if colour.startswith("#"):
        h = colour[1:]
        return tuple(int(h[i : i + 2], 16) for i in (0, 2, 4))
    parts = colour[colour.index("(") + 1 : colour.index(")")].split(",")
    return tuple(int(float(p)) for p in parts[:3])


def _trace_colours(fig: dict) -> set[tuple[int, int, int]]:
    out = set()
    for tr in fig["data"]:
        for part in ("line", "marker"):
            colour = (tr.get(part) or {}).get("color")
            if isinstance(colour, str):
                out.add(_rgb(colour))
    return out


def _figures() -> dict:
    traj = simulate(WalkerParams(), 10.0, 0.005)
    cycle = SimpleNamespace(y=traj.y[:50], dy=traj.dy[:50])
    gaits = [
        SimpleNamespace(y=0.97, dy=0.16, stable=True, spectral_radius=0.9, trajectory=cycle),
        SimpleNamespace(y=0.93, dy=0.0, stable=False, spectral_radius=1.3, trajectory=cycle),
    ]
    conv = SimpleNamespace(gait_index=0, converged_after_steps=10)
    return figures.build_figures(traj, gaits=gaits, convergence=conv)


@pytest.mark.parametrize("key", ["fig3", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9"])
def test_colours_sharing_a_figure_stay_apart_for_colour_blind_eyes(key):
    colours = sorted(_trace_colours(_figures()[key]))
    for a, b in itertools.combinations(colours, 2):
        for vision in MACHADO:
            assert delta_e(a, b, vision) >= MIN_DELTA_E, f"{key}: {a} vs {b} ({vision})"


def test_leg_1_red_and_leg_2_black_and_the_scene_markers_stay_apart():
    colours = {
        "leg 1": scene.LEG_RGB[1], "leg 2": scene.LEG_RGB[2], "mass": scene.MASS_RGB,
        "touchdown": scene.TOUCHDOWN_RGB, "take-off": scene.TAKEOFF_RGB, "push": scene.PUSH_RGB,
        "ground plane": (245, 245, 240),
    }  # fmt: skip
    for (na, a), (nb, b) in itertools.combinations(colours.items(), 2):
        for vision in MACHADO:
            assert delta_e(a, b, vision) >= MIN_DELTA_E, f"{na} vs {nb} ({vision})"
    assert delta_e(scene.LEG_RGB[1], scene.LEG_RGB[2], "protan") > 40


def test_the_check_catches_a_confusable_pair():
    green, orange = (44, 160, 44), (255, 127, 14)  # the old touchdown / take-off markers
    assert delta_e(green, orange) > 90  # far apart for normal vision
    assert delta_e(green, orange, "protan") < 10  # nearly the same for a protanope
