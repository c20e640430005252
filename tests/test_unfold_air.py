"""clothlab/UnfoldAir-v0: the scripted highest/lowest grasps, the parallel-jaw grasp, the stretch
and its stops, the competition's coverage, typed failures, state copies, and the grasp-point
network's numpy side (kernels, targets, flips, model files)."""

import numpy as np
import pytest

from clothlab.perception.hanging import edge_pose
from clothlab.render import Renderer
from clothlab.sim import ClothSim, GripperSpec
from clothlab.tasks import unfold_air_config as C
from clothlab.tasks import unfold_air_procedure as P
from clothlab.tasks.unfold_air import FAILURES, UnfoldAirTask
from clothlab.tasks.unfold_air_config import UnfoldAirConfig, decode_grasp, encode_grasp
from clothlab.tasks.unfold_air_reference import reference_positions

FAST = dict(move_seconds=0.8, settle_seconds=0.3, swing_seconds=0.8)


@pytest.fixture(scope="module")
def towel_task():
    task = UnfoldAirTask(UnfoldAirConfig(garment="towel", **FAST), 4)
    task.reset(np.arange(4), np.arange(4))
    return task


def _held_towel(num_envs=1, grips=((-0.25, -0.35), (-0.25, 0.35)), scale=0.6):
    """A flat towel standing in the stretch plane, held by two grippers."""
    sim = ClothSim(
        C.garment_cloth("towel"),
        num_envs,
        grippers=[GripperSpec(radius=0.03, top_layer_only=False)] * 2,
        scales=scale,
    )
    rest = sim.rest_positions[0]
    scaled = np.asarray(grips) * scale
    x = reference_positions(rest, scaled)
    nearest = [int(np.argmin(np.linalg.norm(rest - g, axis=1))) for g in scaled]
    sim.reset(np.repeat(x[None], num_envs, 0))
    sim.teleport_grippers(np.repeat(x[nearest][None], num_envs, 0))
    everyone = np.ones(num_envs, bool)
    P.close_at(sim, 0, everyone)
    P.close_at(sim, 1, everyone)
    return sim


def test_scripted_grasps_find_the_highest_and_lowest_points_within_2_cm(towel_task):
    task = towel_task
    # lowest point of the cloth hanging from the left gripper, from the side depth camera
    x = task.sim.positions
    points, found = P.extreme_point(task.side_renderer, x, C.LOWEST_BOX, highest=False)
    assert found.all()
    lowest = x[..., 2].min(axis=1)
    assert np.all(np.abs(points[:, 2] - lowest) < 0.02)
    assert np.all(task.sim.nearest_particle_distance(points[:, None])[:, 0] < 0.02)
    # highest point of crumpled cloth on the table, from the top camera
    from clothlab.scenes.generators import generate_batch

    crumpled = generate_batch(C.garment_cloth("towel"), "crumpled", np.arange(4), 3).positions
    points, found = P.extreme_point(task.top_renderer, crumpled, C.HIGHEST_BOX, highest=True)
    assert found.all()
    assert np.all(np.abs(points[:, 2] - crumpled[..., 2].max(axis=1)) < 0.02)
    # every trial ends the scripted part with the cloth held by the left gripper only
    held = task.sim.grasped_counts
    assert np.all(held[:, 1] > 0) and np.all(held[:, 0] == 0)
    assert np.all(task.sim.positions[..., 2].min(axis=1) > 0.05)  # hanging, off the table


def test_jaw_grasp_needs_an_edge_and_the_jaws_across_the_cloth():
    sim = _held_towel()
    x = sim.positions
    normals = P.vertex_normals(x, sim.mesh.triangles)
    free = sim.attachments < 0
    boundary = sim.mesh.boundary_indices
    # the bottom edge's middle particle: the cloth stands in a y-z plane, normal along x
    bottom = boundary[np.argmin(x[0, boundary, 2] + 10 * np.abs(x[0, boundary, 1]))]
    point = x[0, bottom]
    inward = np.array([0.0, 0.0, 1.0])
    good_tcp, good_rotation = edge_pose(point, normals[0, bottom], inward, C.NOMINAL_GRASP_ROTATION)
    pinched = P.jaw_grasp(x, normals, boundary, good_tcp[None], good_rotation[None], free)
    assert pinched.sum() >= 1
    # jaws closing along the cloth's plane (face-on approach): nothing
    face_on = C.NOMINAL_GRASP_ROTATION
    tcp = point + np.array([0.0, 0.0, 0.01])
    assert not P.jaw_grasp(x, normals, boundary, tcp[None], face_on[None], free).any()
    # the same good pose in the middle of the sheet (no edge between the jaws): nothing
    middle = np.argmin(np.linalg.norm(x[0] - x[0].mean(axis=0), axis=1))
    tcp = x[0, middle] + 0.015 * inward
    assert not P.jaw_grasp(x, normals, boundary, tcp[None], good_rotation[None], free).any()


def test_stretch_stops_on_tension_or_a_taut_cloth_before_0_9_m():
    sim = _held_towel(2)
    both = np.array([True, False])
    sim.open_grippers(np.array([[False, False], [True, False]]))  # env 1: left gripper only
    info = P.stretch(sim, np.ones(2, bool), both, move_seconds=0.6, settle_seconds=0.3)
    assert info["tension_stop"][0] and not info["slipped"][0]
    # the long edge (0.42 m at scale 0.6) is pulled straight, not torn apart
    assert 0.38 < info["distance"][0] < 0.45
    assert info["stretch_seconds"][0] > 0
    assert not info["tension_stop"][1] and info["stretch_seconds"][1] == 0
    assert not sim.diverged.any()


def test_coverage_of_a_stretched_flat_rectangle_facing_the_camera_is_one():
    sim = _held_towel(1, scale=0.8)
    camera = C.front_camera()
    out = Renderer(camera, sim.mesh).render(sim.positions)
    area = P.hanging_area(camera, out.depth, out.mask)
    np.testing.assert_allclose(area, sim.flat_areas, rtol=0.01)
    # pixels far from the cloth's mean depth are dropped (the competition's 0.5 m band)
    depth = out.depth.copy()
    mask = out.mask.copy()
    mask[0, :5, :5], depth[0, :5, :5] = True, 9.0
    np.testing.assert_allclose(P.hanging_area(camera, depth, mask), area, rtol=1e-6)


def test_reference_areas_are_the_stretched_items_and_coverage_is_relative_to_them(towel_task):
    flat = np.array([item.scale**2 * 0.5 * 0.7 for item in towel_task.items])
    ratio = towel_task.references / flat
    assert np.all((ratio > 0.85) & (ratio < 1.02))


def test_grasp_failures_are_typed_and_a_good_grasp_unfolds(towel_task):
    task = towel_task
    far = encode_grasp(np.array([0.3, 0.45, 1.15]), C.NOMINAL_GRASP_ROTATION)
    from clothlab.tasks.unfold_air_grasps import GraspEvaluator, candidate_grasps

    evaluator = GraspEvaluator(task, 16)
    _, tcps, rotations = candidate_grasps(task, 0, 16, np.random.default_rng(0))
    result = evaluator.evaluate(0, tcps, rotations)
    best = int(np.argmax(result["coverage"]))
    actions = np.zeros((4, 6))
    actions[0] = encode_grasp(tcps[best], rotations[best])
    actions[1:] = far
    out = task.step(actions)
    assert out.info["grasp_success"][0] and FAILURES[out.info["failure"][0]] == "none"
    from clothlab.tasks.unfold_air_arms import PLAN_OUTCOMES

    for failure, plan in zip(out.info["failure"][1:], out.info["plan"][1:], strict=True):
        # the arm cannot get there (typed), or gets there and closes on nothing
        expected = "missed" if plan == 0 else PLAN_OUTCOMES[plan]
        assert FAILURES[failure] == expected
    assert out.info["coverage"][0] > out.info["coverage"][1:].max() + 0.1
    assert np.all(out.info["coverage"][1:] > 0.05)  # hanging from one gripper, still seen
    np.testing.assert_allclose(out.reward, out.info["coverage"])


def test_the_network_window_is_anchored_at_the_hang_pose():
    from clothlab.perception.grasp_points import WORKSPACE_CENTER

    assert tuple(WORKSPACE_CENTER) == tuple(C.HANG_POSE)


def test_grasp_actions_round_trip_and_stay_in_range():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.95, 0.95, (50, 6))
    actions[:, 4] *= 0.45  # pitch within +-pi/2 (x-y-z Euler angles are unique there)
    position, rotation = decode_grasp(actions)
    np.testing.assert_allclose(
        np.einsum("nij,nkj->nik", rotation, rotation), np.eye(3)[None].repeat(50, 0), atol=1e-12
    )
    np.testing.assert_allclose(encode_grasp(position, rotation), actions, atol=1e-9)
    low = np.array([b[0] for b in C.GRASP_BOX])
    assert np.all(decode_grasp(-np.ones(6))[0] == low)


def test_snapshot_restore_continues_a_trial_exactly(towel_task):
    task = towel_task
    sim = ClothSim(task.cloth, 2, grippers=list(task.sim.gripper_specs))
    sim.restore(task.sim.snapshot(1), [0, 1])
    np.testing.assert_array_equal(sim.positions[0], task.sim.positions[1])
    np.testing.assert_array_equal(sim.attachments[1], task.sim.attachments[1])
    sim.step(30)
    np.testing.assert_array_equal(sim.positions[0], sim.positions[1])
    assert sim.grasped_counts[0, 1] == task.sim.grasped_counts[1, 1]
    other = ClothSim(C.garment_cloth("tshirt"), 1)
    with pytest.raises(ValueError, match="mesh"):
        other.restore(task.sim.snapshot(0), [0])


def test_direction_kernels_peak_at_the_centre_of_a_perfect_field():
    from clothlab.perception.grasp_points import direction_response, find_peaks

    v, u = np.mgrid[0:60, 0:80].astype(float)
    centres = np.array([[20.0, 30.0], [60.0, 15.0]])
    d = np.stack([np.hypot(u - cu, v - cv) for cu, cv in centres])
    k = np.argmin(d, axis=0)
    du = np.choose(k, [cu - u for cu, _ in centres])
    dv = np.choose(k, [cv - v for _, cv in centres])
    r = np.maximum(np.hypot(du, dv), 1e-9)
    response = direction_response(du / r, dv / r)
    peaks = find_peaks(response, 1.0)
    found = {tuple(p[:2].astype(int)) for p in peaks[:2]}
    assert found == {(20, 30), (60, 15)}
    assert peaks[0, 2] == pytest.approx(2.0, abs=0.05)


def test_targets_point_at_the_nearest_grasp_point_and_flips_mirror_the_labels():
    torch = pytest.importorskip("torch")  # noqa: F841
    from clothlab.learning.grasp_net import angle_targets, canonical, make_targets
    from clothlab.learning.train_grasp_net import MIRROR
    from clothlab.perception.grasp_points import GraspNetSpec
    from clothlab.tasks.unfold_air_config import euler_matrix

    spec = GraspNetSpec()
    points = np.array([[10.0, 12.0], [40.0, 30.0]])
    rotations = euler_matrix(np.array([[0.3, -0.2, 1.0], [-0.5, 0.4, -2.0]]))
    t, w = make_targets(spec, (48, 64), points, angle_targets(spec, rotations), np.ones((48, 64)))
    assert t[0, 12, 0] == pytest.approx(1.0) and t[1, 0, 10] == pytest.approx(1.0)
    assert t[2, 30, 40] == 0.0 and w[0, 30, 40] == 0.0  # ignored at the point itself
    assert 0.85 < w[0].sum() <= 1.0 + 1e-6  # half background, half boxes, minus ignored pixels
    np.testing.assert_allclose(t[3:9, 12, 10], angle_targets(spec, rotations)[0], rtol=1e-6)
    for r in rotations:
        mirrored = canonical(MIRROR @ r @ MIRROR)
        np.testing.assert_allclose(mirrored @ mirrored.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(mirrored) == pytest.approx(1.0)
        np.testing.assert_allclose(canonical(MIRROR @ mirrored @ MIRROR), canonical(r), atol=1e-12)


def test_numpy_inference_matches_torch_and_model_files_are_checked(tmp_path):
    torch = pytest.importorskip("torch")
    from clothlab.learning.grasp_net import GraspNet
    from clothlab.perception.grasp_points import GraspNetSpec
    from clothlab.policies.grasp_net import GraspNetModel

    spec = GraspNetSpec(crop=True, segmentation=True, width=8)
    torch.manual_seed(0)
    net = GraspNet(spec)
    x = torch.randn(1, spec.in_channels, 32, 48)
    with torch.no_grad():
        expected = net(x).numpy()[0]
    model = GraspNetModel.from_torch(net, spec)
    np.testing.assert_allclose(model.forward(x.numpy()[0]), expected, atol=1e-5)
    path = tmp_path / "net.npz"
    model.save(path, {"note": "test"})
    loaded = GraspNetModel.load(path)
    assert loaded.spec == spec and loaded.info == {"note": "test"}
    np.testing.assert_allclose(loaded.forward(x.numpy()[0]), expected, atol=2e-2)  # float16
    with pytest.raises(FileNotFoundError, match="train grasp-net"):
        GraspNetModel.load(tmp_path / "missing.npz")
    (tmp_path / "corrupt.npz").write_bytes(b"not a model")
    with pytest.raises(ValueError, match="not a grasp-net model"):
        GraspNetModel.load(tmp_path / "corrupt.npz")


def test_bench_reports_every_split_with_intervals():
    from clothlab.bench.unfold_air import UnfoldAirBench, run_unfold_air_bench

    results = run_unfold_air_bench(
        UnfoldAirBench(policy="heuristic", trials=2, num_envs=1, progress=False)
    )
    for row in (results, results["seen"]):
        for key in ("coverage_mean", "grasp_success_rate", "coverage_success_mean"):
            assert key in row and f"{key}_ci95" in row
    assert results["trials"] == 2 and [e["item"] for e in results["episodes"]] == [
        C.ITEMS[0].name,
        C.ITEMS[1].name,
    ]
    with pytest.raises(ValueError, match="policy"):
        UnfoldAirBench(policy="nope").validate()


def test_arm_plans_come_back_typed(towel_task):
    from clothlab.tasks.unfold_air_arms import PLAN_OUTCOMES, ArmGraspPlanner
    from clothlab.tasks.unfold_air_grasps import candidate_grasps

    task = towel_task
    planner = ArmGraspPlanner(task.sim.num_particles)
    held, cloth = task.sim.gripper_positions[0, 1], task.sim.positions[0]
    down = np.column_stack([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    far = planner.plan(held, np.array([-0.35, -0.6, 0.1]), down, cloth, seed=0)
    assert PLAN_OUTCOMES[far.outcome] == "unreachable" and "IK" in far.reason
    into_table = planner.plan(held, np.array([0.2, 0.25, -0.03]), down, cloth, seed=0)
    assert PLAN_OUTCOMES[into_table.outcome] == "collision"
    _, tcps, rotations = candidate_grasps(task, 0, 16, np.random.default_rng(0))
    outcomes = [
        planner.plan(held, t, r, cloth, seed=3).outcome
        for t, r in zip(tcps, rotations, strict=True)
    ]
    assert 0 in outcomes  # some edge grasps are reachable
    # the same seed gives the same outcome (a check budget, not a time budget)
    again = [
        planner.plan(held, t, r, cloth, seed=3).outcome
        for t, r in zip(tcps, rotations, strict=True)
    ]
    assert again == outcomes
