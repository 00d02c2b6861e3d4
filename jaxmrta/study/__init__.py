"""Monte-Carlo studies: TOML configs, the runner (process pool or Dask), the SQLite store,
statistics, figures and the markdown report (thesis Chapter 6).

The work flows one way: config -> deployments (device) -> kernels (device) -> per-trial
solvers (workers) -> store -> stats -> figures and report.
"""

from .config import StudyConfig as StudyConfig
from .config import config_from_dict as config_from_dict
from .config import load_config as load_config
from .config import register_solver as register_solver
from .deployments import communication_connected as communication_connected
from .deployments import sample_group as sample_group
from .runner import StudyResult as StudyResult
from .runner import check_outputs as check_outputs
from .runner import run_study as run_study
from .store import Store as Store
from .trial import run_trial as run_trial
