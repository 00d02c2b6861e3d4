"""jaxmrta: collision-free task assignment and trajectory planning for multi-robot systems.

The work flows one way: roadmap and deployments -> jitted kernels (distances, trajectories,
conflict graph) -> host arrays -> per-trial CPU solvers -> plans -> statistics.

The public names below are loaded on first use (PEP 562), so that ``import jaxmrta`` and the
command line start without importing JAX; ``from jaxmrta import *`` loads them all.

``jaxmrta.solve`` is the function :func:`jaxmrta.methods.registry.solve`; the method registry is
``jaxmrta.METHODS`` (module :mod:`jaxmrta.methods.registry`).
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
    "SEMANTICS": "semantics", "Semantics": "semantics", "UNREACHABLE": "constants", "NO_VERTEX": "constants",
    "Status": "status",
    "Evaluation": "types",
    # roadmaps, grid maps and scenarios
    "Roadmap": "inputs.roadmap", "grid": "inputs.roadmap", "hexagonal": "inputs.roadmap",
    "obstacle_grid": "inputs.roadmap", "from_networkx": "inputs.roadmap",
    "from_movingai": "inputs.gridmap", "read_movingai": "inputs.gridmap", "GridMap": "inputs.gridmap",
    "parse_spec": "inputs.specs", "read_scenario": "inputs.scenario", "parse_cells": "inputs.scenario",
    # instances
    "Instance": "inputs.instance", "make_instance": "inputs.instance", "instance_from_json": "inputs.instance",
    "load_instance": "inputs.instance", "save_instance": "inputs.instance",
    # kernels and the evaluation pipeline
    "evaluate": "evaluation", "evaluate_deployment": "kernels", "iter_evaluate": "evaluation",
    "mdta_batch": "kernels", "roadmap_tables": "kernels", "sample_deployments": "evaluation",
    # methods and plans
    "solve": "methods.registry", "METHODS": "methods.registry", "register_method": "methods.registry",
    "Method": "methods.registry",
    "Plan": "plan", "check_plan": "check",
    # studies
    "Store": "study", "StudyConfig": "study", "load_config": "study", "run_study": "study",
}

#: Subpackages and modules reachable as attributes (``jaxmrta.kernels``) without an import.
_SUBMODULES = frozenset({
    "assign", "check", "cli", "constants", "decentral", "errors", "evaluation", "inputs",
    "kernels", "methods", "paths", "plan", "plot", "reference", "semantics", "status", "study",
    "types",
})

#: Where the modules that moved into ``inputs/`` and ``methods/`` live now, so that the
#: attributes ``jaxmrta.registry``, ``jaxmrta.roadmap`` ... still reach them.
_MOVED = {
    "io": "inputs.io", "instance": "inputs.instance", "roadmap": "inputs.roadmap",
    "scenario": "inputs.scenario", "specs": "inputs.specs", "gridmap": "inputs.gridmap",
    "formats": "inputs.formats", "registry": "methods.registry",
    "centralized": "methods.centralized",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module = _EXPORTS.get(name)
    if module is not None:
        value = getattr(_importlib.import_module(f".{module}", __name__), name)
        globals()[name] = value
        return value
    if name in _SUBMODULES or name in _MOVED:
        return _importlib.import_module(f".{_MOVED.get(name, name)}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS) | _SUBMODULES)

