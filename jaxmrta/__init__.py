"""jaxmrta: collision-free task assignment and trajectory planning for multi-robot systems.

The work flows one way: roadmap and deployments -> jitted kernels (distances, trajectories,
conflict graph) -> host arrays -> per-trial CPU solvers -> plans -> statistics.

The public names below are loaded on first use (PEP 562), so that ``import jaxmrta`` and the
command line start without importing JAX; ``from jaxmrta import *`` loads them all.

``jaxmrta.solve`` is the function :func:`jaxmrta.registry.solve`; the method registry is
``jaxmrta.METHODS`` (module :mod:`jaxmrta.registry`).
"""

from __future__ import annotations

import importlib as _importlib

__version__ = "0.1.0"

#: Public name -> the module that defines it.
_EXPORTS: dict[str, str] = {
    # errors
    "JaxmrtaError": "errors", "RoadmapError": "errors", "InstanceError": "errors",
    "PlanError": "errors", "SolverError": "errors", "SemanticsError": "errors",
    "RcomError": "errors", "DisconnectedError": "errors", "ConfigError": "errors",
    "TimeLimitError": "errors",
    # constants and core types
    "SEMANTICS": "constants", "UNREACHABLE": "constants", "NO_VERTEX": "constants",
    "Status": "status",
    "Evaluation": "types",
    # roadmaps, grid maps and scenarios
    "Roadmap": "roadmap", "grid": "roadmap", "hexagonal": "roadmap", "obstacle_grid": "roadmap",
    "from_networkx": "roadmap", "from_movingai": "gridmap", "read_movingai": "gridmap",
    "GridMap": "gridmap",
    "parse_spec": "specs", "read_scenario": "scenario", "parse_cells": "scenario",
    # instances
    "Instance": "instance", "make_instance": "instance", "instance_from_json": "instance",
    "load_instance": "instance", "save_instance": "instance",
    # kernels
    "evaluate": "kernels", "evaluate_deployment": "kernels", "iter_evaluate": "kernels",
    "mdta_batch": "kernels", "roadmap_tables": "kernels", "sample_deployments": "kernels",
    # methods and plans
    "solve": "registry", "METHODS": "registry", "register_method": "registry",
    "Method": "registry",
    "Plan": "plan", "check_plan": "check",
    # studies
    "Store": "study", "StudyConfig": "study", "load_config": "study", "run_study": "study",
}

#: Subpackages and modules reachable as attributes (``jaxmrta.kernels``) without an import.
_SUBMODULES = frozenset({
    "assign", "check", "cli", "constants", "decentral", "errors", "instance", "io", "kernels",
    "paths", "plan", "plot", "reference", "registry", "roadmap", "scenario", "specs", "status",
    "study", "types",
})

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is not None:
        value = getattr(_importlib.import_module(f".{module}", __name__), name)
        globals()[name] = value
        return value
    if name in _SUBMODULES:
        return _importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS) | _SUBMODULES)

