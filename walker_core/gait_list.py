"""`Gaits`: what `find_gaits` returns, a list of `PeriodicGait` that knows its parameters and how
to show itself.

It is a `list` subclass, so everything that worked on the plain list before still does
(indexing, `len`, iteration, `gaits == []`, `isinstance(gaits, list)`, `json` / `orjson`);
it adds `params` (the parameters searched), `stable` (the stable gaits), `to_pandas()` (one row
per gait) and the displays (`repr`, `_repr_html_`). A slice is a `Gaits` too.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from . import _display, _tables


class Gaits(list):
    """A list of periodic gaits (most stable first) found at `params` (a WalkerParams)."""

    __slots__ = ("params",)

    def __init__(self, gaits: Iterable[Any] = (), params: Any = None):
        super().__init__(gaits)
        self.params = params

    def __getitem__(self, index):
        item = super().__getitem__(index)
        return Gaits(item, self.params) if isinstance(index, slice) else item

    def __reduce__(self):
        return (Gaits, (list(self), self.params))

    @property
    def stable(self) -> Gaits:
        """The stable gaits (spectral radius < 1), in the same order."""
        return Gaits((g for g in self if g.stable), self.params)

    def to_pandas(self):
        """A pandas DataFrame, one row per gait (needs pandas)."""
        return _tables.gaits_frame(self)

    def __repr__(self) -> str:
        return _display.text_gaits(self, self.params)

    def _repr_html_(self) -> str:
        return _display.html_gaits(self, self.params)
