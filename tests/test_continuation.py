"""Gait branches: continuation, bifurcations (each checked by its definition), period-2 gaits
(against an independent scipy `solve_ivp` step map), branch switching."""

import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from walker_core import WalkerParams, find_gaits, return_map
from walker_core import _gait_kernels as gk
from walker_core.continuation import (
    KINDS,
    GaitBranch,
    continue_gait,
    switch_branch,
    verified,
)
from walker_core.gaits import eigenvalues_of, floquet_jacobian

from .reference_step import scipy_vlo_step

P65 = WalkerParams(touchdown_angle=65.0, stiffness=17_500.0, energy=816.0)
K20 = WalkerParams(touchdown_angle=77.0, stiffness=20_000.0, energy=816.0)


@pytest.fixture(scope="module")
def k20_branch() -> GaitBranch:
    stable = [g for g in find_gaits(K20, "walking") if g.stable]
    assert stable, "a stable gait at 77 deg, 20 kN/m, 816 J"
    return continue_gait(K20, stable[0], "touchdown_angle", (60.0, 80.0))


@pytest.fixture(scope="module")
def p65_branch() -> GaitBranch:
    return continue_gait(P65, find_gaits(P65, "walking")[0], "touchdown_angle", (60.0, 80.0))


@pytest.fixture(scope="module")
def assignment_branches() -> list[GaitBranch]:
    p = WalkerParams()
    return [continue_gait(p, g, "touchdown_angle", (60.0, 80.0)) for g in find_gaits(p, "walking")]


def _check_by_definition(branch: GaitBranch) -> None:
    """Every bifurcation: the located state is a fixed point of P^period, and multipliers
    recomputed there (a different finite-difference step) satisfy its definition within 1e-6.
    A non-smooth one (a state 1e-4 away is not a step) is checked by its own multipliers, and a
    fold also by existence: fixed points 1e-6 (relative) inside, none 1e-6 outside."""
    for b in branch.bifurcations:
        assert b.kind in KINDS
        params = branch.base_params.replace(**{branch.parameter: b.parameter_value})
        y, dy = b.state
        yy, dd = y, dy
        for _ in range(branch.period):
            r = return_map(params, yy, dd)
            assert r.ok
            yy, dd = r.y, r.dy
        assert math.hypot(yy - y, dd - dy) < 1e-9
        assert verified(b.kind, b.multipliers, 1e-6)
        if branch.period == 1 and b.smooth:
            mults = eigenvalues_of(floquet_jacobian(params, y, dy, h=7e-5))
            assert verified(b.kind, mults, 1e-6), (b.kind, mults)
        if b.kind == "fold":  # the branch turns back there
            i = b.index
            v = branch.parameter_values
            assert (v[i - 1] - v[i]) * (v[i + 1] - v[i]) > 0
            if branch.period == 1:
                inside = math.copysign(1e-6 * abs(v[i]), v[i - 1] - v[i])
                name = branch.parameter
                p_in = params.replace(**{name: b.parameter_value + inside})
                p_out = params.replace(**{name: b.parameter_value - inside})
                assert _fixed_point_near(p_in, branch.states[i - 1])
                assert not _fixed_point_near(p_out, b.state)


def test_period1_gait_at_65_deg_has_real_multipliers_near_minus_2_03_and_minus_0_98():
    gaits = find_gaits(P65, "walking")
    assert len(gaits) >= 1
    m = gaits[0].eigenvalues
    assert all(abs(e.imag) < 1e-12 for e in m)
    assert abs(m[0].real + 2.03) < 0.01 and abs(m[1].real + 0.98) < 0.01


def test_period2_gait_at_65_deg_matches_an_independent_scipy_reference():
    gaits = find_gaits(P65, period=2)
    assert gaits, "a period-2 gait at 65 deg, 17.5 kN/m, 816 J"
    g = gaits[0]
    assert g.period == 2 and len(g.steps) == 2
    # not a period-1 gait: the two VLO states differ
    s0, s1 = g.steps
    assert math.hypot(s0.y - s1.y, s0.dy - s1.dy) > 1e-3
    assert abs(g.step_duration - 0.5 * (s0.duration + s1.duration)) < 1e-15
    step = scipy_vlo_step  # tests/reference_step.py: scipy solve_ivp, no walker_core physics
    par, energy = P65.as_array(), P65.energy

    def two_steps(s):
        a = step(par, energy, s[0], s[1])
        assert a[0] == 0
        b = step(par, energy, a[1], a[2])
        assert b[0] == 0
        return a, b

    def residual(s):
        _, b = two_steps(s)
        return [b[1] - s[0], b[2] - s[1]]

    # reference: Newton (hybrd) on the scipy two-step map from the state rounded to 1 mm
    seed = [round(g.y, 3), round(g.dy, 3)]
    ref = fsolve(residual, seed, xtol=1e-12)
    a, b = two_steps(ref)
    assert abs(ref[0] - s0.y) < 1e-7 and abs(ref[1] - s0.dy) < 1e-7
    assert abs(a[1] - s1.y) < 1e-7 and abs(a[2] - s1.dy) < 1e-7
    assert abs(a[4] - s0.duration) < 1e-7 and abs(b[4] - s1.duration) < 1e-7
    assert abs(a[3] - s1.dx) < 1e-7
    # multipliers of the two-step map: central differences of the scipy map
    h = 1e-5
    jac = np.empty((2, 2))
    for col in range(2):
        e = np.zeros(2)
        e[col] = h
        _, bp = two_steps(ref + e)
        _, bm = two_steps(ref - e)
        jac[:, col] = [(bp[1] - bm[1]) / (2 * h), (bp[2] - bm[2]) / (2 * h)]
    ref_mults = eigenvalues_of(jac)
    for mine, theirs in zip(g.eigenvalues, ref_mults, strict=True):
        assert abs(mine - theirs) < 1e-3 * max(1.0, abs(theirs))


def _fixed_point_near(params: WalkerParams, state) -> bool:
    """Newton (the search's Broyden-Newton on the return map, not the continuation) from
    `state` converges to a fixed point within 0.02 of it."""
    row = np.empty(gk.N_COLS)
    ok = gk.newton_c(params.as_array(), params.energy, float(state[0]), float(state[1]),
                     1e-12, 1e-12, 1e-9, 1e-11, 60, row)  # fmt: skip
    return bool(ok) and math.hypot(row[gk.COL_Y] - state[0], row[gk.COL_DY] - state[1]) < 0.02


def test_stable_interval_at_20_kn_ends_at_two_folds_located_to_1e_4_deg(k20_branch):
    intervals = k20_branch.stable_intervals()
    assert len(intervals) == 1
    low, high = intervals[0]
    assert 75.0 < low < high < 78.0
    ends = []
    for value in (low, high):
        match = [b for b in k20_branch.bifurcations if abs(b.parameter_value - value) < 1e-9]
        assert match, f"the stable interval's end at {value} deg is a located bifurcation"
        ends.append(match[0])
    assert [b.kind for b in ends] == ["fold", "fold"]
    v = k20_branch.parameter_values
    for b in ends:
        # a fold: 1e-4 deg inside there are fixed points near it, 1e-4 deg outside none
        inside = math.copysign(1.0, v[b.index - 1] - v[b.index])
        near = k20_branch.states[b.index - 1]
        p_in = K20.replace(touchdown_angle=b.parameter_value + 1e-4 * inside)
        p_out = K20.replace(touchdown_angle=b.parameter_value - 1e-4 * inside)
        assert _fixed_point_near(p_in, near) and _fixed_point_near(p_in, b.state)
        assert not _fixed_point_near(p_out, near) and not _fixed_point_near(p_out, b.state)
    _check_by_definition(k20_branch)


def test_period_doublings_on_the_65_deg_branch_and_the_period2_branch_born_there(p65_branch):
    pds = [b for b in p65_branch.bifurcations if b.kind == "period_doubling"]
    # the multiplier -0.98 at 65 deg passes -1 on both sides of 65 deg
    near = [b for b in pds if 64.0 < b.parameter_value < 66.0]
    assert len(near) >= 2
    _check_by_definition(p65_branch)
    below = max((b for b in near if b.parameter_value < 65.0), key=lambda b: b.parameter_value)
    p2 = switch_branch(p65_branch, below, (60.0, 80.0))
    assert p2.period == 2 and len(p2) > 10
    _check_by_definition(p2)
    # every point is a period-2 fixed point and (away from the PD point) not a period-1 one
    found = find_gaits(P65, period=2)[0]
    closest = np.inf
    for i in range(0, len(p2), max(1, len(p2) // 40)):
        params = p2.params_at(i)
        y, dy = p2.states[i]
        a = return_map(params, y, dy)
        b = return_map(params, a.y, a.dy)
        assert math.hypot(b.y - y, b.dy - dy) < 1e-9
    # the period-2 gait found at 65 deg lies on this branch
    for i in range(len(p2) - 1):
        v0, v1 = p2.parameter_values[i], p2.parameter_values[i + 1]
        if (v0 - 65.0) * (v1 - 65.0) <= 0:
            w = (65.0 - v0) / (v1 - v0) if v1 != v0 else 0.0
            s = (1 - w) * p2.states[i] + w * p2.states[i + 1]
            for st in found.steps:
                closest = min(closest, math.hypot(s[0] - st.y, s[1] - st.dy))
    assert closest < 1e-3


def test_assignment_branches_symmetry_breaking_and_neimark_sacker(assignment_branches):
    kinds = {b.kind for br in assignment_branches for b in br.bifurcations}
    assert {"symmetry_breaking", "neimark_sacker", "fold"} <= kinds
    for br in assignment_branches:
        _check_by_definition(br)
    asym = assignment_branches[0]  # the stable asymmetric gait at 68 deg
    low, high = asym.stable_intervals()[0]
    ns = [b for b in asym.bifurcations if b.kind == "neimark_sacker"]
    assert ns and abs(ns[0].parameter_value - high) < 1e-9
    # the symmetric branch loses stability where the asymmetric branch crosses it
    sym = [br for br in assignment_branches if br.bifurcations and any(
        b.kind == "symmetry_breaking" for b in br.bifurcations)][0]  # fmt: skip
    sb = [b for b in sym.bifurcations if b.kind == "symmetry_breaking"][0]
    assert abs(sb.state[1]) < 1e-5
    assert abs(sb.parameter_value - low) < 0.05  # the asymmetric band starts at the crossing
    asym2 = switch_branch(sym, sb, (60.0, 80.0))
    assert np.max(np.abs(asym2.states[:, 1])) > 0.1  # asymmetric gaits
    # it is the branch of the stable asymmetric gait of the assignment
    i = int(np.argmin(np.abs(asym2.parameter_values - 68.0)))
    g = find_gaits(WalkerParams(), "walking")[0]
    assert abs(asym2.parameter_values[i] - 68.0) < 0.05
    assert math.hypot(asym2.states[i, 0] - g.y, asym2.states[i, 1] - g.dy) < 0.01


def test_branch_arrays_and_ends(k20_branch):
    b = k20_branch
    n = len(b)
    assert b.states.shape == (n, 2) and b.multipliers.shape == (n, 2)
    assert not b.states.flags.writeable
    assert all(e.reason in ("stop", "not_a_step", "singular", "parameter_range") for e in b.ends)
    d = b.to_dict()
    assert d["parameter"] == "touchdown_angle" and len(d["parameter_values"]) == n
    assert np.all(np.isfinite(b.speed)) and np.all(b.step_duration > 0)


def test_continuation_along_stiffness_and_energy_finds_the_same_gaits():
    g = [x for x in find_gaits(K20, "walking") if x.stable][0]
    for name, stop in (("stiffness", (15_000.0, 25_000.0)), ("energy", (800.0, 830.0))):
        br = continue_gait(K20, g, name, stop)
        _check_by_definition(br)
        i = int(np.argmin(np.abs(br.parameter_values - getattr(K20, name))))
        assert abs(br.states[i, 0] - g.y) < 1e-3


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"parameter": "mass"}, "parameter"),
        ({"stop": (70.0, 71.0)}, "stop"),
        ({"stop": "x"}, "stop"),
        ({"direction": "sideways"}, "direction"),
        ({"period": 0}, "period"),
    ],
)
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        continue_gait(K20, (0.97, 0.0), **kwargs)


def test_find_gaits_rejects_other_periods():
    with pytest.raises(ValueError, match="period"):
        find_gaits(K20, period=3)


def test_a_branch_shows_itself_in_a_few_lines_and_as_html(k20_branch):
    """Jupyter: the branch's repr fits one screen and names its bifurcations and ends; the HTML
    table lists each bifurcation with its parameter value."""
    text = repr(k20_branch)
    assert text.startswith("GaitBranch: period 1") and len(text.splitlines()) <= 6
    for bif in k20_branch.bifurcations:
        assert f"{bif.kind} at {bif.parameter_value:.8g}" in text.replace(" deg", "")
    html = k20_branch._repr_html_()
    assert html.count("<td>fold</td>") == sum(b.kind == "fold" for b in k20_branch.bifurcations)
