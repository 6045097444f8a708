"""Seeded Gaussian noise for the sensors, cheap enough for every sample.

Each fish draws from its own stream, seeded by the text ``"<seed>:<fish
name>"`` through SHA-256, so that a seed fixes every sample of every fish
whatever else is in the tank and whatever the process's hash seed is.
Normals are drawn from numpy's PCG64 in blocks and handed out one by one:
``random.gauss`` costs about ten times more per sample, and the sensors
take tens of thousands of samples per simulated minute.
"""

import hashlib

import numpy as np

_BLOCK = 2048


class GaussianNoise:

    def __init__(self, key):
        digest = hashlib.sha256(str(key).encode()).digest()
        self._rng = np.random.default_rng(int.from_bytes(digest[:16], 'little'))
        # The current block as an iterator: next() on a list iterator is the cheapest
        # way to hand out one value (an index kept in an attribute costs twice as much).
        self._values = iter(())

    def _draw(self):
        try:
            return next(self._values)
        except StopIteration:
            self._values = iter(self._rng.standard_normal(_BLOCK).tolist())
            return next(self._values)

    def sample(self, std):
        """One draw from N(0, std^2); exactly 0.0, and no draw used, when ``std`` is 0."""
        if std <= 0.0:
            return 0.0
        return std * self._draw()

    def noisy(self, value, std, bias=0.0):
        """``value + bias + sample(std)``, in one call (the sensors' every reading).

        The same draw from the same stream as :meth:`sample`, added in the same order."""
        if std <= 0.0:
            return value + bias + 0.0
        try:
            z = next(self._values)   # _draw() inlined: this runs ~750 times a simulated second
        except StopIteration:
            z = self._draw()
        return value + bias + std * z
