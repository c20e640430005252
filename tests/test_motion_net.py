"""The image-to-motion network of seed 000 (``clothlab train motion-net``, policy
``motion-net``): numpy inference equals the torch ResNet it was exported from, the held-out
split does not depend on the variability setting, training runs and is reproducible, bad
files are refused, and the shipped network is equivariant under the augmentations' flips."""

import json

import numpy as np
import pytest

from clothlab.data import DatasetWriter
from clothlab.dmp.grab_drop import ACTION_DIM
from clothlab.policies.motion_net import SHIPPED, MotionNet, max_pool_3x3_s2

torch = pytest.importorskip("torch")

from clothlab.learning.motion_net_export import export_arrays  # noqa: E402
from clothlab.learning.resnet import ResNet18  # noqa: E402
from clothlab.learning.spatial_motion_net import SpatialMotionNet, grab_cells  # noqa: E402
from clothlab.learning.train_motion_net import (  # noqa: E402
    TrainMotionNet,
    grab_drop_errors_cm,
    image_world_axes,
    load_samples,
    train_motion_net,
)


def _write_network(path, network, input_size=32, coordinates=False):
    meta = {"format": "clothlab-motion-net-1", "input_size": input_size, "coordinates": coordinates}
    meta["head"] = "spatial" if isinstance(network, SpatialMotionNet) else "pool"
    meta["drop_modes"] = getattr(network, "drop_modes", None)
    np.savez(path, meta=json.dumps(meta), **export_arrays(network))


def _trained_looking_resnet(seed=0, in_channels=3, head="pool") -> "torch.nn.Module":
    """A small ResNet with non-trivial batch-norm statistics (what folding must get right)."""
    torch.manual_seed(seed)
    if head == "spatial":
        network = SpatialMotionNet(ACTION_DIM, in_channels, width=8, decoder=8)
        network.head_out.weight.data *= 3.0  # a peaked grab map, as trained
        return _randomize_batch_norms(network).eval()
    network = ResNet18(ACTION_DIM, in_channels, width=8)
    network.head.weight.data *= 0.05
    return _randomize_batch_norms(network).eval()


def _randomize_batch_norms(network):
    for module in network.modules():
        if isinstance(module, torch.nn.BatchNorm2d):
            channels = module.num_features
            module.running_mean.uniform_(-0.2, 0.2)
            module.running_var.uniform_(0.5, 2.0)
            module.weight.data.uniform_(0.5, 1.5)
            module.bias.data.uniform_(-0.1, 0.1)
            assert module.running_mean.shape == (channels,)
    return network


@pytest.mark.parametrize("head", ["pool", "spatial"])
@pytest.mark.parametrize("coordinates", [False, True])
def test_numpy_inference_equals_the_torch_network_it_was_exported_from(tmp_path, coordinates, head):
    from clothlab.policies.motion_net import network_inputs

    network = _trained_looking_resnet(in_channels=5 if coordinates else 3, head=head)
    _write_network(tmp_path / "n.npz", network, coordinates=coordinates)
    images = np.random.default_rng(0).integers(0, 256, (3, 48, 48, 3), dtype=np.uint8)
    with torch.no_grad():
        inputs = network_inputs(images, 32, coordinates)
        reference = network(torch.from_numpy(inputs)).numpy()
    out = MotionNet(tmp_path / "n.npz")(images)
    assert out.shape == (3, ACTION_DIM) and np.abs(reference).max() > 0.05
    np.testing.assert_allclose(out, np.clip(reference, -1, 1), atol=2e-4)
    # a wrong fold (batch norm dropped) would be far off: the test can fail
    assert np.abs(out - np.clip(reference * 1.1, -1, 1)).max() > 2e-3


def test_coordinate_channels_are_the_pixels_normalized_column_and_row():
    from clothlab.policies.motion_net import network_inputs

    images = np.zeros((2, 16, 16, 3), np.uint8)
    x = network_inputs(images, 8, coordinates=True)
    assert x.shape == (2, 5, 8, 8)
    np.testing.assert_allclose(x[1, 3, 5, :], np.linspace(-1, 1, 8), atol=1e-6)  # u: column
    np.testing.assert_allclose(x[0, 4, :, 2], np.linspace(-1, 1, 8), atol=1e-6)  # v: row
    np.testing.assert_array_equal(x[:, :3], network_inputs(images, 8))


def test_the_grab_map_cells_and_their_centres_are_inverse():
    from clothlab.policies.motion_net import cell_centres

    centres = cell_centres(6)
    assert centres.shape == (36, 2)
    np.testing.assert_allclose(centres[7], [-1 + 3 / 6, -1 + 3 / 6], atol=1e-6)  # row 1, column 1
    np.testing.assert_allclose(
        centres[2], [-1 + 5 / 6, -1 + 1 / 6], atol=1e-6
    )  # row 0, column 2: u first
    cells = grab_cells(torch.from_numpy(centres), 6)
    np.testing.assert_array_equal(cells.numpy(), np.arange(36))
    # the image's borders fall in the border cells
    edges = torch.tensor([[-1.0, -1.0], [1.0, 1.0], [1.0, -1.0]])
    np.testing.assert_array_equal(grab_cells(edges, 6).numpy(), [0, 35, 5])


def test_the_spatial_head_reads_the_motion_of_its_peak_cell(tmp_path):
    """A grab map that peaks in the bottom-right cell gives that cell's centre plus its offset
    as the grab point and that cell's values as the rest of the motion, in torch and numpy."""
    network = _trained_looking_resnet(head="spatial")
    with torch.no_grad():
        network.head_out.weight.zero_()
        network.head_out.bias.zero_()
        network.head_out.bias[1:] = 0.3  # every cell: offsets 0.3 half cells, the rest 0.3
        network.head_conv.weight.zero_()
        network.head_bn.running_mean.zero_()
        network.head_bn.bias.fill_(1.0)
        network.head_conv.weight[0, -2, 1, 1] = 20.0  # hidden 0 rises with u (column) ...
        network.head_conv.weight[1, -1, 1, 1] = 20.0  # ... hidden 1 with v (row)
        network.head_out.weight[0, :2] = 5.0  # the map: their sum
        expected = network(torch.zeros(1, 3, 32, 32)).numpy()
    _write_network(tmp_path / "n.npz", network)
    out = MotionNet(tmp_path / "n.npz")(np.zeros((1, 32, 32, 3), np.uint8))
    size = 8  # a 32 px input gives an 8 x 8 map
    np.testing.assert_allclose(out[0, :2], 1 - 1 / size + 0.3 / size, atol=2e-4)
    np.testing.assert_allclose(out[0, 2:], 0.3, atol=2e-4)
    np.testing.assert_allclose(expected[0, :2], out[0, :2], atol=2e-4)


def test_a_cell_drops_at_its_best_scoring_candidate_and_training_pulls_the_nearest_one(
    tmp_path,
):
    from clothlab.learning.spatial_motion_net import spatial_loss
    from clothlab.learning.train_motion_net import LOSS_GROUPS

    network = _trained_looking_resnet(head="spatial")  # 4 candidates per cell
    with torch.no_grad():
        network.head_out.weight.zero_()
        network.head_out.bias.zero_()
        bias = network.head_out.bias[1:]  # cell motion: offset 2, drops 4 x 2, scores 4, rest
        bias[2:10] = torch.tensor([0.5, 0.5, -0.5, 0.5, -0.5, -0.5, 0.5, -0.5])
        bias[10:14] = torch.tensor([0.0, 0.0, 2.0, 1.0])  # candidate 2 scores best
        expected = network(torch.zeros(1, 3, 32, 32)).numpy()
    np.testing.assert_allclose(expected[0, 2:4], [-0.5, -0.5])
    _write_network(tmp_path / "n.npz", network)
    out = MotionNet(tmp_path / "n.npz")(np.zeros((1, 32, 32, 3), np.uint8))
    np.testing.assert_allclose(out, expected, atol=2e-4)
    # a demonstrated drop near candidate 0: only that candidate's point gets a gradient
    goal = torch.zeros(1, ACTION_DIM)
    goal[0, 2:4] = torch.tensor([0.4, 0.6])
    spatial_loss(network, torch.zeros(1, 3, 32, 32), goal, LOSS_GROUPS, 0.1).backward()
    grad = network.head_out.bias.grad[1:]
    assert grad[2:4].abs().min() > 0 and grad[4:10].abs().max() == 0
    assert grad[10] < 0 < grad[12]  # the scores: toward candidate 0, away from candidate 2


def test_max_pool_matches_torch():
    x = np.random.default_rng(1).normal(size=(2, 3, 9, 8)).astype(np.float32)
    expected = torch.nn.functional.max_pool2d(torch.from_numpy(x), 3, 2, 1).numpy()
    np.testing.assert_array_equal(max_pool_3x3_s2(x), expected)


def test_bad_network_files_are_refused_with_the_command_that_recreates_them(tmp_path):
    with pytest.raises(FileNotFoundError, match="clothlab train motion-net"):
        MotionNet(tmp_path / "missing.npz")
    (tmp_path / "garbage.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a clothlab network file"):
        MotionNet(tmp_path / "garbage.npz")
    arrays = export_arrays(_trained_looking_resnet())
    np.savez(tmp_path / "other.npz", meta=json.dumps({"format": "x", "input_size": 32}), **arrays)
    with pytest.raises(ValueError, match="format 'x'"):
        MotionNet(tmp_path / "other.npz")
    arrays["stem.weight"][0, 0, 0, 0] = np.nan
    meta = json.dumps({"format": "clothlab-motion-net-1", "input_size": 32})
    np.savez(tmp_path / "nan.npz", meta=meta, **arrays)
    with pytest.raises(ValueError, match="NaN"):
        MotionNet(tmp_path / "nan.npz")
    _write_network(tmp_path / "n.npz", _trained_looking_resnet())
    with pytest.raises(ValueError, match=r"\(B, H, H, 3\)"):
        MotionNet(tmp_path / "n.npz")(np.zeros((2, 32, 16, 3), np.uint8))
    _write_network(tmp_path / "s.npz", _trained_looking_resnet(head="spatial"), input_size=48)
    with pytest.raises(ValueError, match="divisible by 32"):
        MotionNet(tmp_path / "s.npz")
    arrays = export_arrays(_trained_looking_resnet())
    meta = json.dumps({"format": "clothlab-motion-net-1", "input_size": 32, "head": "spatial"})
    np.savez(tmp_path / "wrong_head.npz", meta=meta, **arrays)  # pool layers, spatial meta
    with pytest.raises(ValueError, match="lacks"):
        MotionNet(tmp_path / "wrong_head.npz")


def _synthetic_recordings(
    root, episodes=5, steps=3, size=48, labeler="motion-demo", marked_seeds=()
):
    """Recordings shaped like ``clothlab record --labeler motion-demo`` output: a bright square
    whose position the label's grab point names (white; red, a corner mark, in the episodes
    of ``marked_seeds``)."""
    rng = np.random.default_rng(0)
    for kind in ("crumpled", "wrapped"):
        writer = DatasetWriter(root / kind, {"task": "flatten", "labeler": labeler})
        for seed in range(episodes):
            labels = rng.uniform(-0.5, 0.5, (steps, ACTION_DIM)).astype(np.float32)
            images = np.zeros((steps, size, size, 3), np.uint8)
            for k, (u, v) in enumerate((labels[:, :2] + 1) / 2 * (size - 1)):
                colour = (255, 0, 0) if seed in marked_seeds else 255
                images[k, int(v) - 3 : int(v) + 3, int(u) - 3 : int(u) + 3] = colour
            arrays = {"observation.rgb": images, "label": labels, "action": labels[:, :4]}
            writer.write_episode(arrays, {"seed": seed})


def test_the_held_out_starts_do_not_depend_on_the_variability_setting(tmp_path):
    _synthetic_recordings(tmp_path, episodes=20)
    every = load_samples([tmp_path / "crumpled", tmp_path / "wrapped"], None)
    one = load_samples([tmp_path / "crumpled", tmp_path / "wrapped"], 1)
    for samples in (every, one):
        assert set(samples["seed"][samples["held_out"]]) == {18, 19}
    assert set(one["seed"][~one["held_out"]]) == {0}
    assert set(every["seed"][~every["held_out"]]) == set(range(18))
    assert len(np.unique(one["kind"][~one["held_out"]])) == 2


@pytest.mark.parametrize(
    ("teacher", "labeler"), [("kp-far", "motion-kp"), ("oracle", "motion-demo")]
)
def test_training_runs_writes_a_loadable_network_and_is_reproducible(tmp_path, teacher, labeler):
    _synthetic_recordings(tmp_path / "data" / teacher, labeler=labeler)
    runs = []
    for name in ("a", "b"):
        args = TrainMotionNet(
            teacher=teacher, data=tmp_path / "data", steps=3, batch_size=4, input_size=32,
            width=4, out=tmp_path / name / "net.npz", progress=False,
        )  # fmt: skip
        runs.append(train_motion_net(args))
    assert runs[0]["validation"]["numpy_vs_torch_max"] < 2e-4
    with np.load(tmp_path / "a" / "net.npz") as a, np.load(tmp_path / "b" / "net.npz") as b:
        for key in a.files:
            if key != "meta":
                np.testing.assert_array_equal(a[key], b[key])
    history = json.loads((tmp_path / "a" / "net_history.json").read_text())
    assert history["history"][-1]["step"] == 3 and history["train_samples"] == 2 * 4 * 3
    assert history["teacher"] == teacher
    assert MotionNet(tmp_path / "a" / "net.npz")(np.zeros((1, 48, 48, 3), np.uint8)).shape == (
        1,
        ACTION_DIM,
    )


def test_shown_grabs_only_trains_on_the_views_with_a_mark_at_the_grab_point(tmp_path):
    _synthetic_recordings(tmp_path / "data" / "kp-far", labeler="motion-kp", marked_seeds={0, 1})
    args = TrainMotionNet(
        data=tmp_path / "data", steps=1, batch_size=2, input_size=32, width=4,
        out=tmp_path / "net.npz", progress=False, shown_grabs_only=True,
    )  # fmt: skip
    summary = train_motion_net(args)
    assert summary["train_samples"] == 2 * 2 * 3  # two marked training episodes per kind
    assert summary["held_out_samples"] == 2 * 3  # held-out views are all kept
    _synthetic_recordings(tmp_path / "bare" / "kp-far", labeler="motion-kp")
    args = TrainMotionNet(**{**args.__dict__, "data": tmp_path / "bare"})
    with pytest.raises(ValueError, match="no training view shows a corner mark"):
        train_motion_net(args)


def test_a_dataset_not_labelled_by_the_demo_is_refused(tmp_path):
    writer = DatasetWriter(tmp_path / "crumpled", {"task": "flatten", "labeler": None})
    writer.write_episode({"action": np.zeros((1, 4), np.float32)}, {"seed": 0})
    with pytest.raises(ValueError, match="not labelled by motion-demo"):
        load_samples([tmp_path / "crumpled"], None)
    with pytest.raises(ValueError, match="not labelled by motion-kp"):
        load_samples([tmp_path / "crumpled"], None, "motion-kp")


def test_the_shipped_network_predicts_the_flipped_motion_for_a_flipped_image():
    """Augmentation consistency on the trained model: for a cloth image flipped left-right
    (or up-down), its corner marks repainted to follow the template's places as in training,
    the predicted grab and drop points are the flipped points of the original prediction, both
    within 7 cm, on at least 5 of 8 views (measured: 5 and 6; the others choose another corner,
    45-73 cm away: the network chooses, it does not average). Flipped without repainting, the
    marks say another corner, and at most 1 of 8 views stays (measured: 0): the prediction
    follows the marks. The images are the first views of held-out starts 135-138 (crumpled and
    wrapped) of the training recording, never trained on."""
    from pathlib import Path

    from clothlab.learning.motion_augment import place_permutation, repaint_marks, transform_motion
    from clothlab.learning.train_motion_net import template_corner_places
    from clothlab.tasks.flatten import FlattenConfig
    from clothlab.tasks.flatten_motion import FlattenMotionTask

    with np.load(Path(__file__).parent / "data" / "motion_net_images.npz") as data:
        images = data["rgb"]
    context = FlattenMotionTask(FlattenConfig(markers=True, start_pool=None), 1).policy_context()
    axes = image_world_axes(context)
    assert axes == (1, -1)  # world x along u, world y against v
    places = template_corner_places(context)
    network = MotionNet(SHIPPED)
    assert network.meta["teacher"] == "kp-far"
    predicted = network(images)
    for flip, axis in ((np.diag([-1.0, 1.0, 1.0]), 1), (np.diag([1.0, -1.0, 1.0]), 0)):
        permutation = place_permutation(flip, places)
        expected = np.stack([transform_motion(p, flip, axes) for p in predicted])
        kept = {}
        for repaint in (True, False):
            flipped = [np.ascontiguousarray(np.flip(i, axis=axis)) for i in images]
            if repaint:
                flipped = [repaint_marks(i, permutation) for i in flipped]
            error_cm = grab_drop_errors_cm(context, network(np.stack(flipped)), expected)
            kept[repaint] = int(np.sum(error_cm.max(axis=1) < 7.0))
        assert kept[True] >= 5 and kept[False] <= 1, kept


def test_a_grab_point_off_the_cloth_moves_to_the_nearest_cloth_pixel():
    from clothlab.policies.motion_net import grab_on_cloth

    masks = np.zeros((3, 9, 9), np.uint8)
    masks[0, 2:5, 2:5] = 1  # cloth in rows and columns 2-4
    masks[1, 2:5, 2:5] = 1
    actions = np.zeros((3, ACTION_DIM))
    actions[:, 2:] = 0.25
    to_action = lambda pixel: pixel / 8 * 2 - 1  # noqa: E731
    actions[0, :2] = to_action(np.array([7.0, 3.0]))  # (u, v) = column 7, row 3: off the cloth
    actions[1, :2] = to_action(np.array([3.0, 3.0]))  # on the cloth
    out = grab_on_cloth(actions, masks)
    np.testing.assert_allclose(out[0, :2], to_action(np.array([4.0, 3.0])))  # nearest: column 4
    np.testing.assert_array_equal(out[1:], actions[1:])  # on the cloth / an empty mask: as is
    np.testing.assert_array_equal(out[:, 2:], actions[:, 2:])  # only the grab point moves


def test_ranked_peaks_are_separate_and_start_at_the_argmax():
    from clothlab.policies.motion_net import PEAK_SEPARATION, ranked_peaks

    size = 8
    scores = np.zeros(size * size)
    scores[[9, 10, 45, 63, 56]] = [5.0, 4.0, 3.0, 2.5, 2.0]  # 10 near 9, 63 near 45: the same
    peaks = ranked_peaks(scores, size, 3)
    assert peaks == [9, 45, 56] and peaks[0] == int(np.argmax(scores))
    rows, columns = np.divmod(np.array(peaks), size)
    for a in range(3):
        for b in range(a):
            assert max(abs(rows[a] - rows[b]), abs(columns[a] - columns[b])) > PEAK_SEPARATION
    assert len(ranked_peaks(np.zeros(4), 2, 10)) == 1  # a 2 x 2 map holds one candidate


def test_a_network_reads_a_lower_peak_on_request_and_refuses_bad_ranks(tmp_path):
    """Rank 0 is the default motion; rank 1 grabs at another candidate, far from the first."""
    _write_network(tmp_path / "s.npz", _trained_looking_resnet(head="spatial"))
    network = MotionNet(tmp_path / "s.npz")
    images = np.random.default_rng(0).integers(0, 255, (3, 32, 32, 3), dtype=np.uint8)
    best = network(images)
    np.testing.assert_array_equal(network(images, np.zeros(3, int)), best)
    second = network(images, np.array([1, 1, 0]))
    np.testing.assert_array_equal(second[2], best[2])
    cell = 2.0 / 8  # an 8 x 8 map: a cell is 0.25 wide; offsets stay within about a cell
    assert np.all(np.abs(second[:2, :2] - best[:2, :2]).max(axis=1) > 1.5 * cell)
    with pytest.raises(ValueError, match="ranks"):
        network(images, np.array([0, -1, 0]))
    with pytest.raises(ValueError, match="ranks"):
        network(images, np.zeros(2, int))
    _write_network(tmp_path / "p.npz", _trained_looking_resnet())
    with pytest.raises(ValueError, match="pool head"):
        MotionNet(tmp_path / "p.npz")(images, np.ones(3, int))


def test_the_retry_policy_moves_to_the_next_peak_only_while_the_cloth_does_not_change(tmp_path):
    from clothlab.policies.motion_net import RETRY_PEAKS, MotionNetRetryPolicy, mask_change

    _write_network(tmp_path / "s.npz", _trained_looking_resnet(head="spatial"))
    policy = MotionNetRetryPolicy(None, 2, weights=tmp_path / "s.npz")
    policy.reset(np.arange(2), np.arange(2))
    rgb = np.random.default_rng(1).integers(0, 255, (2, 32, 32, 3), dtype=np.uint8)
    mask = np.zeros((2, 32, 32), np.uint8)
    mask[:, 8:24, 8:24] = 1
    observation = {"rgb": rgb, "mask": mask}
    first = policy.act(observation, np.arange(2))
    ranks = []
    for _ in range(RETRY_PEAKS + 1):  # nothing changes: cycle through the peaks and back
        again = policy.act(observation, np.arange(2))
        ranks.append(policy._rank.copy())
    assert [r[0] for r in ranks] == [*range(1, RETRY_PEAKS), 0, 1]
    assert not np.allclose(again, first) and ranks[-1][1] == 1
    moved = mask.copy()
    moved[0, 8:24, 4:20] = 1  # env 0's cloth moved: back to its best peak
    moved[0, 8:24, 20:24] = 0
    assert mask_change(mask[0] > 0, moved[0] > 0) > 0.02
    out = policy.act({"rgb": rgb, "mask": moved}, np.arange(2))
    assert list(policy._rank) == [0, 2]
    np.testing.assert_array_equal(out[0, 2:], first[0, 2:])  # the best peak's motion
    policy.reset(np.array([1]), np.array([5]))
    assert policy._rank[1] == 0
    _write_network(tmp_path / "p.npz", _trained_looking_resnet())
    with pytest.raises(ValueError, match="spatial-head"):
        MotionNetRetryPolicy(None, 1, weights=tmp_path / "p.npz")
