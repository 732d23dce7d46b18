"""Property-based API test: schemathesis generates requests (valid and invalid) from the OpenAPI
document for every operation; none may get a 5xx, and every response must match the documented
status codes, content types and schemas. Bounded by MAX_EXAMPLES per operation."""

from __future__ import annotations

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from server import api
from server.api.jobs import MapJobs
from server.app import create_app

MAX_EXAMPLES = 60
CHECKS = [
    not_a_server_error,
    status_code_conformance,
    content_type_conformance,
    response_schema_conformance,
]

app = create_app()
# This part's operations (the dashboard's, tagged "dashboard", are its owner's to check).
schema = schemathesis.openapi.from_asgi("/openapi.json", app).exclude(tag="dashboard")


@pytest.fixture(scope="module", autouse=True)
def _runtime():
    """One map worker and one map job at a time; everything stopped at the end."""
    rt = api.runtime(app)
    rt.maps = MapJobs(workers=1, max_active=1)
    yield
    rt.close()


@schema.parametrize()
@settings(
    max_examples=MAX_EXAMPLES,
    deadline=None,
    suppress_health_check=list(HealthCheck),
    derandomize=True,
)
def test_api_conforms_to_its_schema(case):
    case.call_and_validate(checks=CHECKS)
