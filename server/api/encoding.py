"""Fast JSON responses: orjson with numpy arrays encoded natively (NaN and inf become null), so a
trajectory's arrays never go through FastAPI's `jsonable_encoder` or Python lists."""

from __future__ import annotations

from typing import Any

import numpy as np
import orjson
from fastapi.responses import JSONResponse

_OPTIONS = orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_NON_STR_KEYS


def _default(value: Any) -> Any:
    if isinstance(value, np.ndarray):  # not C-contiguous or an unusual dtype
        return orjson.Fragment(dumps(np.ascontiguousarray(value, dtype=float)))
    if isinstance(value, complex):
        return {"re": value.real, "im": value.imag}
    raise TypeError(f"cannot encode {type(value).__name__} as JSON")


def dumps(content: Any) -> bytes:
    """JSON bytes of `content` (dicts, lists, numbers, numpy arrays and scalars)."""
    return orjson.dumps(content, default=_default, option=_OPTIONS)


class ORJSONResponse(JSONResponse):
    """A JSON response rendered by orjson (numpy-aware)."""

    media_type = "application/json"

    def render(self, content: Any) -> bytes:
        return dumps(content)
