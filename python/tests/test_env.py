"""The vectorised environment from Python against the Rust one."""

import subprocess

import numpy as np
import pytest

import tacl

CONFIG = """
seed = 11
[map]
preset = "map-a"
[map.map_a]
length_m = 16.0
width_m = 10.0
obstacles = 14
bands = 7
margin_m = 1.2
[runner]
num_envs = 6
num_threads = 2
[tasks]
source = "randst"
"""
STEPS = 120


@pytest.fixture(scope="module")
def rust_rollout(tmp_path_factory, tacl_bin):
    d = tmp_path_factory.mktemp("rollout")
    (d / "run.toml").write_text(CONFIG)
    subprocess.run(
        [tacl_bin, "rollout", "--config", str(d / "run.toml"), "--steps", str(STEPS),
         "--action-seed", "5", "--out", str(d)],
        check=True,
        capture_output=True,
    )
    return {k: np.load(d / f"{k}.npy") for k in ["actions", "observations", "rewards", "dones"]}


def test_observations_equal_the_rust_environments(rust_rollout):
    env = tacl.Env(CONFIG)
    assert (env.num_envs, env.num_obs, env.num_actions) == rust_rollout["observations"].shape[1:] + (12,)
    np.testing.assert_array_equal(env.observations, rust_rollout["observations"][0])
    for k in range(STEPS):
        obs, rew, done, _ = env.step(rust_rollout["actions"][k])
        np.testing.assert_array_equal(obs, rust_rollout["observations"][k + 1], err_msg=f"step {k}")
        np.testing.assert_array_equal(rew, rust_rollout["rewards"][k])
        np.testing.assert_array_equal(done, rust_rollout["dones"][k].astype(bool))
    assert rust_rollout["dones"].sum() > 0  # episodes ended and restarted on the way


def test_outputs_are_buffers_reused_every_step():
    env = tacl.Env(CONFIG)
    a = np.zeros((6, 12), np.float32)
    o1 = env.step(a)[0]
    o2 = env.step(a)[0]
    assert o1 is o2 and o1.shape == (6, env.num_obs) and o1.dtype == np.float32


def test_bad_actions_raise():
    env = tacl.Env(CONFIG)
    with pytest.raises(ValueError, match=r"actions: expected shape \(6, 12\)"):
        env.step(np.zeros((5, 12), np.float32))
    with pytest.raises(TypeError, match="actions: expected a floating array"):
        env.step(np.zeros((6, 12), np.int32))
    a = np.zeros((6, 12), np.float32)
    a[2, 3] = np.inf
    with pytest.raises(ValueError, match="not finite"):
        env.step(a)


def test_labels_and_episodes_are_arrays():
    env = tacl.Env(CONFIG)
    rng = np.random.default_rng(0)
    seen_ep = seen_seg = 0
    for _ in range(300):
        env.step(rng.uniform(-1, 1, (6, 12)).astype(np.float32))
        ep, seg = env.finished_episodes(), env.segment_outcomes()
        seen_ep += len(ep["env"])
        seen_seg += len(seg["env"])
        # tacl's one waypoint-completion definition, as the arrays give it.
        want = ep["goals_reached"] / np.maximum(ep["num_goals"], 1)
        np.testing.assert_array_equal(ep["waypoint_completion"], want)
        assert set(seg) == {"env", "trajectory_id", "segment", "success", "duration_s", "limit_s"}
    assert seen_ep > 0 and seen_seg > 0


def test_gymnasium_vector_env():
    gym = pytest.importorskip("gymnasium")
    from tacl.gym import VectorEnv

    v = VectorEnv(CONFIG)
    obs, info = v.reset()
    assert v.observation_space.shape == (6, v.env.num_obs) and obs.shape == v.observation_space.shape
    for _ in range(5):
        obs, rew, term, trunc, infos = v.step(v.action_space.sample() * 0.1)
        assert rew.shape == (6,) and term.dtype == np.bool_ and trunc.dtype == np.bool_
        assert "episodes" in infos
    assert isinstance(v, gym.vector.VectorEnv)
    with pytest.raises(ValueError, match="seed"):
        v.reset(seed=3)


def test_the_depth_camera_from_python():
    env = tacl.Env(CONFIG)
    assert env.depth_frames is None
    env.enable_depth_camera({"latency_frames": 1})
    f = env.depth_frames
    assert f.shape == (6, 58, 87) and f.dtype == np.float32
    assert env.depth_updated
    first = f.copy()
    # Normalised to [-0.5, 0.5]; bicubic overshoots edges a little, unclipped as in the reference.
    assert (-0.65 <= first).all() and (first <= 0.65).all()
    # The ground ahead is nearer at the bottom of the image than at the top.
    assert first[:, -5:, :].mean() < first[:, :5, :].mean()
    updates = []
    for k in range(1, 11):
        env.step(np.zeros((6, 12), np.float32))
        if env.depth_updated:
            updates.append(k)
    assert updates == [5, 10]
    with pytest.raises(ValueError, match="camera"):
        env.enable_depth_camera({"width_px": 2})
    with pytest.raises(ValueError, match="unknown field"):
        env.enable_depth_camera({"fov": 80})
