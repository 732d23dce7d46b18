"""Stateful schemathesis run over the REST API (issue 13): sequences of calls linked by the
OpenAPI document (POST /api/stability-maps -> GET / DELETE /api/stability-maps/{id} ...), with
every check schemathesis has, including `use_after_free` (a GET after a DELETE must not find
the job: the API answers 404) and `ensure_resource_availability`. Replays the finding of the
issue: GET after DELETE of a map job answered 200 with status 'cancelled'. 0 server errors and
0 findings. Bounded by MAX_EXAMPLES state-machine runs of at most STEPS calls each."""

from __future__ import annotations

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi.checks import positive_data_acceptance

from server import api
from server.api.jobs import MapJobs
from server.app import create_app

MAX_EXAMPLES = 25
STEPS = 6
#: Every check schemathesis has runs, except `positive_data_acceptance`: it expects any request
#: that fits the JSON Schema to be accepted, but a map request has rules a JSON Schema of it
#: cannot state (the axes a `kind` needs, each axis inside its field's range, a grid whose cells
#: fit the limits), and those are answered 422 naming the field, as they must be.
EXCLUDED = [positive_data_acceptance]

app = create_app()
schema = schemathesis.openapi.from_asgi("/openapi.json", app).exclude(tag="dashboard")


@pytest.fixture(scope="module", autouse=True)
def _runtime():
    """One map worker and one map job at a time; everything stopped at the end."""
    rt = api.runtime(app)
    rt.maps = MapJobs(workers=1, max_active=1)
    yield
    rt.close()


def test_links_between_map_operations_are_known():
    """The state machine has transitions to walk: the map job's id links POST to GET/DELETE."""
    bundles = set(schema.as_state_machine().bundles)
    assert "POST /api/stability-maps -> 202" in bundles, bundles
    assert "DELETE /api/stability-maps/{job_id} -> 200" in bundles, bundles


class Workflow(schema.as_state_machine()):  # type: ignore[misc]
    def validate_response(self, response, case, additional_checks=None, **kwargs):
        case.validate_response(
            response,
            additional_checks=additional_checks,
            excluded_checks=EXCLUDED,
            transport_kwargs=kwargs or None,
            recorder=getattr(self, "recorder", None),
        )


def test_api_stateful():
    Workflow.run(
        settings=settings(
            max_examples=MAX_EXAMPLES,
            stateful_step_count=STEPS,
            deadline=None,
            suppress_health_check=list(HealthCheck),
            derandomize=True,
        )
    )
