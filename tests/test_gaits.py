"""Periodic gaits: the assignment's gaits, fixed points, Floquet multipliers (two methods, two
sections), time-reversal symmetry, convergence of the assignment's run, basin, CLI."""

import json

import numpy as np
import pytest

from server.cli import main
from walker_core import (
    Basin,
    GaitConvergence,
    PeriodicGait,
    StartState,
    WalkerParams,
    basin_of_attraction,
    find_gaits,
    gait_of,
    return_map,
    simulate,
)
from walker_core import _gait_kernels as gk
from walker_core.gaits import eigenvalues_of, floquet_jacobian, section_multipliers

from .reference_step import scipy_attractor, scipy_brute_force_gaits, scipy_gait

ASSIGNMENT = WalkerParams()  # 68 deg, 10 kN/m, 810 J
OTHER = WalkerParams(touchdown_angle=69.0, stiffness=14000.0, energy=816.0)


@pytest.fixture(scope="module")
def gaits():
    return find_gaits(ASSIGNMENT)


@pytest.fixture(scope="module")
def other_gaits():
    return find_gaits(OTHER)


def test_assignment_has_one_stable_asymmetric_and_two_unstable_symmetric_gaits(gaits):
    assert len(gaits) == 3
    assert all(isinstance(g, PeriodicGait) for g in gaits)
    radii = [g.spectral_radius for g in gaits]
    assert radii == sorted(radii)
    stable = [g for g in gaits if g.stable]
    assert len(stable) == 1 and stable[0] is gaits[0]
    assert not gaits[0].symmetric and abs(gaits[0].dy) > 0.1
    assert all(g.symmetric and not g.stable for g in gaits[1:])
    g = gaits[0]
    # complex pair of multipliers, inside the unit circle
    assert g.eigenvalues[0] == np.conj(g.eigenvalues[1]) and abs(g.eigenvalues[0].imag) > 0.1


@pytest.fixture(scope="module")
def scipy_gaits():
    """The gaits of ASSIGNMENT and OTHER from the independent scipy step map
    (tests/reference_step.py): Newton from every walking state of an 8 x 8 grid."""
    out = {}
    for p in (ASSIGNMENT, OTHER):
        par = p.as_array()
        found = scipy_brute_force_gaits(par, p.energy)
        out[p] = [scipy_gait(par, p.energy, y, dy) for y, dy in found]
    return out


def test_every_gait_agrees_with_the_independent_scipy_map(gaits, other_gaits, scipy_gaits):
    """Same gaits (no more, no fewer) as a brute-force Newton on the scipy step map, with the same
    VLO state, step duration and length, double-support fraction and multipliers."""
    for p, gs in ((ASSIGNMENT, gaits), (OTHER, other_gaits)):
        ref = scipy_gaits[p]
        assert len(gs) == len(ref) > 0
        for g in gs:
            match = [r for r in ref if abs(r["y"] - g.y) < 1e-7 and abs(r["dy"] - g.dy) < 1e-7]
            assert len(match) == 1, (g, ref)
            r = match[0]
            # the scipy map is integrated at 1e-10 and its Newton stops at |P(s) - s| < 1e-9
            assert abs(g.y - r["y"]) < 1e-8 and abs(g.dy - r["dy"]) < 2e-8
            assert abs(g.dx - r["dx"]) < 1e-8
            assert abs(g.step_duration - r["step_duration"]) < 1e-8
            assert abs(g.step_length - r["step_length"]) < 1e-8
            assert abs(g.mean_speed - r["step_length"] / r["step_duration"]) < 1e-8
            assert abs(g.double_support_fraction - r["double_support_fraction"]) < 1e-8
            assert np.abs(np.array(g.eigenvalues) - np.array(r["eigenvalues"])).max() < 1e-6
            assert abs(g.spectral_radius - r["spectral_radius"]) < 1e-6
            assert g.stable == (r["spectral_radius"] < 1.0)
            assert g.symmetric == (abs(r["dy"]) < 1e-7)


def test_the_stable_gait_is_where_the_scipy_map_settles(gaits):
    """Forward iteration of the scipy map from the assignment's start (y = 0.97 m, dy = 0 at VLO)
    settles on gaits[0] (the README's 0.968514 m, +0.160419 m/s, rho = 0.894897)."""
    par = ASSIGNMENT.as_array()
    y, dy = scipy_attractor(par, ASSIGNMENT.energy, 0.97, 0.0)
    assert abs(gaits[0].y - y) < 1e-9 and abs(gaits[0].dy - dy) < 1e-8
    ref = scipy_gait(par, ASSIGNMENT.energy, y, dy)
    assert abs(gaits[0].spectral_radius - ref["spectral_radius"]) < 1e-6


def test_fixed_points_map_to_themselves_within_1e_10(gaits, other_gaits):
    for p, gs in ((ASSIGNMENT, gaits), (OTHER, other_gaits)):
        assert gs
        for g in gs:
            r = return_map(p, g.y, g.dy)
            assert r.ok
            assert abs(r.y - g.y) < 1e-10 and abs(r.dy - g.dy) < 1e-10
            assert abs(r.dx - g.dx) < 1e-10
            assert abs(r.duration - g.step_duration) < 1e-9
            assert g.residual < 1e-10


def test_multipliers_agree_between_two_jacobian_methods(gaits, other_gaits):
    """Richardson-extrapolated central differences (h = 1e-4, 5e-5) against plain central
    differences at h = 1e-5."""
    for p, gs in ((ASSIGNMENT, gaits), (OTHER, other_gaits)):
        par = p.as_array()
        for g in gs:

            def vlo(y, dy, p=p, par=par):
                r = gk.vlo_step(par, p.energy, y, dy, 1e-12, 1e-12)
                assert r[0] == gk.OK
                return np.array([r[1], r[2]])

            h = 1e-5
            jac = np.column_stack([
                (vlo(g.y + h, g.dy) - vlo(g.y - h, g.dy)) / (2 * h),
                (vlo(g.y, g.dy + h) - vlo(g.y, g.dy - h)) / (2 * h),
            ])  # fmt: skip
            plain = np.array(eigenvalues_of(jac))
            assert np.abs(plain - np.array(g.eigenvalues)).max() < 1e-6
            again = np.array(eigenvalues_of(floquet_jacobian(p, g.y, g.dy, h=2e-4)))
            assert np.abs(again - np.array(g.eigenvalues)).max() < 1e-6


def test_multipliers_are_the_same_on_the_apex_section(gaits, other_gaits):
    for p, gs in ((ASSIGNMENT, gaits), (OTHER, other_gaits)):
        for g in gs:
            apex = np.array(section_multipliers(p, g, "apex"))
            assert np.abs(apex - np.array(g.eigenvalues)).max() < 1e-6
    # ... while the fixed point's coordinates on the apex section differ from VLO
    g = gaits[0]
    r = return_map(ASSIGNMENT, g.y, g.dy, section="apex")
    assert abs(r.x_rel) > 1e-3 and abs(r.dy) < 1e-9
    again = return_map(ASSIGNMENT, r.y, 0.0, section="apex", x_rel=r.x_rel)
    assert abs(again.y - r.y) < 1e-10 and abs(again.x_rel - r.x_rel) < 1e-10


def _palindrome_error(p, g):
    n = 400
    traj = simulate(p, duration=g.step_duration, sample_dt=g.step_duration / n, start=g.start)
    assert len(traj.t) == n + 1
    return (
        float(np.abs(traj.y - traj.y[::-1]).max()),
        float(np.abs(traj.dy + traj.dy[::-1]).max()),
        float(np.abs(traj.dx - traj.dx[::-1]).max()),
    )


def test_symmetric_gait_is_time_reversal_symmetric(gaits):
    """A symmetric gait's step is a palindrome: y(T - t) = y(t), dy(T - t) = -dy(t)."""
    for g in gaits[1:]:
        ey, edy, edx = _palindrome_error(ASSIGNMENT, g)
        assert ey < 1e-9 and edy < 1e-9 and edx < 1e-9
    ey, edy, _ = _palindrome_error(ASSIGNMENT, gaits[0])  # the asymmetric gait is not
    assert max(ey, edy) > 1e-3


def test_gait_fields_and_trajectory(gaits):
    for g in gaits:
        traj = g.trajectory
        assert traj.sample_dt == 1e-3 and traj.status == "completed"
        assert len(traj.t) == int(np.floor(g.step_duration / 1e-3 * (1 + 1e-12))) + 1
        assert abs(traj.y[0] - g.y) < 1e-12 and abs(traj.dy[0] - g.dy) < 1e-12
        assert abs(g.mean_speed - g.step_length / g.step_duration) < 1e-12
        assert abs(g.mean_speed - traj.metrics.mean_speed) < 1e-6
        assert 0.0 < g.double_support_fraction < 1.0
        assert 0.5 < g.peak_vertical_force < 3.0
        # ... and it is the largest k (l0 - l) y / l of a standing leg, recomputed from the path
        p = g.params
        peaks = []
        for leg in traj.legs:
            on = leg.in_contact
            length = np.hypot(traj.x[on] - leg.foot_x[on], traj.y[on])
            peaks.append((p.stiffness * (p.rest_length - length) * traj.y[on] / length).max())
        assert abs(g.peak_vertical_force - max(peaks) / p.body_weight) < 1e-9
        assert len(traj.events) == 2  # one touchdown, one take-off
        d = g.to_dict()
        json.dumps(d, allow_nan=False)
        assert d["eigenvalues"][0].keys() == {"re", "im"}
        assert "trajectory" not in d
        with_traj = g.to_dict(include_trajectory=True)
        assert len(with_traj["trajectory"]["t"]) == len(traj.t)


def test_assignment_run_converges_to_the_stable_gait(gaits):
    traj = simulate(ASSIGNMENT, duration=100.0)
    last = traj.vlo
    # the VLO states settle on the stable asymmetric gait ...
    assert abs(last.y[-1] - gaits[0].y) < 1e-8 and abs(last.dy[-1] - gaits[0].dy) < 1e-8
    conv = gait_of(traj, gaits)
    assert isinstance(conv, GaitConvergence)
    assert conv.gait is gaits[0] and conv.gait_index == 0 and conv.converged
    assert len(conv.distances) == len(last.y)
    n = conv.converged_after_steps
    assert 10 < n < len(last.y)
    assert (conv.distances[n - 1 :] < conv.tolerance).all()
    assert conv.distances[n - 2] >= conv.tolerance
    json.dumps(conv.to_dict(), allow_nan=False)
    # default gaits argument runs the search itself
    assert gait_of(traj).gait_index == 0


def test_gait_of_a_short_or_failed_run():
    short = simulate(ASSIGNMENT, duration=1.0)
    conv = gait_of(short)
    assert conv.gait is not None and not conv.converged and conv.converged_after_steps is None
    none = gait_of(simulate(ASSIGNMENT, duration=1.0), gaits=[])
    assert none.gait is None and none.gait_index is None and len(none.distances) == 0


def test_a_start_on_an_unstable_gait_leaves_it(gaits):
    g = gaits[-1]
    start = StartState(x=0.0, y=g.y + 1e-6, dy=g.dy)
    traj = simulate(ASSIGNMENT, duration=30.0, start=start)
    conv = gait_of(traj, [g])
    assert conv.distances[0] < 1e-4  # starts on it ...
    assert traj.status != "completed" or conv.distances[-1] > 1e-3  # ... and leaves it


def test_no_gait_where_the_walker_cannot_walk():
    assert find_gaits(WalkerParams(touchdown_angle=60.0, stiffness=30000.0, energy=816.0)) == []


def _steps_to_converge(p, y, dy, gait, max_steps, tolerance):
    """The basin's rule restated on `simulate` runs: walking steps (one touchdown, one take-off,
    no flight, alternating stance legs) from the VLO state (y, dy) until a VLO state lies within
    `tolerance` of the gait; -1 if that takes more than max_steps or a step is not walking, -2 if
    (y, dy) is not a VLO state at this energy."""
    m, k, l0, g = p.mass, p.stiffness, p.rest_length, p.gravity
    if y >= l0 or 2 * (p.energy - m * g * y - 0.5 * k * (l0 - y) ** 2) / m - dy * dy <= 0:
        return -2
    if np.hypot(y - gait.y, dy - gait.dy) < tolerance:
        return 0
    start = StartState(x=0.0, y=y, dy=dy, foot_1=0.0, foot_2=None)
    traj = simulate(p, duration=1.2 * max_steps, sample_dt=0.5, start=start)
    events, t_prev = list(traj.events), 0.0
    for n, (t, yv, dyv, leg) in enumerate(
        zip(traj.vlo.t, traj.vlo.y, traj.vlo.dy, traj.vlo.stance_leg, strict=True), start=1
    ):
        if n > max_steps:
            return -1
        step = [(e.kind, e.leg) for e in events if t_prev < e.t < t]
        if step != [("touchdown", 2 if n % 2 else 1), ("takeoff", 1 if n % 2 else 2)]:
            return -1
        assert leg == (2 if n % 2 else 1)
        if np.hypot(yv - gait.y, dyv - gait.dy) < tolerance:
            return n
        t_prev = t
    return -1


def test_basin_of_the_stable_gait(gaits, tmp_path):
    """The basin on 21 x 21 starts equals the basin's rule applied to `simulate` runs from each
    start (independent of the basin kernel; the engine is checked against scipy elsewhere)."""
    n, max_steps = 21, 120
    basin = basin_of_attraction(ASSIGNMENT, gaits[0], n=n, max_steps=max_steps)
    assert isinstance(basin, Basin)
    assert basin.steps.shape == (n, n)
    assert basin.steps[10, 10] == 0  # the centre is the fixed point
    assert np.allclose(basin.y_values, np.linspace(gaits[0].y - 0.02, gaits[0].y + 0.02, n))
    assert np.allclose(basin.dy_values, np.linspace(gaits[0].dy - 0.2, gaits[0].dy + 0.2, n))
    expected = np.array([
        [_steps_to_converge(ASSIGNMENT, y, dy, gaits[0], max_steps, basin.tolerance)
         for y in basin.y_values]
        for dy in basin.dy_values
    ])  # fmt: skip
    # the kernel integrates at rtol 1e-10, simulate at 1e-12: a start on the edge may differ
    differ = basin.steps != expected
    assert differ.sum() <= 2, np.argwhere(differ)
    valid = expected != -2
    fraction = (expected >= 0).sum() / valid.sum()
    assert abs(basin.fraction - fraction) <= 2 / valid.sum()
    assert 0.15 < fraction < 0.25  # 84 of 441 (19.0 %), no start differing, when written
    assert basin.converged.sum() > 1
    unstable = basin_of_attraction(ASSIGNMENT, gaits[2], n=11, max_steps=60)
    assert unstable.fraction < 0.1
    png = tmp_path / "basin.png"
    basin.save_png(png)
    assert png.read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(ValueError, match="n = "):
        basin_of_attraction(ASSIGNMENT, gaits[0], n=1)


def test_basin_fraction_counts_only_valid_starts(gaits):
    """A box reaching past what the energy allows (|dy| too large, leg longer than l0): those
    starts are -2 and left out of the fraction, as the rule restated on simulate says."""
    g = gaits[0]
    basin = basin_of_attraction(ASSIGNMENT, g, y_radius=0.04, dy_radius=1.2, n=11, max_steps=60)
    expected = np.array([
        [_steps_to_converge(ASSIGNMENT, y, dy, g, 60, basin.tolerance) for y in basin.y_values]
        for dy in basin.dy_values
    ])  # fmt: skip
    invalid = expected == -2
    assert 0 < invalid.sum() < invalid.size
    assert np.array_equal(basin.steps == -2, invalid)
    assert (basin.steps != expected).sum() <= 1
    assert (expected >= 0).sum() > 0
    assert basin.fraction == pytest.approx((basin.steps >= 0).sum() / (~invalid).sum(), abs=1e-12)
    assert abs(basin.fraction - (expected >= 0).sum() / (~invalid).sum()) <= 1 / (~invalid).sum()


def test_cli_gaits_prints_the_table(capsys, tmp_path):
    out = tmp_path / "gaits.json"
    code = main(["gaits", "--convergence", "100", "--json", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "3 periodic gait(s) (3 walking, 0 running; searched: walking and running)" in text
    assert "converges to gait 0 after" in text
    data = json.loads(out.read_text())
    assert len(data) == 3 and data[0]["stable"] is True


def test_cli_gaits_bad_argument(capsys):
    assert main(["gaits", "--touchdown-angle", "95"]) == 2
    err = capsys.readouterr().err.strip()
    assert "touchdown_angle" in err and len(err.splitlines()) == 1


@pytest.mark.parametrize(("length", "mass", "gravity"), [(0.01, 160.0, 9.81), (2.0, 8000.0, 1.62)])
def test_dynamically_similar_walkers_have_the_same_gaits(gaits, length, mass, gravity):
    """Scaling l0, m and g (k and E scaled to match) scales the gaits and keeps the multipliers."""
    time = np.sqrt(length * 9.81 / gravity)
    m = mass / 80.0
    k = 10000.0 * m / time**2
    energy = 810.0 * m * length**2 / time**2
    p = WalkerParams(rest_length=length, mass=mass, gravity=gravity, stiffness=k, energy=energy)
    scaled = find_gaits(p)
    assert len(scaled) == len(gaits)
    for a, b in zip(scaled, gaits, strict=True):
        assert np.abs(np.array(a.eigenvalues) - np.array(b.eigenvalues)).max() < 1e-6
        assert abs(a.y / length - b.y) < 1e-9 and abs(a.dy * time / length - b.dy) < 1e-8
        assert abs(a.step_duration / time - b.step_duration) < 1e-9
        assert a.stable == b.stable and a.symmetric == b.symmetric
        r = return_map(p, a.y, a.dy)
        assert abs(r.y - a.y) < 1e-9 * length
