"""`POST /api/figures/branches`: the gait-branches panel's bifurcation diagram
(`server.figures.branch_diagram_figure`) of the branches `POST /api/branches` computes for the
same `BranchesRequest` body, from the same entry of the runtime's gait cache (computed once, on
the API's threads, never on the event loop), with the current value of the parameter marked
(`marker`) and VLO height or mean speed on the vertical axis (`quantity`).
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Annotated, Literal

import numpy as np
import orjson
from fastapi import FastAPI, Query, Request
from fastapi.responses import Response

from .. import figures
from ..api import limits as L
from ..api.branches import cached_branches
from ..api.encoding import dumps
from ..api.runtime import ANALYSES_BUSY, Runtime, runtime
from ..api.schemas import BranchesRequest, ErrorResponse

Marker = Annotated[
    float | None,
    Query(
        description="The current value of `parameter` in its unit (deg, N/m or J), drawn as a "
        f"vertical line. Accepted: a finite number, |marker| <= {L.MAX_ABS_ENERGY:g}.",
        allow_inf_nan=False,
        ge=-L.MAX_ABS_ENERGY,
        le=L.MAX_ABS_ENERGY,
    ),
]
Quantity = Annotated[
    Literal["y", "speed"],
    Query(description="Vertical axis: 'y' (VLO height, m) or 'speed' (mean speed, m/s)."),
]


def _complex(values: list[dict]) -> tuple[complex, ...]:
    return tuple(complex(m["re"], m["im"]) for m in values)


def branch_from_dict(d: dict) -> SimpleNamespace:
    """A `GaitBranch`-like object (what the diagram reads) from `GaitBranch.to_dict()`;
    null values become NaN."""
    bifurcations = tuple(
        SimpleNamespace(kind=b["kind"], parameter_value=float(b["parameter_value"]),
                        state=tuple(np.array(b["state"], dtype=float)), index=int(b["index"]),
                        multipliers=_complex(b["multipliers"]))
        for b in d["bifurcations"]
    )  # fmt: skip
    return SimpleNamespace(
        parameter=d["parameter"],
        unit=d["unit"],
        period=int(d["period"]),
        parameter_values=np.array(d["parameter_values"], dtype=float),
        states=np.array(d["states"], dtype=float).reshape(-1, len(d["state_names"])),
        stable=np.array(d["stable"], dtype=bool),
        speed=np.array(d["speed"], dtype=float),
        bifurcations=bifurcations,
    )


def branches_figure(
    rt: Runtime, req: BranchesRequest, quantity: str, marker: float | None
) -> bytes:
    """The encoded diagram of `req`'s branches (computed or from the cache)."""
    answer = orjson.loads(cached_branches(rt, req))
    branches = [branch_from_dict(d) for d in answer["branches"]]
    fig = figures.branch_diagram_figure(
        branches, quantity, marker=marker, parameter=req.parameter, span=(req.low, req.high)
    )
    fig["layout"]["meta"]["request"] = req.model_dump()
    return dumps(fig)


def mount(app: FastAPI) -> None:
    """Add the route to app."""

    @app.post(
        "/api/figures/branches",
        tags=["dashboard"],
        summary="Bifurcation diagram of the gait branches along one parameter (Plotly JSON)",
        responses={
            422: {"model": ErrorResponse, "description": "A bad body or query field."},
            **ANALYSES_BUSY,
        },
    )
    async def branches_figure_route(
        req: BranchesRequest, request: Request, marker: Marker = None, quantity: Quantity = "y"
    ) -> Response:
        """The diagram of `POST /api/branches` for the same body (one computation and one cache
        entry for both): stable solid, unstable dashed, bifurcations marked and named, the x
        axis spanning low..high, `marker` as a vertical line named "current value";
        `layout.meta` holds the request, the branch count and the bifurcations."""
        rt = runtime(request.app)
        body = await rt.analyse(request, branches_figure, rt, req, quantity, marker)
        return Response(body, media_type="application/json")
