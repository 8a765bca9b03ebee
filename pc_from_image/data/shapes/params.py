"""Draw a shape's parameters from one generator and record every draw in the variant dict."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np


class Params:
    """Records each named draw so that `values` is exactly the variant that built the shape.

    Discrete draws store plain Python values (str, bool, int); continuous draws store floats.
    `specs` keeps what each name was drawn from ('choice' options or 'uniform'/'integer' bounds),
    which the docs generator reads.
    """

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.values: dict[str, Any] = {}
        self.specs: dict[str, tuple] = {}

    def _record(self, name: str, value: Any, spec: tuple) -> Any:
        if name in self.values:
            raise ValueError(f"parameter {name!r} drawn twice")
        self.values[name] = value
        self.specs[name] = spec
        return value

    def choice(self, name: str, options: Sequence[Any], p: Sequence[float] | None = None) -> Any:
        """One of `options` (uniform unless probabilities p are given)."""
        if len(options) == 0:
            raise ValueError(f"{name}: no options to choose from")
        i = int(self.rng.choice(len(options), p=p))
        value = options[i]
        if isinstance(value, (np.generic,)):
            value = value.item()
        return self._record(name, value, ("choice", tuple(options)))

    def flag(self, name: str, p_true: float = 0.5) -> bool:
        """True with probability p_true."""
        return self._record(name, bool(self.rng.random() < p_true), ("choice", (False, True)))

    def uniform(self, name: str, low: float, high: float) -> float:
        """Float in [low, high)."""
        if not high >= low:
            raise ValueError(f"{name}: empty range [{low}, {high})")
        return self._record(name, float(self.rng.uniform(low, high)), ("uniform", float(low), float(high)))

    def integer(self, name: str, low: int, high: int) -> int:
        """Integer in [low, high], both ends included."""
        if high < low:
            raise ValueError(f"{name}: empty range [{low}, {high}]")
        return self._record(name, int(self.rng.integers(low, high + 1)), ("integer", int(low), int(high)))
