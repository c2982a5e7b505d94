"""An exactly rounded running sum, whatever batches its terms arrive in.

The estimators' window means (heading, speed) must not depend on how the samples were split
into calls: live the worker thread takes a few more samples than replay does at a publish
boundary. A pairwise or sequential float sum of the same terms in other groupings differs in
the last bits; the exact sum does not.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

__all__ = ["ExactSum"]


class ExactSum:
    """A sum of floats kept exactly, as non-overlapping partials (Shewchuk 1997; the algorithm
    behind :func:`math.fsum`), so its :attr:`value` is the correctly rounded sum of every term
    added, in any order and any grouping.

    Examples
    --------
    >>> a, b = ExactSum(), ExactSum()
    >>> a.add([0.1, 0.2, 0.3]); b.add([0.1]); b.add([0.2, 0.3])
    >>> a.value == b.value == math.fsum([0.1, 0.2, 0.3])
    True
    """

    __slots__ = ("_partials",)

    def __init__(self) -> None:
        self._partials: list[float] = []

    def add(self, terms: Iterable[float]) -> None:
        """Add each of ``terms`` (a non-finite one makes the sum non-finite)."""
        partials = self._partials
        for x in terms:
            x = float(x)
            i = 0
            for y in partials:
                if abs(x) < abs(y):
                    x, y = y, x
                hi = x + y
                lo = y - (hi - x)
                if lo:
                    partials[i] = lo
                    i += 1
                x = hi
            partials[i:] = [x]

    @property
    def value(self) -> float:
        """The correctly rounded sum (0.0 with no terms)."""
        return math.fsum(self._partials)

    def __bool__(self) -> bool:
        return bool(self._partials)
