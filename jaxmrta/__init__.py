"""jaxmrta: collision-free task assignment and trajectory planning for multi-robot systems.

The work flows one way: roadmap and deployments -> jitted kernels (distances, trajectories,
conflict graph) -> host arrays -> per-trial CPU solvers -> plans -> statistics.
"""

from .errors import ConfigError as ConfigError
from .errors import InstanceError as InstanceError
from .errors import JaxmrtaError as JaxmrtaError
from .errors import PlanError as PlanError
from .errors import RoadmapError as RoadmapError
from .errors import SolverError as SolverError
from .instance import Instance as Instance
from .instance import instance_from_json as instance_from_json
from .instance import load_instance as load_instance
from .instance import make_instance as make_instance
from .instance import save_instance as save_instance
from .kernels import evaluate as evaluate
from .kernels import evaluate_deployment as evaluate_deployment
from .kernels import iter_evaluate as iter_evaluate
from .kernels import mdta_batch as mdta_batch
from .kernels import roadmap_tables as roadmap_tables
from .kernels import sample_deployments as sample_deployments
from .roadmap import Roadmap as Roadmap
from .roadmap import from_movingai as from_movingai
from .roadmap import from_networkx as from_networkx
from .roadmap import grid as grid
from .roadmap import hexagonal as hexagonal
from .roadmap import obstacle_grid as obstacle_grid
from .types import SEMANTICS as SEMANTICS
from .types import UNREACHABLE as UNREACHABLE
from .types import Evaluation as Evaluation

__version__ = "0.1.0"
from .check import check_plan as check_plan
from .plan import Plan as Plan
from .solve import solve as solve
from .study import Store as Store
from .study import StudyConfig as StudyConfig
from .study import load_config as load_config
from .study import run_study as run_study
