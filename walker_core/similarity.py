"""Dynamic similarity: the walker with the reference mass, leg length and gravity that behaves
like a given one (`scaled_problem`). The gait searches run on it, so their absolute tolerances
and steps (m, m/s) are relative to l0 and sqrt(g l0) at any scale."""

from __future__ import annotations

import math

from .params import WalkerParams

REFERENCE = (80.0, 1.0, 9.81)  # mass (kg), rest length (m), gravity (m/s^2) of the search


def scaled_problem(params: WalkerParams) -> tuple[WalkerParams, float, float]:
    """The dynamically similar walker with the reference mass, leg length and gravity, and the
    length and time scales (L, T) back to `params`: y = L y', dy = (L / T) dy', t = T t'.

    The search's tolerances and steps are absolute (m, m/s); searching the similar walker makes
    them relative to l0 and sqrt(g l0). The multipliers do not change.
    """
    if (params.mass, params.rest_length, params.gravity) == REFERENCE:
        return params, 1.0, 1.0
    m_ref, l_ref, g_ref = REFERENCE
    mass_scale = params.mass / m_ref
    length = params.rest_length / l_ref
    time = math.sqrt(length * g_ref / params.gravity)
    similar = params.replace(
        mass=m_ref, rest_length=l_ref, gravity=g_ref,
        stiffness=params.stiffness * time**2 / mass_scale,
        energy=params.energy * time**2 / (mass_scale * length**2),
    )  # fmt: skip
    return similar, length, time
