"""The methods: the registry and :func:`~.registry.solve` (:mod:`.registry`), the
centralized methods of Chapter 4 (:mod:`.centralized`) and the decentralized methods of
Figure 5.1 (:mod:`.decentralized`).  Host code only: no JAX at import time."""
