"""wamsep: separability of perturbations in activation dumps of robot World Action Models.

From PyTorch to a dump and back (pure Python: numpy, h5py; torch for the hooks):
  Recorder(modules, sink, ...)     forward hooks that pool block outputs per denoising step and sample
  DumpWriter(path, ...)            writes the dump format (data/FORMAT.md) as samples come, N unknown
  MemorySink()                     keeps captured samples in memory instead
  Clock()                          the denoising step hooks are in: clock.timestep(t), clock.steps(ts)
  ForwardTimesteps(denoiser, "t")  drives the (shared) clock from the denoiser's timestep argument
  SchedulerTimesteps(scheduler)    drives it from a scheduler's set_timesteps / step
  read_bases(path) / BasisFile     the `basis` command's output by perturbation, task, layer, timestep
  Steering(modules, controller)    forward hooks that add a controller's correction to block outputs
  Controller, ActAdd, SubspaceActAdd, SubspaceFeedback, SteeringContext   what steering adds, and why
  WALQR(bases, gains) / read_gains  WA-LQR: the `lqr` command's gains per block, timestep and action chunk
  latent_jacobians, linearity, write_dynamics   WA-LQR's latent maps A~ by JVPs, Fig. 6a, the dynamics file
  action_reach(model, clean, perturbed, steering)  the share of a perturbation's action error a steer removes
  write_reach_table(path, rows) / ReachRow  those shares as the CSV predict --reach reads
  Gated(controller, gates) / Gate   a correction applied only to samples whose contrast coordinate says perturbed
  sequential_vectors(model, clean, perturbed, layers)  ActAdd vectors for several layers, each measured with the earlier applied
  Trajectory(blocks)               a sampler run's block outputs and arguments: states and stage maps

The analysis (the compiled extension wamsep._core, the C++ library's numbers bit for bit):
"""
import typing as _typing

from . import _extension
from ._extension import InputError
from ._version import __version__

# The compiled functions behind Python signatures (named, typed keywords: inspect.signature, help, mypy).
from .analysis import basis, basis_sweep, benjamini_hochberg, pairwise, separability, sweep

extension_available = _extension.available

__doc__ += _extension.doc

# The pure-Python parts load on first use, so that `import wamsep` needs neither torch nor h5py.
_LAZY = {
    "Clock": "timesteps",
    "shared_clock": "timesteps",
    "ForwardTimesteps": "timesteps",
    "SchedulerTimesteps": "timesteps",
    "TokenSelection": "tokens",
    "Recorder": "capture",
    "MemorySink": "capture",
    "DumpWriter": "dump_writer",
    "BasisFile": "bases",
    "Basis": "bases",
    "read_bases": "bases",
    "Steering": "steering",
    "SteeringContext": "steering",
    "Controller": "steering",
    "ActAdd": "steering",
    "SubspaceActAdd": "steering",
    "SubspaceFeedback": "steering",
    "WALQR": "steering",
    "read_gains": "gains",
    "GainsFile": "gains",
    "latent_jacobians": "dynamics",
    "linearity": "dynamics",
    "write_dynamics": "dynamics",
    "action_reach": "reach",
    "reach_from_actions": "reach",
    "ActionReach": "reach",
    "NoActionError": "reach",
    "ReachRow": "reach_table",
    "write_reach_table": "reach_table",
    "Gated": "gating",
    "Gate": "gating",
    "sequential_vectors": "sequential",
    "Trajectory": "trajectory",
}

# The entry points. The rest of _LAZY (file records, the controller's context, the shared clock) lives in
# its submodule (wamsep.bases.Basis, wamsep.gains.GainsFile, wamsep.steering.SteeringContext,
# wamsep.timesteps.shared_clock) and stays importable from here as before, outside __all__ and dir().
_SUBMODULE_ONLY = {"Basis", "GainsFile", "SteeringContext", "shared_clock"}
__all__ = ["separability", "sweep", "pairwise", "basis", "basis_sweep", "benjamini_hochberg", "InputError",
           "extension_available", "__version__", *(name for name in _LAZY if name not in _SUBMODULE_ONLY)]


def __getattr__(name: str) -> _typing.Any:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'wamsep' has no attribute '{name}'")


def __dir__() -> _typing.List[str]:
    return sorted((set(globals()) | set(_LAZY)) - _SUBMODULE_ONLY)
