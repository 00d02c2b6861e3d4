"""The host path layer (NumPy, no JAX): canonical paths and the one host collision check
(:mod:`.graphs`), local graph modification (:mod:`.modify`, Algorithms 3, 4), space-time search
with waits (:mod:`.spacetime`), and completion to a collision-free plan (:mod:`.complete`)."""
