"""DMPs against the movement-primitives package, task weighting and GMR smoothing."""

import numpy as np
import pytest

from clothlab.dmp import DMP, DMPConfig, TaskWeightedDMP, gmr_mean_trajectory, task_weights


def _demo(duration=1.2, distance=0.3, height=0.15, samples=121):
    t = np.linspace(0.0, duration, samples)
    s = t / duration
    progress = 10 * s**3 - 15 * s**4 + 6 * s**5
    path = np.column_stack(
        [distance * progress, 0.02 * np.sin(np.pi * s) ** 2, height * np.sin(np.pi * progress)]
    )
    return t, path


def test_matches_movement_primitives():
    mp_dmp = pytest.importorskip("movement_primitives.dmp")
    t, path = _demo()
    # The oracle's constants: phase 0.01 at the end, overlap 0.8, joint ridge fit.
    config = DMPConfig(alpha_x=-np.log(0.01), basis_overlap=0.8, fit="ridge", regularization=0)
    ours = DMP.fit(t, path, config)
    theirs = mp_dmp.DMP(3, execution_time=1.2, dt=0.01, n_weights_per_dim=25)
    theirs.imitate(t, path)
    np.testing.assert_allclose(ours.weights, theirs.forcing_term.weights_, rtol=1e-6, atol=1e-6)
    start, goal = np.array([0.1, -0.2, 0.05]), np.array([0.5, 0.1, 0.0])
    theirs.configure(start_y=start, goal_y=goal)
    _, expected = theirs.open_loop(step_function="euler")
    _, got = ours.rollout(start, goal, dt=0.01)
    np.testing.assert_allclose(got, expected[: len(got)], atol=1e-9)
    # Temporal scaling agrees too.
    theirs.execution_time_ = 2.0
    _, expected = theirs.open_loop(step_function="euler")
    _, got = ours.rollout(start, goal, duration=2.0, dt=0.01)
    np.testing.assert_allclose(got, expected[: len(got)], atol=1e-9)


@pytest.mark.parametrize("fit", ["lwr", "ridge"])
def test_reproduces_its_demonstration(fit):
    t, path = _demo()
    dmp = DMP.fit(t, path, DMPConfig(fit=fit))  # the seed's constants
    times, rollout = dmp.rollout(dt=0.01)
    assert np.allclose(times, t)
    assert np.abs(rollout - path).max() < 0.003  # [m]
    np.testing.assert_allclose(rollout[0], path[0])


def test_spatial_and_temporal_scaling():
    t, path = _demo(height=0.0)
    dmp = DMP.fit(t, path, DMPConfig(goal_scaling=True))
    goal = np.array([0.6, 0.0, 0.0])
    _, scaled = dmp.rollout(np.zeros(3), goal, dt=0.01)
    # Goal scaling doubles the amplitude: the path is the demonstration stretched by 2 in x.
    assert np.abs(scaled[:, 0] - 2 * path[:, 0]).max() < 0.006
    _, slow = dmp.rollout(duration=2.4, dt=0.02)  # twice as long, sampled twice as sparsely
    np.testing.assert_allclose(slow, dmp.rollout(dt=0.01)[1], atol=1e-3)
    assert abs(scaled[-1, 0] - 0.6) < 0.01


def test_batched_rollout_equals_single():
    t, path = _demo()
    dmp = DMP.fit(t, path)
    starts = np.random.default_rng(0).normal(size=(5, 3)) * 0.1
    goals = starts + np.array([0.3, 0.1, 0.0])
    _, batch = dmp.rollout(starts, goals)
    for b in range(5):
        np.testing.assert_allclose(batch[:, b], dmp.rollout(starts[b], goals[b])[1], atol=1e-12)


def test_task_weighting_reproduces_and_interpolates():
    demos = [DMP.fit(*_demo(distance=d, height=0.5 * d)) for d in (0.175, 0.35)]
    tp = TaskWeightedDMP(demos, np.array([0.175, 0.35]))
    start = np.zeros((1, 3))
    # At a demonstration's own task parameter the result is that demonstration's DMP.
    for d, dmp in zip((0.175, 0.35), demos, strict=True):
        goal = np.array([[d, 0.0, 0.0]])
        _, got = tp.rollout(start, goal, np.array([d]), duration=1.2, dt=0.01)
        _, own = dmp.rollout(start[0], goal[0], dt=0.01)
        np.testing.assert_allclose(got[:, 0], own, atol=1e-7)
        assert np.abs(own - _demo(distance=d, height=0.5 * d)[1]).max() < 0.003
    # Half-way, the two rollouts weigh equally: the lift height lies between theirs.
    d = 0.2625
    goal = np.array([[d, 0.0, 0.0]])
    _, mid = tp.rollout(start, goal, np.array([d]), duration=1.2, dt=0.01)
    a = demos[0].rollout(start[0], goal[0], dt=0.01)[1]
    b = demos[1].rollout(start[0], goal[0], dt=0.01)[1]
    np.testing.assert_allclose(mid[:, 0], 0.5 * (a + b), atol=1e-9)
    assert a[:, 2].max() < mid[:, 0, 2].max() < b[:, 2].max()
    weights = task_weights(np.array([0.3]), np.array([0.1, 0.3]))
    np.testing.assert_allclose(weights, [[0, 1]], atol=1e-6)


def test_gmr_smoothing_recovers_the_mean_shape():
    rng = np.random.default_rng(1)
    clean = _demo()
    demos = []
    for _ in range(5):
        t, path = _demo(duration=1.2 * rng.uniform(0.9, 1.1))
        demos.append(np.column_stack([t, path + rng.normal(0, 0.004, path.shape)]))
    times, mean = gmr_mean_trajectory(demos, num_samples=121)
    assert abs(times[-1] - 1.2) < 0.15
    assert np.abs(mean - clean[1]).max() < 0.02
    noisy_error = np.abs(demos[0][:, 1:] - clean[1]).mean()
    assert np.abs(mean - clean[1]).mean() < noisy_error


def test_bad_inputs():
    t, path = _demo()
    with pytest.raises(ValueError, match="NaN"):
        DMP.fit(t, np.where(t[:, None] > 0.5, np.nan, path))
    with pytest.raises(ValueError, match="increasing"):
        DMP.fit(t[::-1], path)
    dmp = DMP.fit(t, path)
    with pytest.raises(ValueError, match="finite"):
        dmp.rollout(np.array([np.nan, 0, 0]), np.zeros(3))
    with pytest.raises(ValueError, match="duration"):
        dmp.rollout(duration=-1.0)
    with pytest.raises(ValueError, match="basis_overlap"):
        DMPConfig(basis_overlap=1.5)


def test_unfold_motion_adapts_where_a_single_demonstration_does_not(tmp_path):
    from clothlab.dmp.motion import UnfoldMotion

    motion = UnfoldMotion.load()  # the shipped GMR-fused, task-weighted DMPs
    long_only = motion.single(2)  # the 35 cm demonstration alone (the seed's ablation)
    grasp = np.zeros((1, 3))
    short = np.array([[0.175, 0.0, 0.0]])
    tp_path = motion.carry(grasp, short, 1 / 60)
    single_path = long_only.carry(grasp, short, 1 / 60)
    # Task weighting uses the 17.5 cm demonstration's low arc; one long demo keeps its height.
    assert tp_path[:, 0, 2].max() < 0.8 * single_path[:, 0, 2].max()
    np.testing.assert_allclose(tp_path[-1], short, atol=1e-9)
    # Any direction: the path is the same arc rotated onto the pick-to-place line.
    turned = motion.carry(grasp, np.array([[0.0, 0.175, 0.0]]), 1 / 60)
    np.testing.assert_allclose(turned[:, 0, 1], tp_path[:, 0, 0], atol=1e-9)
    np.testing.assert_allclose(turned[:, 0, 2], tp_path[:, 0, 2], atol=1e-9)
    with pytest.raises(FileNotFoundError, match="clothlab train motion"):
        UnfoldMotion.load(tmp_path / "missing.npz")
    (tmp_path / "bad.npz").write_bytes(b"nonsense")
    with pytest.raises(ValueError, match="not a valid unfolding motion"):
        UnfoldMotion.load(tmp_path / "bad.npz")
