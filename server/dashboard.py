"""Placeholder being replaced by its owner (see server/app.py for the contract)."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI


def mount(app: FastAPI) -> None:
    """Add this part's routes to app."""


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    yield
