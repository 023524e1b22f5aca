"""Type stubs of the Rust module (crates/tacl-py). Arrays are NumPy arrays;
"ArrayLike" inputs are converted (floating dtypes only, as float32)."""

from os import PathLike
from typing import Any, Mapping, Sequence

import numpy as np
import numpy.typing as npt

Config = None | Mapping[str, Any] | str | PathLike[str]
"""A run configuration: None (defaults), a dict shaped like the TOML file,
TOML text, or the path of a TOML file (docs/configuration.md)."""

def manual_seed(seed: int) -> None:
    """Seeds libtorch's global generator (shared with torch.manual_seed)."""

def set_num_threads(threads: int) -> None:
    """libtorch's intra-op threads (the curriculum's refit)."""

def libtorch_version() -> str:
    """The torch wheel version this module was built against."""

def default_config() -> str:
    """Every table and field of the run configuration, as TOML text."""

class HeightMap:
    """Float32 heights in metres, heights[iy, ix] at origin + (ix, iy) * cell."""

    def __init__(
        self, heights: npt.ArrayLike, cell_m: float = 0.05, origin_m: tuple[float, float] = (0.0, 0.0)
    ) -> None: ...
    @staticmethod
    def load(path: str | PathLike[str]) -> HeightMap:
        """A .png/.npy file with its sidecar, a `tacl map` folder, or an MJCF scene."""
    def save(self, path: str | PathLike[str], vertical_scale_m: float = 0.005) -> None:
        """16-bit PNG (.png) or float32 NPY (.npy), with the sidecar."""
    @property
    def heights(self) -> npt.NDArray[np.float32]: ...
    @property
    def shape(self) -> tuple[int, int]: ...
    @property
    def cell_m(self) -> float: ...
    @property
    def origin_m(self) -> tuple[float, float]: ...
    @property
    def extent_m(self) -> tuple[float, float]: ...
    def sample(self, x_m: float, y_m: float) -> float: ...

class RandomFeasibleSampler:
    """RandST: uniformly random feasible trajectories, seeded (ChaCha8)."""

    def sample(self) -> npt.NDArray[np.float32]:
        """Waypoints (n, 2), m."""
    def sample_batch(self, n: int) -> npt.NDArray[np.float32]:
        """(n, waypoints, 2)."""

class Terrain:
    """The map of a configuration's [map] table (or `map`), its traversability
    layers and E_hard."""

    def __init__(self, config: Config = None, map: HeightMap | None = None) -> None: ...
    @property
    def map(self) -> HeightMap: ...
    @property
    def traversable(self) -> npt.NDArray[np.bool_]: ...
    @property
    def cliff_edges(self) -> npt.NDArray[np.bool_]: ...
    @property
    def pits(self) -> npt.NDArray[np.bool_]: ...
    def hard_energy(self, waypoints: npt.ArrayLike) -> float: ...
    def is_feasible(self, waypoints: npt.ArrayLike) -> bool: ...
    def random_sampler(self, seed: int | None = None) -> RandomFeasibleSampler: ...
    def lanes(self) -> list[dict[str, Any]]:
        """map-hcl's HCL-E trajectories; empty for other maps."""

def describe(
    terrain: Terrain, waypoints_m: npt.ArrayLike, config: Config = None
) -> dict[str, npt.NDArray[np.float32]]:
    """Segment descriptors: h_c, m_c, h_p, m_p (segments, rows, cols) and yaw."""

class CapabilityModel:
    """The known-answer stand-in for a policy (never a policy)."""

    def __init__(
        self,
        capability_m: float = 0.25,
        sharpness_per_m: float = 80.0,
        window_m: float = 0.2,
        drop_weight: float = 0.6,
        turn_weight_m_per_rad: float = 0.03,
    ) -> None: ...
    def failure_probability(self, terrain: Terrain, waypoints_m: npt.ArrayLike) -> npt.NDArray[np.float32]: ...
    def label(self, terrain: Terrain, waypoints_m: npt.ArrayLike, seed: int, trajectory_id: int) -> list[bool]: ...

class Curriculum:
    """The TACL loop: next_task, record_segment(s), record_episode,
    maybe_update, save / load."""

    def __init__(
        self,
        terrain: Terrain,
        num_envs: int,
        method: str = "tacl",
        seed: int | None = None,
        config: Config = None,
    ) -> None: ...
    @property
    def eval_envs(self) -> int: ...
    def next_task(self, env: int) -> tuple[int, npt.NDArray[np.float32]]: ...
    def record_segment(self, trajectory_id: int, segment: int, success: bool) -> None: ...
    def record_segments(
        self, trajectory_ids: Sequence[int], segments: Sequence[int], successes: Sequence[bool]
    ) -> None: ...
    def record_episode(self, trajectory_id: int, completion: float) -> None: ...
    def maybe_update(self, iteration: int) -> dict[str, Any] | None: ...
    def save(self, dir: str | PathLike[str]) -> None: ...
    def load(self, dir: str | PathLike[str]) -> None: ...
    def reseed(self, seed: int) -> None: ...
    @property
    def tasks(self) -> list[npt.NDArray[np.float32]]: ...
    def predict(self, waypoints_m: npt.ArrayLike) -> npt.NDArray[np.float32]: ...
    @property
    def updates(self) -> int: ...
    @property
    def is_fitted(self) -> bool: ...
    @property
    def label_counts(self) -> tuple[int, int]: ...
    @property
    def completion(self) -> float: ...
    @property
    def model_name(self) -> str: ...
    def known_answer_figures(
        self, capability: CapabilityModel, heldout_trajectories: int = 300, seed: int = 1
    ) -> dict[str, Any]: ...

def known_answer_loop(
    terrain: Terrain,
    capability: CapabilityModel,
    num_envs: int,
    iterations: int,
    method: str = "tacl",
    seed: int = 1,
    heldout_trajectories: int = 300,
) -> dict[str, Any]:
    """The known-answer loop run in Rust, with its figures."""

class Env:
    """The vectorised Go2 teacher environment of a run configuration. step()
    returns the environment's own buffers, overwritten by the next step."""

    def __init__(self, config: Config = None, run_dir: str | PathLike[str] | None = None) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def num_obs(self) -> int: ...
    @property
    def num_actions(self) -> int: ...
    @property
    def obs_layout(self) -> dict[str, tuple[int, int]]: ...
    @property
    def policy_dt_s(self) -> float: ...
    @property
    def max_episode_steps(self) -> int: ...
    @property
    def config(self) -> str: ...
    @property
    def observations(self) -> npt.NDArray[np.float32]: ...
    def reset(self, iteration: int = 0) -> npt.NDArray[np.float32]: ...
    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[
        npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[np.bool_], npt.NDArray[np.bool_]
    ]: ...
    def enable_depth_camera(
        self, config: Mapping[str, Any] | None = None, seed: int | None = None, threads: int | None = None
    ) -> None:
        """Extreme Parkour's depth camera on every environment (docs/student.md)."""
    @property
    def depth_frames(self) -> npt.NDArray[np.float32] | None:
        """(num_envs, 58, 87) frames the policy sees, in [-0.5, 0.5]."""
    @property
    def depth_updated(self) -> bool: ...
    def segment_outcomes(self) -> dict[str, np.ndarray]: ...
    def finished_episodes(self) -> dict[str, np.ndarray]: ...
    def end_iteration(self, iteration: int) -> dict[str, Any] | None: ...
    def task_scalars(self) -> dict[str, float]: ...
    def save_tasks(self, dir: str | PathLike[str]) -> None: ...
    def load_tasks(self, dir: str | PathLike[str]) -> None: ...

class Policy:
    """A teacher's actor: Policy.load reads a run's checkpoint, the
    constructor makes a new, untrained learner of a run configuration."""

    def __init__(self, config: Config = None, seed: int | None = None) -> None: ...
    @staticmethod
    def load(run: str | PathLike[str], checkpoint: int | None = None) -> Policy:
        """The checkpoint after `checkpoint` iterations (the newest that loads when None)."""
    @property
    def num_obs(self) -> int: ...
    @property
    def num_actions(self) -> int: ...
    @property
    def iteration(self) -> int | None: ...
    @property
    def estimator(self) -> bool: ...
    @property
    def config(self) -> str: ...
    def act(self, obs: npt.ArrayLike) -> npt.NDArray[np.float32]:
        """(n, num_obs) -> (n, num_actions) deployed action means, as the exported ONNX."""
    def export_onnx(self, path: str | PathLike[str]) -> None: ...

class Student:
    """The depth student: encoder (GRU state explicit) and actor."""

    def __init__(self, teacher: Policy, config: Config = None, seed: int | None = None) -> None:
        """`config`: a distillation configuration (its [student] and [camera] tables)."""
    @staticmethod
    def load(run: str | PathLike[str], checkpoint: int | None = None) -> Student: ...
    @property
    def num_obs(self) -> int: ...
    @property
    def n_proprio(self) -> int: ...
    @property
    def latent_size(self) -> int: ...
    @property
    def state_size(self) -> int: ...
    @property
    def image_shape(self) -> tuple[int, int]: ...
    def zero_state(self, n: int) -> npt.NDArray[np.float32]:
        """(1, n, state_size) zeros."""
    def encode(
        self, depth: npt.ArrayLike, proprio: npt.ArrayLike, state: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[np.float32]]:
        """(n, h, w), (n, n_proprio), (1, n, state_size) -> scan latent, yaw, next state."""
    def act(self, obs: npt.ArrayLike, scan_latent: npt.ArrayLike) -> npt.NDArray[np.float32]: ...
    def export_onnx(self, path: str | PathLike[str]) -> None:
        """The actor at `path`, the encoder beside it as <stem>_encoder.onnx."""
