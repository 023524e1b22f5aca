"""tacl: the trajectory-level automatic curriculum (TACL) and a fast MuJoCo
Go2 environment on any height map, for Python training stacks.

* ``HeightMap``, ``Terrain``: height maps from NumPy or files, the map
  generators (``[map]`` of a run configuration), traversability and
  ``E_hard``; ``RandomFeasibleSampler``: RandST's trajectories.
* ``describe``: the curriculum's segment descriptors.
* ``Curriculum``: the TACL loop's verbs (next task, record outcomes, update,
  save / load).
* ``Env``: the vectorised Go2 teacher environment of a run configuration;
  ``tacl.gym.VectorEnv`` wraps it for Gymnasium, ``tacl.rsl_rl.RslRlEnv``
  for rsl_rl.
* ``Policy``, ``Student``: a teacher's actor and the depth student, from a
  run's checkpoint or new, their deployed actions and ONNX export.
* ``CapabilityModel``, ``known_answer_loop``: the known-answer model of
  ``tacl bench curriculum``, for checking a curriculum loop.

Configurations are the TOML tables of ``tacl train`` (docs/configuration.md)
given as ``None``, a dict, TOML text or a path; errors carry the same
messages as the command line's.
"""

# torch first: the Rust module links the libtorch of this torch wheel, and
# loading torch's copy before ours means one libtorch serves both.
import torch as _torch

from . import _tacl

_BUILT = _tacl.libtorch_version()
if _torch.__version__.split("+")[0] != _BUILT.split("+")[0]:
    raise ImportError(
        f"tacl was built against torch {_BUILT} but torch {_torch.__version__} "
        "is installed: reinstall tacl (pip install ./python) in this environment, "
        "or install that torch"
    )

from ._tacl import (  # noqa: E402
    CapabilityModel,
    Curriculum,
    Env,
    HeightMap,
    Policy,
    RandomFeasibleSampler,
    Student,
    Terrain,
    default_config,
    describe,
    known_answer_loop,
    libtorch_version,
    manual_seed,
    set_num_threads,
)

__all__ = [
    "CapabilityModel",
    "Curriculum",
    "Env",
    "HeightMap",
    "Policy",
    "RandomFeasibleSampler",
    "Student",
    "Terrain",
    "default_config",
    "describe",
    "known_answer_loop",
    "libtorch_version",
    "manual_seed",
    "set_num_threads",
]
