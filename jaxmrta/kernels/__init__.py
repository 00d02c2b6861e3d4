"""Jitted, pure JAX kernels: roadmap tables, trajectories, conflict graphs, batched MDTA.

This package imports no scipy, highspy or matplotlib, and holds no host scheduling: checking,
sampling and padding deployments and walking a batch in chunks are :mod:`jaxmrta.evaluation`'s.
"""

from .._jaxconfig import configure_jax
from ..inputs.roadmap import largest_component as largest_component
from .batch import conflict_bits_batch as conflict_bits_batch
from .batch import evaluate_batch as evaluate_batch
from .batch import mdta_batch as mdta_batch
from .batch import sample_batch as sample_batch
from .buckets import bucket as bucket
from .conflicts import assigned_trajectories as assigned_trajectories
from .conflicts import assignment_collisions as assignment_collisions
from .conflicts import conflict_bits as conflict_bits
from .conflicts import conflict_graph as conflict_graph
from .conflicts import distance_matrix as distance_matrix
from .conflicts import evaluate_deployment as evaluate_deployment
from .conflicts import trajectories as trajectories
from .conflicts import unpack_conflicts as unpack_conflicts
from .tables import dense_tables_fit as dense_tables_fit
from .tables import goal_rooted_tables as goal_rooted_tables
from .tables import next_hops as next_hops
from .tables import roadmap_tables as roadmap_tables
from .tables import rooted_distances as rooted_distances
from .tables import rooted_tables as rooted_tables

configure_jax()
