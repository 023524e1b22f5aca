"""The exported ONNX graphs through ONNX Runtime, the engine a deployment
loads them with, against the Rust networks: the teacher's actor (new, with
and without the estimator, and a trained run's as `tacl export` writes it)
and the depth student's encoder (three steps with its GRU state fed back)
and actor (new, and a distillation's as `tacl export` writes them)."""

import subprocess

import numpy as np
import onnxruntime as ort
import pytest

import tacl

# A run small enough to train two iterations in seconds (as train_cli.rs's).
TINY = """
seed = 5
[map]
preset = "flat"
flat_size_m = [8.0, 8.0]
[runner]
num_envs = 8
num_threads = 1
steps_per_env = 8
max_iterations = 2
save_interval = 2
progress = false
[tasks.sampler]
num_waypoints = 3
[policy]
actor_hidden = [32, 32]
critic_hidden = [32, 32]
scan_encoder = [16, 8]
priv_encoder = [16, 8]
estimator_hidden = [16]
[ppo]
mini_batches = 2
learning_epochs = 2
"""
# A student of TINY's teacher, small enough to distil two iterations in
# seconds (as distill_cli.rs's).
TINY_STUDENT = """
[runner]
num_envs = 4
num_threads = 1
steps_per_env = 10
max_iterations = 2
save_interval = 2
[camera]
width_px = 40
height_px = 30
crop_px = [0, 2, 2, 2]
output_px = [32, 24]
[student]
image_px = [24, 32]
backbone_hidden = 16
latent = 8
combine_hidden = 16
gru_hidden = 32
"""


def session(path):
    return ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])


def names(values):
    return [v.name for v in values]


def uniform(shape, seed, half=1.0):
    return np.random.default_rng(seed).uniform(-half, half, shape).astype(np.float32)


@pytest.mark.parametrize("estimator", [False, True])
def test_a_new_actor_acts_in_onnx_runtime_as_in_rust(tmp_path, estimator):
    policy = tacl.Policy({"ppo": {"estimator": estimator}}, seed=21)
    assert (policy.num_obs, policy.num_actions, policy.estimator) == (753, 12, estimator)
    assert policy.iteration is None
    policy.export_onnx(tmp_path / "actor.onnx")
    s = session(tmp_path / "actor.onnx")
    assert (names(s.get_inputs()), names(s.get_outputs())) == (["obs"], ["actions"])
    obs = uniform((5, policy.num_obs), 1)
    (got,) = s.run(None, {"obs": obs})
    assert got.shape == (5, 12)
    np.testing.assert_allclose(got, policy.act(obs), rtol=0, atol=1e-5)
    meta = s.get_modelmeta().custom_metadata_map
    assert '"num_obs":753' in meta["observation_layout"]
    assert meta["tacl.joint_order"].split()[0] == "FR_hip"
    entries = meta["tacl.proprio_entries"].split()
    assert len(entries) == 53 and entries[6] == "delta_yaw_rad", entries
    assert float(meta["tacl.obs_clip"]) == 100.0


@pytest.fixture(scope="module")
def trained(tmp_path_factory, tacl_bin):
    d = tmp_path_factory.mktemp("trained")
    (d / "tiny.toml").write_text(TINY)
    (d / "student.toml").write_text(TINY_STUDENT)
    for args in (
        ["train", "--config", str(d / "tiny.toml"), "--out", str(d / "run")],
        ["export", "--run", str(d / "run"), "--onnx", str(d / "actor.onnx")],
        ["distill", "--teacher", str(d / "run"), "--config", str(d / "student.toml"),
         "--out", str(d / "student")],
        ["export", "--run", str(d / "student"), "--onnx", str(d / "student.onnx")],
    ):
        subprocess.run([tacl_bin, *args], check=True, capture_output=True)
    return d


def test_tacl_export_of_a_trained_run_acts_as_the_loaded_policy(trained, tmp_path):
    policy = tacl.Policy.load(trained / "run")
    assert policy.iteration == 2
    s = session(trained / "actor.onnx")
    assert s.get_modelmeta().custom_metadata_map["tacl.iteration"] == "2"
    obs = uniform((7, policy.num_obs), 2)
    np.testing.assert_allclose(s.run(None, {"obs": obs})[0], policy.act(obs), rtol=0, atol=1e-5)
    # Training moved the weights: a new learner of the same run acts otherwise.
    fresh = tacl.Policy(policy.config)
    assert np.abs(fresh.act(obs) - policy.act(obs)).max() > 1e-4
    # Python's export of the loaded run is the command's, byte for byte.
    policy.export_onnx(tmp_path / "again.onnx")
    assert (tmp_path / "again.onnx").read_bytes() == (trained / "actor.onnx").read_bytes()


def test_bad_policies_and_observations_raise(tmp_path):
    with pytest.raises(ValueError, match="not a run folder"):
        tacl.Policy.load(tmp_path)
    with pytest.raises(ValueError, match=r"ppo\.nope"):
        tacl.Policy({"ppo": {"nope": 1}})
    policy = tacl.Policy(seed=1)
    with pytest.raises(ValueError, match=r"obs: expected shape \(any, 753\)"):
        policy.act(np.zeros((2, 10), np.float32))
    obs = np.zeros((2, 753), np.float32)
    obs[1, 5] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        policy.act(obs)


def check_student(st, d, stem):
    """The encoder over three frames with its state fed back, and the actor,
    in ONNX Runtime against `st`."""
    enc = session(d / f"{stem}_encoder.onnx")
    assert names(enc.get_inputs()) == ["depth", "proprio", "gru_state_in"]
    assert names(enc.get_outputs()) == ["scan_latent", "yaw", "gru_state_out"]
    n, (h, w) = 3, st.image_shape
    state = st.zero_state(n)
    assert state.shape == (1, n, st.state_size)
    onnx_state = state.copy()
    for step in range(3):
        depth = uniform((n, h, w), 10 + step, half=0.5)
        proprio = uniform((n, st.n_proprio), 20 + step)
        want = st.encode(depth, proprio, state)
        got = enc.run(None, {"depth": depth, "proprio": proprio, "gru_state_in": onnx_state})
        for g, wv in zip(got, want):
            np.testing.assert_allclose(g, wv, rtol=0, atol=1e-4)
        state, onnx_state = want[2], got[2]
    # The state was carried: it is no longer zero.
    assert np.abs(onnx_state).max() > 1e-3

    actor = session(d / f"{stem}.onnx")
    assert names(actor.get_inputs()) == ["obs", "scan_latent"]
    obs = uniform((4, st.num_obs), 5)
    latent = uniform((4, st.latent_size), 6, half=0.5)
    (got,) = actor.run(None, {"obs": obs, "scan_latent": latent})
    np.testing.assert_allclose(got, st.act(obs, latent), rtol=0, atol=1e-4)
    return actor.get_modelmeta().custom_metadata_map


def test_a_new_student_runs_in_onnx_runtime_as_in_rust(tmp_path):
    st = tacl.Student(tacl.Policy(seed=4), seed=9)
    st.export_onnx(tmp_path / "student.onnx")
    meta = check_student(st, tmp_path, "student")
    assert '"gru_hidden":512' in meta["tacl.student"]


def test_tacl_export_of_a_distilled_student_runs_as_the_loaded_student(trained, tmp_path):
    st = tacl.Student.load(trained / "student")
    assert (st.image_shape, st.latent_size, st.state_size) == ((24, 32), 8, 32)
    meta = check_student(st, trained, "student")
    assert meta["tacl.iteration"] == "2"
    st.export_onnx(tmp_path / "again.onnx")
    for name in ("student.onnx", "student_encoder.onnx"):
        again = tmp_path / name.replace("student", "again")
        assert again.read_bytes() == (trained / name).read_bytes(), name


def test_bad_students_and_frames_raise(tmp_path):
    st = tacl.Student(tacl.Policy(seed=4), seed=9)
    with pytest.raises(OSError):
        tacl.Student.load(tmp_path)
    with pytest.raises(ValueError, match=r"student\.latent"):
        tacl.Student(tacl.Policy(seed=1), {"student": {"latent": 7}})
    with pytest.raises(ValueError, match=r"depth: expected shape \(any, 58, 87\)"):
        st.encode(np.zeros((2, 10, 10), np.float32), np.zeros((2, 53), np.float32), st.zero_state(2))
