"""Sentinels and names shared by every layer; imports nothing, so that the jax-free modules
(roadmap, instance, plan, check, the command line) can use them without importing JAX.

:mod:`jaxmrta.types` re-exports them beside the shape glossary.
"""

from __future__ import annotations

#: Distance value meaning "no path".  Chosen as 2**20 so that a sum of the distances of up to
#: 2047 robots can never overflow int32, while every real hop distance (< V) stays below it.
UNREACHABLE: int = 1 << 20

#: Path padding after arrival, and "no next hop" in next-hop tables.
NO_VERTEX: int = -1
