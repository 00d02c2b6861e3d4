"""Reading the world in: roadmaps (:mod:`.roadmap`), MovingAI grid maps (:mod:`.gridmap`),
roadmap specs (:mod:`.specs`), MovingAI scenarios (:mod:`.scenario`), the field's instance
and plan text formats (:mod:`.formats`), bounded file reads (:mod:`.io`) and the instance
JSON (:mod:`.instance`).  Host code only: no JAX."""
