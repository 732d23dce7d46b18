"""Running gaits: the flight-apex return map, its fixed points and their multiplier.

Checks: fixed points map to themselves; the stance of a running gait is time-symmetric; the
multiplier does not depend on the Poincare section (flight apex, touchdown, VLO); forward
simulation converges to a stable gait at the predicted rate and leaves an unstable one; the
search finds every fixed point a dense brute-force scan finds; agreement with an independent
scipy `solve_ivp` reference (fixed points by root finding, multipliers from the variational
equations with the take-off saltation), written here.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from walker_core import (
    PeriodicGait,
    StartState,
    WalkerParams,
    find_gaits,
    running_return_map,
    simulate,
)
from walker_core import _gait_kernels as gk
from walker_core import _running_kernels as rk
from walker_core.running import running_gait_rows, running_multiplier

CLASSIC = WalkerParams(touchdown_angle=68.0, stiffness=20_000.0, energy=1784.8)  # 1 m @ 5 m/s
CASES = [
    pytest.param(68.0, 20_000.0, 1784.8, id="classic-68"),
    pytest.param(67.0, 20_000.0, 1784.8, id="classic-67"),
    pytest.param(60.0, 15_000.0, 2200.0, id="60deg-15kN"),
    pytest.param(75.5, 5_000.0, 816.0, id="walking-energy"),
    pytest.param(63.0378878827, 10_651.4164931, 1734.10164832, id="apex-just-above-touchdown"),
]


@pytest.fixture(scope="module")
def classic():
    return find_gaits(CLASSIC, kind="running")


# ----- the independent reference (scipy only; the model's rules restated) ----------------------


def _reference_step(alpha_deg, k, energy, y0, m=80.0, l0=1.0, g=9.81):
    """(next apex height, dP/dy0 from the variational equations) of one running step from a flight
    apex at y0, integrated with solve_ivp(DOP853, rtol = atol = 1e-12) in the stance leg's frame
    (foot at the origin). The flights are parabolas. None if the stance is not a single-leg
    stance followed by flight."""
    alpha = math.radians(alpha_deg)
    y_td = l0 * math.sin(alpha)
    dx = math.sqrt(2.0 * (energy - m * g * y0) / m)
    dy_td = -math.sqrt(2.0 * g * (y0 - y_td))
    s0 = np.zeros(20)
    s0[:4] = (-l0 * math.cos(alpha), y_td, dx, dy_td)
    phi0 = np.eye(4)
    s0[4:] = phi0.ravel()
    # tangent of the touchdown state w.r.t. y0: position fixed, speeds from the energy
    tangent0 = np.array([0.0, 0.0, -g / dx, g / dy_td])

    def rhs(_t, s):
        x, y, vx, vy = s[:4]
        r = math.hypot(x, y)
        q = k / m * (l0 / r - 1.0)
        out = np.empty(20)
        out[:4] = (vx, vy, q * x, q * y - g)
        dq = -k / m * l0 / r**3  # d(q)/dr * (1/r)
        a_r = np.array([[q + dq * x * x, dq * x * y], [dq * x * y, q + dq * y * y]])
        jac = np.zeros((4, 4))
        jac[0, 2] = jac[1, 3] = 1.0
        jac[2:, :2] = a_r
        out[4:] = (jac @ s[4:].reshape(4, 4)).ravel()
        return out

    def takeoff(_t, s):
        return math.hypot(s[0], s[1]) - l0

    takeoff.terminal = True
    takeoff.direction = 1.0

    def other_leg(_t, s):  # the swinging leg touches down if y falls through y_td in stance
        return s[1] - y_td

    other_leg.direction = -1.0  # (not terminal: the start on the surface counts as a crossing)
    sol = solve_ivp(rhs, (0.0, 5.0), s0, method="DOP853", rtol=1e-12, atol=1e-12,
                    events=(takeoff, other_leg))  # fmt: skip
    if np.any(sol.t_events[1] > 1e-9) or not sol.t_events[0].size:
        return None
    s = sol.y_events[0][0]
    x, y, vx, vy = s[:4]
    if vy <= 0.0:
        return None
    f = rhs(0.0, s)[:4]
    grad = np.array([x, y, 0.0, 0.0]) / math.hypot(x, y)
    tangent = s[4:].reshape(4, 4) @ tangent0
    tangent = tangent - f * (grad @ tangent) / (grad @ f)  # saltation at take-off (time shift)
    y1 = y + vy * vy / (2.0 * g)
    dy1 = tangent[1] + vy * tangent[3] / g
    return y1, dy1


# ----- the map --------------------------------------------------------------------------------


def test_return_map_validates_the_apex_height():
    y_td = CLASSIC.touchdown_height
    for bad in (y_td, y_td - 0.1, CLASSIC.energy / CLASSIC.body_weight, 5.0):
        with pytest.raises(ValueError, match="y = .* out of range: a flight apex needs"):
            running_return_map(CLASSIC, bad)
    with pytest.raises(ValueError, match="no flight apex at energy"):
        running_return_map(WalkerParams(energy=700.0), 0.95)
    with pytest.raises(ValueError, match="y must be a finite number"):
        running_return_map(CLASSIC, float("nan"))


def test_return_map_outcomes():
    step = running_return_map(CLASSIC, 1.0)
    assert step.ok and step.touchdowns == 1 and step.double_support_time == 0.0
    assert step.duration == pytest.approx(step.stance_time + step.flight_time, abs=1e-12)
    assert 0.9 < step.y < 1.0 and step.length > 0.0
    # energy: the apex speed follows from the apex height
    assert 0.5 * 80 * step.dx**2 + 80 * 9.81 * step.y == pytest.approx(CLASSIC.energy, abs=1e-7)
    # steep legs at a walking energy: the apex is low, the mass vaults and bounces backwards
    assert running_return_map(WalkerParams(energy=810.0), 1.0).outcome == "reversed"
    # a low apex after a flat stance: the next apex is below the touchdown height -> fell there
    flat = WalkerParams(touchdown_angle=30.0, stiffness=3_000.0, energy=1500.0)
    fell = running_return_map(flat, 0.5588)
    assert fell.outcome == "fell" and fell.y < flat.touchdown_height
    assert set(step.to_dict()) >= {"y", "dx", "duration", "length", "outcome", "stance_time"}


def test_double_support_in_stance_is_mixed():
    """A slow, soft stance in which the mass vaults above the touchdown height and comes back
    down before the leg extends: the other leg touches down (double support), not a running
    step (rare: 6 of 20,000 random states)."""
    p = WalkerParams(touchdown_angle=65.209, stiffness=7239.0, energy=791.439)
    r = running_return_map(p, 0.908044)
    assert r.outcome == "mixed" and r.touchdowns == 2 and r.double_support_time > 0.1
    assert math.isnan(r.y) and r.flight_time > 0.0


# ----- fixed points and multipliers --------------------------------------------------------------


def test_classic_case_has_a_stable_and_an_unstable_running_gait(classic):
    assert [g.kind for g in classic] == ["running", "running"]
    stable, unstable = classic
    assert stable.stable and not unstable.stable
    assert stable.y == pytest.approx(0.940267, abs=1e-6)
    assert stable.eigenvalues[0].real == pytest.approx(-0.161308, abs=1e-6)
    assert unstable.eigenvalues[0].real == pytest.approx(1.686968, abs=1e-6)
    for g in classic:
        assert isinstance(g, PeriodicGait) and len(g.eigenvalues) == 1
        assert g.eigenvalues[0].imag == 0.0 and g.spectral_radius == abs(g.eigenvalues[0])
        assert g.dy == 0.0 and g.double_support_fraction == 0.0 and g.symmetric
        assert 0.0 < g.duty_factor < 0.5 and 0.0 < g.flight_fraction < 1.0
        assert g.duty_factor == pytest.approx(0.5 * (1.0 - g.flight_fraction), abs=1e-9)
        assert g.trajectory.gait == "running" and g.trajectory.status == "completed"
        assert g.peak_vertical_force > 1.0
        d = g.to_dict()
        assert d["kind"] == "running" and len(d["eigenvalues"]) == 1
        assert g.start.feet == (None, None)


def test_fixed_points_map_to_themselves_within_1e_10(classic):
    for g in classic:
        step = running_return_map(CLASSIC, g.y)
        assert step.ok
        assert abs(step.y - g.y) < 1e-10
        assert step.duration == pytest.approx(g.step_duration, abs=1e-12)


def test_stance_is_time_symmetric(classic):
    """Touchdown and take-off angles are equal, and y(t) is symmetric about mid-stance (the whole
    apex-to-apex step is a palindrome about its middle)."""
    for g in classic:
        step = running_return_map(CLASSIC, g.y)
        assert step.takeoff_angle == pytest.approx(CLASSIC.touchdown_angle, abs=1e-7)
        n = 2000
        traj = simulate(CLASSIC, g.step_duration, g.step_duration / n, start=g.start)
        assert len(traj.y) == n + 1
        assert np.max(np.abs(traj.y - traj.y[::-1])) < 1e-9
        assert np.max(np.abs(traj.dy + traj.dy[::-1])) < 1e-9
        td, to = traj.events[0], traj.events[1]
        assert (td.kind, to.kind) == ("touchdown", "takeoff")
        assert 0.5 * (td.t + to.t) == pytest.approx(0.5 * g.step_duration, abs=1e-10)


def test_multiplier_two_difference_steps_agree(classic):
    for g in classic:
        lam = g.eigenvalues[0].real
        assert running_multiplier(CLASSIC, g.y, h=2e-4) == pytest.approx(lam, abs=1e-6)
        ok, _, plain = rk.multiplier(CLASSIC.as_array(), CLASSIC.energy, g.y, 2e-5, 1e-12)
        assert ok and plain == pytest.approx(lam, abs=1e-6)


def test_multiplier_is_the_same_on_the_touchdown_section(classic):
    """The touchdown section (y = l0 sin(alpha) going down, state dy there), measured with
    `simulate`'s touchdown events from apexes at y* +- h."""
    h = 1e-5
    for g in classic:
        td = []
        for sign in (1.0, -1.0):
            start = StartState(x=0.0, y=g.y + sign * h, dy=0.0, foot_1=None, foot_2=None)
            traj = simulate(CLASSIC, 2.5 * g.step_duration, 0.01, start=start)
            downs = [e for e in traj.events if e.kind == "touchdown"]
            td.append((downs[0].dy, downs[1].dy))
        lam = (td[0][1] - td[1][1]) / (td[0][0] - td[1][0])
        assert lam == pytest.approx(g.eigenvalues[0].real, abs=1e-6)


def test_multiplier_is_the_same_on_the_vlo_section(classic):
    """The walking section (VLO: single support, mass over the foot) also cuts a running gait,
    in mid-stance; its 2 x 2 map has the running multiplier and 0 (the flight apex squeezes the
    section's two dimensions into one)."""
    par = CLASSIC.as_array()
    for g in classic:
        vlo_y, vlo_dy = g.trajectory.vlo.y[0], g.trajectory.vlo.dy[0]
        h = 1e-5
        jac = np.empty((2, 2))
        for col in range(2):
            e = np.array([h, 0.0]) if col == 0 else np.array([0.0, h])
            plus = gk.vlo_step(par, CLASSIC.energy, vlo_y + e[0], vlo_dy + e[1], 1e-12, 1e-12)
            minus = gk.vlo_step(par, CLASSIC.energy, vlo_y - e[0], vlo_dy - e[1], 1e-12, 1e-12)
            assert plus[0] == minus[0] == gk.RUNNING
            jac[:, col] = (np.array(plus[1:3]) - np.array(minus[1:3])) / (2 * h)
        ev = sorted(np.linalg.eigvals(jac), key=abs)
        assert abs(ev[0]) < 1e-5
        assert ev[1].real == pytest.approx(g.eigenvalues[0].real, abs=1e-5)


def _vlo_errors(gait, dy0, steps):
    """|y - y*| at each VLO (mid-stance) crossing of a run from the apex y* + dy0."""
    start = StartState(x=0.0, y=gait.y + dy0, dy=0.0, foot_1=None, foot_2=None)
    traj = simulate(CLASSIC, steps * gait.step_duration, 0.01, start=start)
    y_star = gait.trajectory.vlo.y[0]
    return traj, np.asarray(traj.vlo.y) - y_star


def test_forward_simulation_converges_at_the_predicted_rate():
    p = CLASSIC.replace(touchdown_angle=68.5)  # a slower, oscillating convergence
    (gait,) = [g for g in find_gaits(p, kind="running") if g.stable]
    lam = gait.eigenvalues[0].real
    assert -0.7 < lam < -0.5
    start = StartState(x=0.0, y=gait.y + 1e-4, dy=0.0, foot_1=None, foot_2=None)
    traj = simulate(p, 40 * gait.step_duration, 0.01, start=start)
    err = np.asarray(traj.vlo.y) - gait.trajectory.vlo.y[0]
    assert traj.status == "completed" and traj.gait == "running"
    ratios = [b / a for a, b in zip(err, err[1:], strict=False) if 1e-9 < abs(a) < 1e-5]
    assert len(ratios) >= 5
    assert all(abs(r - lam) < 1e-3 for r in ratios)
    assert abs(err[-1]) < 1e-10


def test_forward_simulation_leaves_an_unstable_gait(classic):
    gait = classic[1]
    lam = gait.eigenvalues[0].real
    traj, err = _vlo_errors(gait, 1e-8, 40)
    ratios = [b / a for a, b in zip(err, err[1:], strict=False) if 1e-7 < abs(a) < 1e-5]
    assert len(ratios) >= 3
    assert all(abs(r - lam) < 1e-3 for r in ratios)
    assert np.max(np.abs(err)) > 1e-2  # it has left the gait


# ----- completeness and the reference -----------------------------------------------------------


@pytest.mark.parametrize(
    "alpha,k,energy",
    [(68.0, 20_000.0, 1784.8), (60.0, 15_000.0, 2200.0), (76.4351, 6847.2, 2040.41),
     (66.35, 20_000.0, 1784.8), (75.5, 5_000.0, 816.0),
     (63.0378878827, 10651.4164931, 1734.10164832), (79.518938, 5549.917115, 2363.602772)],
)  # fmt: skip
def test_search_finds_every_fixed_point_of_a_dense_scan(alpha, k, energy):
    """Brute force: 20,000 heights uniform over the admissible range, every sign change of
    P(y) - y refined. (76.4351 deg has a fixed point next to the edge where steps reverse; 66.35
    deg two close fixed points near the fold where they are born; 63.04 deg a fixed point 0.12 mm
    above the touchdown height, whose neighbours 0.1 mm above fall at the next apex; 79.52 deg one
    on a 12 mm island of running steps between steps that fall in stance and steps that reverse,
    narrower than the scan spacing there.)"""
    p = WalkerParams(touchdown_angle=alpha, stiffness=k, energy=energy)
    par = p.as_array()
    lo, hi = rk.running_height_range(par, energy)
    ys = np.linspace(lo, hi, 20_000)
    g = np.array([rk._residual(par, energy, y, 1e-9)[1] for y in ys])
    brute = []
    row = np.empty(rk.N_COLS)
    for i in np.flatnonzero(
        np.isfinite(g[:-1]) & np.isfinite(g[1:]) & ((g[:-1] > 0) != (g[1:] > 0))
    ):
        ok, yr = rk._bracket(par, energy, ys[i], ys[i + 1], g[i], g[i + 1], 1e-9, 1e-10)
        if ok and rk.polish(par, energy, yr, 1e-12, 1e-11, row):
            brute.append(row[rk.COL_Y])
    rows, _ = running_gait_rows(p)
    found = sorted(r.y for r in rows)
    assert brute, "the case should have running gaits"
    assert len(found) == len(brute)
    assert np.allclose(found, sorted(brute), atol=1e-9)


@pytest.mark.parametrize("alpha,k,energy", CASES)
def test_fixed_points_and_multipliers_match_the_scipy_reference(alpha, k, energy):
    p = WalkerParams(touchdown_angle=alpha, stiffness=k, energy=energy)
    gaits = find_gaits(p, kind="running")
    assert gaits
    for g in gaits:
        y_ref = brentq(lambda y: _reference_step(alpha, k, energy, y)[0] - y,
                       g.y - 1e-4, g.y + 1e-4, xtol=1e-14, rtol=1e-15)  # fmt: skip
        assert abs(g.y - y_ref) < 1e-8
        _, lam_ref = _reference_step(alpha, k, energy, y_ref)
        assert abs(g.eigenvalues[0].real - lam_ref) < 1e-6


def test_classic_stable_band_of_touchdown_angles():
    """The classic case runs stably for 66.31 < alpha < 68.85 deg (README): the band begins at
    the fold where a stable and an unstable gait are born (multiplier +1) and ends where the
    stable one's multiplier passes -1 (period doubling)."""

    def stable(alpha):
        rows, _ = running_gait_rows(CLASSIC.replace(touchdown_angle=alpha))
        return [r for r in rows if r.spectral_radius < 1.0]

    assert not stable(66.25) and not stable(68.9)
    assert stable(66.35) and stable(68.8)
    born = stable(66.31)
    assert len(born) == 1 and born[0].multiplier > 0.9
    assert stable(68.85)[0].multiplier < -0.99


def test_find_gaits_kinds():
    both = find_gaits(CLASSIC)
    assert [g.kind for g in both] == sorted(
        (g.kind for g in both), key=("walking", "running").index
    )
    assert [g.y for g in find_gaits(CLASSIC, kind="running")] == [
        g.y for g in both if g.kind == "running"
    ]
    assert all(g.kind == "walking" for g in find_gaits(WalkerParams(), kind="walking"))
    with pytest.raises(ValueError, match="kind = 'jogging' is not known"):
        find_gaits(CLASSIC, kind="jogging")


def test_gait_of_recognises_a_running_gait(classic):
    """The classic start (apex 1 m at 5 m/s) runs onto the stable running gait: `gait_of` compares
    the run's mid-stance (VLO) states with the running gait's."""
    from walker_core import gait_of

    start = StartState(x=0.0, y=1.0, dy=0.0, foot_1=None, foot_2=None)
    traj = simulate(CLASSIC, 20.0, 0.01, start=start)
    conv = gait_of(traj, classic)
    assert traj.gait == "running" and conv.gait is classic[0] and conv.converged
    assert conv.converged_after_steps < 20
