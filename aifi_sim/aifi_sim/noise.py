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
        self._block = []
        self._next = 0

    def sample(self, std):
        """One draw from N(0, std^2); exactly 0.0, and no draw used, when ``std`` is 0."""
        if std <= 0.0:
            return 0.0
        if self._next >= len(self._block):
            self._block = self._rng.standard_normal(_BLOCK).tolist()
            self._next = 0
        value = self._block[self._next]
        self._next += 1
        return std * value
