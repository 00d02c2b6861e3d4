"""The host path layer (NumPy, no JAX): distances and canonical paths (:mod:`.graphs`), the
trajectory sources built on them (:mod:`.tables`), the one host collision check
(:mod:`.collisions`), local graph modification (:mod:`.avoidance`, Algorithm 4 and Table 4.1;
:mod:`.modify`, Algorithm 3), space-time search with waits (:mod:`.spacetime`), and planning
with waits to a collision-free plan (:mod:`.waiting`)."""
