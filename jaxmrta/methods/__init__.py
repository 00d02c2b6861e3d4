"""The methods: each a pair of stages, an assignment (:mod:`.assignment`) and a planning stage
(:mod:`.planning`); the registry and :func:`~.registry.solve` (:mod:`.registry`), the built-in
aliases (:mod:`.builtin`, registered on import), what the centralized stages share
(:mod:`.centralized`) and the decentralized methods of Figure 5.1 (:mod:`.decentralized`).
Host code only: no JAX at import time."""

from . import builtin as builtin
