"""Monte-Carlo studies: TOML configs, the runner (process pool or Dask), the SQLite store,
statistics, figures and the markdown report (thesis Chapter 6).

The work flows one way: config -> deployments (device) -> kernels (device) -> per-trial
solvers (workers) -> store -> stats -> figures and report.

The names below are imported on first use, so that reading a config or a store (and
refusing a bad one) loads no JAX.
"""

import importlib

#: Public name -> the submodule that defines it.
_EXPORTS = {
    "StudyConfig": "config", "config_from_dict": "config", "load_config": "config",
    "register_solver": "config",
    "communication_connected": "deployments", "sample_group": "deployments",
    "StudyResult": "runner", "check_outputs": "runner", "run_study": "runner",
    "Store": "store",
    "run_trial": "trial",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
