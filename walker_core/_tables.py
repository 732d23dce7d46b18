"""Results as pandas / xarray tables (`Trajectory.to_pandas`, `Gaits.to_pandas`,
`StabilityMap.to_pandas`, `StabilityMap.to_xarray`).

pandas and xarray are optional (the `notebook` extra): they are imported when a table is asked
for, and a missing one raises ImportError saying what to install. Column names are tidy
identifiers with the unit as a suffix (`x_m`, `dx_m_per_s`, `leg1_force_y_N`, `energy_total_J`),
so `df.dx_m_per_s` works; the run's parameters, status and gait are in `df.attrs`.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import asdict
from typing import Any

import numpy as np

INSTALL_HINT = "pip install 'spring-mass-walker[notebook]' (or pip install {module})"

#: unit suffix of each Trajectory column (by the name in `Trajectory.columns()`, leg prefix off)
SAMPLE_UNITS = {
    "t": "s", "x": "m", "y": "m", "dx": "m_per_s", "dy": "m_per_s", "foot_x": "m",
    "length": "m", "force": "N", "force_x": "N", "force_y": "N", "kinetic": "J",
    "gravitational": "J", "spring": "J", "total": "J",
}  # fmt: skip
AXIS_UNITS = {"touchdown_angle": "deg", "stiffness": "N_per_m", "energy": "J"}


def require(module: str, feature: str):
    """Import an optional module, or raise ImportError naming the feature and the fix."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        hint = INSTALL_HINT.format(module=module)
        raise ImportError(f"{feature} needs {module}, which is not installed: {hint}") from exc


def sample_column_name(name: str) -> str:
    """`Trajectory.columns()` name -> tidy name with unit: dx -> dx_m_per_s,
    leg1_force_y -> leg1_force_y_N, energy_total -> energy_total_J, phase and in_contact as is."""
    base = name.split("_", 1)[1] if name.startswith(("leg1_", "leg2_", "energy_")) else name
    unit = SAMPLE_UNITS.get(base)
    return f"{name}_{unit}" if unit else name


def _meta(traj: Any) -> dict:
    return {
        "params": asdict(traj.params),
        "start": asdict(traj.start),
        "status": traj.status,
        "gait": traj.gait,
        "duration_s": traj.duration,
        "sample_dt_s": traj.sample_dt,
        "metrics": traj.metrics.to_dict(),
    }


def trajectory_frame(traj: Any, phase_names: tuple[str, ...]):
    """One row per sample; `phase` as a categorical of `phase_names`."""
    pd = require("pandas", "Trajectory.to_pandas")
    data = {}
    for name, values in traj.columns().items():
        values = np.asarray(values)
        if name == "phase":
            data[name] = pd.Categorical.from_codes(values.astype(np.int64), phase_names)
        else:
            data[sample_column_name(name)] = values.copy()
    frame = pd.DataFrame(data)
    frame.attrs.update(_meta(traj))
    return frame


def events_frame(traj: Any):
    """One row per touchdown / take-off: t_s, kind, leg, foot_x_m and the mass's state."""
    pd = require("pandas", "Trajectory.events_to_pandas")
    names = ("t", "kind", "leg", "foot_x", "x", "y", "dx", "dy")
    rows = {sample_column_name(n): [getattr(e, n) for e in traj.events] for n in names}
    frame = pd.DataFrame(rows)
    frame["kind"] = pd.Categorical(frame["kind"], ["touchdown", "takeoff"])
    frame["leg"] = frame["leg"].astype(np.int8)
    frame.attrs.update(_meta(traj))
    return frame


GAIT_COLUMNS = (
    ("y", "y_m"), ("dy", "dy_m_per_s"), ("dx", "dx_m_per_s"), ("step_duration", "step_duration_s"),
    ("step_length", "step_length_m"), ("mean_speed", "mean_speed_m_per_s"),
    ("double_support_fraction", "double_support_fraction"),
    ("peak_vertical_force", "peak_vertical_force_body_weights"),
    ("duty_factor", "duty_factor"), ("flight_fraction", "flight_fraction"),
    ("spectral_radius", "spectral_radius"), ("stable", "stable"), ("symmetric", "symmetric"),
    ("residual", "residual"),
)  # fmt: skip


def gaits_frame(gaits: Any):
    """One row per gait (index `gait` = 1, 2, ...): the section state (VLO for walking, flight
    apex for running), the step, the multipliers (complex columns `multiplier_1`, `multiplier_2`;
    NaN for the second of a running gait, whose map is 1-D), spectral radius, stable, symmetric;
    `kind` too when the gaits have one."""
    pd = require("pandas", "Gaits.to_pandas")
    rows = []
    for g in gaits:
        row = {}
        if hasattr(g, "kind"):
            row["kind"] = g.kind
        row.update({col: getattr(g, name, math.nan) for name, col in GAIT_COLUMNS})
        multipliers = [complex(e) for e in g.eigenvalues]  # two walking, one running
        multipliers += [complex(math.nan, math.nan)] * (2 - len(multipliers))
        row["multiplier_1"], row["multiplier_2"] = multipliers[:2]
        rows.append(row)
    columns = [col for _, col in GAIT_COLUMNS] + ["multiplier_1", "multiplier_2"]
    if rows and "kind" in rows[0]:
        columns.insert(0, "kind")
    frame = pd.DataFrame(rows, columns=columns)
    frame.index = pd.RangeIndex(1, len(frame) + 1, name="gait")
    params = getattr(gaits, "params", None)
    if params is not None:
        frame.attrs["params"] = asdict(params)
    return frame


def _axis_name(name: str) -> str:
    return f"{name}_{AXIS_UNITS[name]}"


def _map_attrs(m: Any, classifications: tuple[str, ...]) -> dict:
    return {
        "fixed_name": m.fixed_name,
        "fixed_value": float(m.fixed_value),
        "fixed_unit": AXIS_UNITS[m.fixed_name].replace("_per_", "/"),
        # flat numbers and strings, so that Dataset.to_netcdf() can write them
        **{f"base_{k}": float(v) for k, v in asdict(m.base_params).items()},
        "classifications": list(classifications),
    }


MAP_VARIABLES = (
    ("spectral_radius", "smallest spectral radius of the cell's gaits", ""),
    ("n_gaits", "number of periodic gaits", ""),
    ("n_stable", "number of stable gaits", ""),
    ("stable_speed", "mean speed of the most stable stable gait", "m/s"),
    ("stable_step_duration", "step duration of the most stable stable gait", "s"),
    ("running_spectral_radius", "smallest spectral radius of the cell's running gaits", ""),
    ("n_running", "number of periodic running gaits", ""),
    ("n_stable_running", "number of stable running gaits", ""),
    ("running_speed", "mean speed of the most stable running gait when stable", "m/s"),
    ("running_step_duration", "step duration of the most stable running gait when stable", "s"),
    ("classification", "index into classifications", ""),
)


def map_frame(m: Any, classifications: tuple[str, ...]):
    """One row per cell, indexed by (x, y) with units (e.g. touchdown_angle_deg,
    stiffness_N_per_m); `classification` as a categorical of the class names."""
    pd = require("pandas", "StabilityMap.to_pandas")
    xs, ys = np.meshgrid(np.asarray(m.x_values), np.asarray(m.y_values))
    index = pd.MultiIndex.from_arrays(
        [xs.ravel(), ys.ravel()], names=[_axis_name(m.x_name), _axis_name(m.y_name)]
    )
    data = {}
    for name, _, unit in MAP_VARIABLES:
        values = np.asarray(getattr(m, name)).ravel()
        if name == "classification":
            data[name] = pd.Categorical.from_codes(values.astype(np.int64), classifications)
        else:
            col = f"{name}_{unit.replace('/', '_per_')}" if unit else name
            data[col] = values.copy()
    frame = pd.DataFrame(data, index=index)
    frame.attrs.update(_map_attrs(m, classifications))
    return frame


def map_dataset(m: Any, classifications: tuple[str, ...]):
    """An xarray Dataset on dims (y_name, x_name) with coordinates in their units."""
    xr = require("xarray", "StabilityMap.to_xarray")
    ydim, xdim = m.y_name, m.x_name
    units = {k: v.replace("_per_", "/") for k, v in AXIS_UNITS.items()}
    coords = {
        xdim: (xdim, np.asarray(m.x_values).copy(), {"units": units[xdim]}),
        ydim: (ydim, np.asarray(m.y_values).copy(), {"units": units[ydim]}),
    }
    variables = {
        name: (
            (ydim, xdim),
            np.asarray(getattr(m, name)).copy(),
            {"description": text, **({"units": unit} if unit else {})},
        )  # fmt: skip
        for name, text, unit in MAP_VARIABLES
    }
    variables["classification_name"] = (
        (ydim, xdim),
        np.asarray(classifications, dtype=object)[np.asarray(m.classification)],
        {"description": "class of the cell"},
    )
    return xr.Dataset(variables, coords=coords, attrs=_map_attrs(m, classifications))
