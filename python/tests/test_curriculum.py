"""The TACL curriculum driven from Python through its loop's verbs, against
the known answer (the capability model of `tacl bench curriculum`)."""

import numpy as np
import pytest

import tacl

SEED = 4
ENVS = 128
ITERATIONS = 33  # the fourth update at 32, then one iteration of episodes
HELDOUT = 300


def python_loop(terrain, cap, seed=SEED):
    """What an Isaac Lab or legged_gym loop would do, with the capability
    model standing in for the rollouts."""
    tacl.manual_seed(seed)
    cur = tacl.Curriculum(terrain, ENVS, seed=seed)
    logs = []
    for it in range(1, ITERATIONS + 1):
        for env in range(ENVS):
            tid, w = cur.next_task(env)
            ok = cap.label(terrain, w, seed, tid)
            for i, s in enumerate(ok):
                cur.record_segment(tid, i, s)
            cur.record_episode(tid, sum(ok) / (len(w) - 1))
        log = cur.maybe_update(it)
        if log is not None:
            logs.append(log)
    return cur, logs


@pytest.fixture(scope="module")
def loops(small_terrain):
    cap = tacl.CapabilityModel(capability_m=0.12)
    rust = tacl.known_answer_loop(
        small_terrain, cap, ENVS, ITERATIONS, seed=SEED, heldout_trajectories=HELDOUT
    )
    cur, logs = python_loop(small_terrain, cap)
    py = cur.known_answer_figures(cap, HELDOUT, SEED)
    return rust, py, cur, logs, cap


def test_the_python_loop_reaches_the_rust_loops_figures(loops):
    rust, py, _, logs, _ = loops
    assert py == rust
    assert len(logs) == rust["updates"] >= 2


def test_the_loop_learns_the_known_answer(loops):
    rust, _, cur, _, _ = loops
    # Held-out balanced labels: the evaluator is well above chance, below the
    # Bayes classifier that knows the true probabilities.
    assert rust["heldout_segments"] >= 100
    assert 0.7 < rust["evaluator_accuracy"] <= rust["bayes_accuracy"] + 0.05
    assert cur.is_fitted and cur.model_name == "cvae"
    assert 0.0 < rust["completion"] < 1.0


def test_tasks_are_arrays_and_ids_route_labels(small_terrain, loops):
    _, _, cur, _, _ = loops
    tasks = cur.tasks
    assert len(tasks) > 0 and all(t.dtype == np.float32 and t.shape[1] == 2 for t in tasks)
    # Environments below eval_envs run evaluation rollouts; only their labels count.
    before = cur.label_counts
    tid, w = cur.next_task(cur.eval_envs)  # a curriculum environment
    cur.record_segment(tid, 0, True)
    assert cur.label_counts == before
    tid, w = cur.next_task(0)
    cur.record_segment(tid, 0, True)
    assert sum(cur.label_counts) in (sum(before), sum(before) + 1)  # queues are bounded
    p = cur.predict(w)
    assert p.shape == (len(w) - 1,) and ((0 <= p) & (p <= 1)).all()


def test_save_and_load_restore_the_state(small_terrain, loops, tmp_path):
    _, _, cur, _, cap = loops
    cur.save(tmp_path / "cur")
    tacl.manual_seed(0)
    other = tacl.Curriculum(small_terrain, ENVS, seed=SEED)
    other.load(tmp_path / "cur")
    assert other.updates == cur.updates and other.label_counts == cur.label_counts
    for a, b in zip(other.tasks, cur.tasks):
        np.testing.assert_array_equal(a, b)
    w = cur.tasks[0]
    np.testing.assert_allclose(other.predict(w), cur.predict(w), atol=1e-6)
    assert other.known_answer_figures(cap, HELDOUT, SEED) == cur.known_answer_figures(
        cap, HELDOUT, SEED
    )


def test_bad_arguments_raise(small_terrain):
    with pytest.raises(ValueError, match="not a curriculum"):
        tacl.Curriculum(small_terrain, 8, method="randst")
    with pytest.raises(ValueError, match="num_envs"):
        tacl.Curriculum(small_terrain, 1)
    cur = tacl.Curriculum(small_terrain, 8)
    with pytest.raises(ValueError, match="completion"):
        cur.record_episode(0, 1.5)
    with pytest.raises(ValueError, match="lengths differ"):
        cur.record_segments([1, 2], [0], [True])
    with pytest.raises(ValueError, match="curriculum"):
        tacl.Curriculum(small_terrain, 8, config={"curriculum": {"queue_size": 0}})
