"""Random streams of a run, all derived from the scenario's one ``seed``.

Each consumer of randomness (sensor noise, actuator noise, ...) draws from its own
:class:`numpy.random.Generator`, keyed by a stream name: ``SeedSequence(seed,
spawn_key=(crc32(name),))`` (PCG64). Streams are independent of each other and of the
order in which they are created, so adding a noise source to a scenario does not change
the draws of the others, and the same seed gives the same draws on every machine.
"""

from __future__ import annotations

import zlib

import numpy as np


def stream(seed: int, name: str) -> np.random.Generator:
    """The generator of stream ``name`` for run seed ``seed`` (a non-negative integer)."""
    key = zlib.crc32(name.encode("utf-8"))
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=(key,))))
