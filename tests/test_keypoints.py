"""The towel-corner keypoint detector (seed 003): labels, scores, model files, training."""

from __future__ import annotations

import numpy as np
import pytest

from clothlab.cloth.towels import TOWELS, towel
from clothlab.data.keypoints import render_views, top_camera, towel_states
from clothlab.metrics.keypoints import average_precision, match, pck
from clothlab.perception.keypoints import (
    DEFAULT_WEIGHTS,
    KeypointDetector,
    to_image_pixels,
    to_input_pixels,
)


def test_twelve_towels_span_the_seeds_sizes_and_materials():
    assert len(TOWELS) == 12 and len({t.name for t in TOWELS}) == 12
    assert min(t.length for t in TOWELS) == pytest.approx(0.3)
    assert max(t.length for t in TOWELS) == pytest.approx(1.1)
    assert len({t.material for t in TOWELS}) >= 4
    spec = towel("pillowcase-60x110").spec()
    assert spec.shape.width == pytest.approx(0.6) and spec.shape.height == pytest.approx(1.1)
    with pytest.raises(ValueError, match="unknown towel"):
        towel("bath-mat")


def test_a_flat_towel_shows_its_four_corners_where_they_project():
    spec = towel("kitchen-towel-50x70").spec()
    states = towel_states(spec, "flat", 2, seed=3)
    assert np.allclose(states[:, :, 2], 0.5 * spec.material.thickness)
    views = render_views(spec, "flat", states, 1, 128, seed=3)
    assert views["visible"].all(), "nothing covers a flat towel's corners"
    assert views["rgb"].shape == (2, 128, 128, 3) and views["mask"].shape == (2, 128, 128)
    corners = views["corners"]
    for n in range(2):
        for u, v in np.rint(corners[n]).astype(int):
            # Each corner pixel is on the cloth or next to it (a corner is the mask's tip).
            window = views["mask"][n][max(v - 1, 0) : v + 2, max(u - 1, 0) : u + 2]
            assert window.any()
    # The same seed gives the same images; the camera's pose noise is a few pixels.
    again = render_views(spec, "flat", states, 1, 128, seed=3)
    assert np.array_equal(again["rgb"], views["rgb"])
    nominal = top_camera(128).project(states[0, [0]])[0]
    jittered = top_camera(128, np.random.default_rng(0)).project(states[0, [0]])[0]
    assert 0 < np.linalg.norm(nominal - jittered) < 8


def test_a_folded_corner_is_hidden():
    spec = towel("napkin-40x40").spec()
    states = towel_states(spec, "deformed", 6, seed=11)
    views = render_views(spec, "deformed", states, 1, 128, seed=11)
    assert not views["visible"].all(), "some corners of wrapped/folded/crumpled towels hide"


def test_laid_towels_come_from_the_pipeline_whatever_the_number_of_workers():
    from clothlab.data.keypoints import kind_states
    from clothlab.pipeline.towel_trial import PIPELINE_SPACING

    item = towel("washcloth-30x30")
    spec, one = kind_states(item, "laid", 2, seed=5, workers=1)
    _, two = kind_states(item, "laid", 2, seed=5, workers=2)
    assert np.array_equal(one, two), "state i depends on (towel, seed, i) only"
    assert spec == item.spec(PIPELINE_SPACING) and one.shape[1] == 13 * 13
    assert not np.array_equal(one[0], one[1])
    assert np.all(one[..., 2] > -1e-6) and np.all(one[..., 2] < 0.1), "lying on the table"
    views = render_views(spec, "laid", one, 1, 64, seed=5)
    assert views["visible"].any() and views["mask"].any(axis=(1, 2)).all()


def test_matching_pck_and_average_precision():
    truth = np.array([[10.0, 10.0], [50.0, 50.0]])
    detections = np.array([[11.0, 10.0, 0.9], [30.0, 30.0, 0.8], [50.0, 53.0, 0.7]])
    correct, found = match(detections, truth, radius=4)
    assert correct.tolist() == [True, False, True] and found.all()
    assert pck([detections], [truth], 4) == 1.0
    assert pck([detections], [truth], 2) == 0.5
    # Precision 1, 1/2, 2/3 at recalls 1/2, 1/2, 1: VOC AP = 1/2 * 1 + 1/2 * 2/3.
    assert average_precision([detections], [truth], 4) == pytest.approx(0.5 + 1 / 3)
    assert average_precision([detections[[0, 2]]], [truth], 4) == pytest.approx(1.0)
    assert np.isnan(pck([detections], [np.zeros((0, 2))], 4))
    one_detection = np.array([[10.0, 10.0, 0.9]])
    assert match(one_detection, np.array([[10.0, 10.0], [10.5, 10.0]]), 4)[1].sum() == 1
    with pytest.raises(ValueError, match="NaN"):
        match(np.full((1, 3), np.nan), truth, 4)


def test_input_and_image_pixels_are_inverse():
    points = np.array([[0.0, 0.0], [255.0, 127.5], [100.25, 3.0]])
    there = to_input_pixels(points, 128, (256, 256))
    assert np.allclose(to_image_pixels(there, 128, (256, 256)), points)
    assert np.allclose(to_input_pixels(np.array([[0.5, 0.5]]), 128, (256, 256)), 0.0)


def test_a_crop_around_the_cloth_holds_it_and_maps_pixels_both_ways():
    from clothlab.perception.keypoints import CropBox, cloth_crop, crop_image, network_input

    mask = np.zeros((100, 120), dtype=bool)
    mask[30:50, 90:120] = True  # 30 wide, 20 tall, touching the right border
    box = cloth_crop(mask, margin=0.2)
    assert box.side == 42  # 30 px and 20 % of it on each side
    rows, columns = np.nonzero(mask)
    assert box.left <= columns.min() and columns.max() < box.left + box.side
    assert box.top <= rows.min() and rows.max() < box.top + box.side
    assert cloth_crop(np.zeros((8, 8), dtype=bool), 0.2) is None
    assert cloth_crop(mask[:1, :1] | True, 0.2, min_side=16).side == 16
    with pytest.raises(ValueError, match="mask must have shape"):
        cloth_crop(np.zeros(5, dtype=bool), 0.2)
    # Past the border the border pixels repeat.
    image = np.arange(100 * 120 * 3, dtype=np.uint8).reshape(100, 120, 3)
    window = crop_image(image, box)
    assert window.shape == (42, 42, 3)
    inside = 120 - box.left
    assert np.array_equal(
        window[:, inside:], np.repeat(window[:, inside - 1 : inside], 42 - inside, 1)
    )
    assert np.array_equal(window[:, :inside], image[box.top : box.top + 42, box.left :])
    assert network_input(image, 32, box).shape == (3, 32, 32)
    # Image and input pixels are inverse through the window; its corner pixel maps onto 0.
    points = np.array([[91.0, 32.0], [119.0, 49.0], [100.5, 40.25]])
    there = to_input_pixels(points, 32, mask.shape, box)
    assert np.allclose(to_image_pixels(there, 32, mask.shape, box), points)
    first = np.array([[box.left + (42 / 32 - 1) / 2, box.top + (42 / 32 - 1) / 2]])
    assert np.allclose(to_input_pixels(first, 32, mask.shape, box), 0.0)
    assert np.allclose(
        to_image_pixels(there, 32, mask.shape, CropBox(0, 0, 42)) + [box.left, box.top], points
    )


def test_a_cropping_detector_maps_its_peaks_back_to_the_image(tmp_path, monkeypatch):
    detector = KeypointDetector({}, 4, 32, 1.5, crop_margin=0.1)
    image = np.zeros((200, 200, 3), dtype=np.uint8)
    mask = np.zeros((200, 200), dtype=bool)
    mask[40:80, 130:170] = True
    with pytest.raises(ValueError, match="cloth mask"):
        detector.detect(image)
    with pytest.raises(ValueError, match="mask shape"):
        detector.detect(image, mask=mask[:100])
    seen = []

    def one_peak(rgb, box):
        seen.append(box)
        heat = np.zeros((32, 32))
        heat[8, 24] = 0.9  # row 8, column 24
        return heat

    monkeypatch.setattr(detector, "_probabilities", one_peak)
    found = detector.detect(image, threshold=0.5, max_keypoints=1, mask=mask)
    box = seen[0]
    assert box.side == 48 and (box.left, box.top) == (126, 36)
    scale = box.side / 32
    assert np.allclose(found[0], [126 + 24.5 * scale - 0.5, 36 + 8.5 * scale - 0.5, 0.9])
    out = tmp_path / "crop.npz"
    KeypointDetector(_zero_params(), 16, 32, 1.5, crop_margin=0.1).save(out)
    assert KeypointDetector.load(out).crop_margin == pytest.approx(0.1)
    KeypointDetector(_zero_params(), 16, 32, 1.5, crop_margin=5.0).save(out)
    with pytest.raises(ValueError, match="crop_margin"):
        KeypointDetector.load(out)


def _zero_params() -> dict[str, np.ndarray]:
    from clothlab.perception.grasp_points import encoder_decoder_layers

    shipped = KeypointDetector.load(DEFAULT_WEIGHTS).params
    assert set(shipped) == encoder_decoder_layers(4)
    return {k: np.zeros_like(v) for k, v in shipped.items()}


def test_the_shipped_detector_loads_and_bad_files_name_the_command(tmp_path):
    detector = KeypointDetector.load(DEFAULT_WEIGHTS)
    image = np.zeros((96, 160, 3), dtype=np.uint8)
    found = detector.detect(image, max_keypoints=4)
    assert found.shape[1] == 3 and len(found) <= 4
    assert detector.heatmap(image).shape == (detector.input_size, detector.input_size)
    with pytest.raises(FileNotFoundError, match="clothlab train keypoints"):
        KeypointDetector.load(tmp_path / "missing.npz")
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(b"not a zip file")
    with pytest.raises(ValueError, match="not a keypoint detector"):
        KeypointDetector.load(corrupt)
    with pytest.raises(ValueError, match="uint8"):
        detector.detect(image.astype(float))


def test_numpy_inference_matches_torch_and_training_runs(tmp_path):
    torch = pytest.importorskip("torch")
    from clothlab.data.keypoints import RecordKeypoints, record_keypoints
    from clothlab.learning.grasp_net import EncoderDecoder
    from clothlab.learning.train_keypoints import TrainKeypoints, train_keypoints
    from clothlab.perception.keypoints import network_input

    net = EncoderDecoder(3, 1, 4)
    image = np.random.default_rng(0).integers(0, 256, (64, 64, 3), dtype=np.uint8)
    x = network_input(image, 32)
    with torch.no_grad():
        expected = torch.sigmoid(net(torch.from_numpy(x[None])))[0, 0].numpy()
    params = {k: v.detach().numpy().copy() for k, v in net.state_dict().items()}
    detector = KeypointDetector(params, 4, 32, 1.5)
    assert np.allclose(detector.heatmap(image), expected, atol=1e-5)

    data = tmp_path / "keypoints"
    record_keypoints(
        RecordKeypoints(
            out=data, states=1, renders=1, resolution=64, kinds=("flat",), progress=False
        )
    )
    out = tmp_path / "net.npz"
    summary = train_keypoints(
        TrainKeypoints(
            data=data, out=out, epochs=2, batch_size=4, width=4, input_size=32, progress=False
        )
    )
    assert summary["train_images"] + summary["validation_images"] == 12
    assert np.isfinite(summary["history"][-1]["train_loss"])
    trained = KeypointDetector.load(out)
    assert trained.input_size == 32 and (tmp_path / "net_training.json").is_file()
    assert trained.crop_margin is None
    cropping = tmp_path / "crop.npz"
    train_keypoints(
        TrainKeypoints(
            data=data,
            out=cropping,
            epochs=1,
            batch_size=4,
            width=4,
            input_size=32,
            crop_margin=0.2,
            progress=False,
        )
    )
    trained = KeypointDetector.load(cropping)
    assert trained.crop_margin == pytest.approx(0.2)
    views = np.load(next(data.glob("*.npz")))
    assert trained.detect(views["rgb"][0], 0.0, 2, mask=views["mask"][0]).shape == (2, 3)


def test_the_bench_scores_the_engineered_detector_on_flat_towels():
    from clothlab.bench.keypoints import KeypointBench, keypoint_table, run_keypoint_bench

    args = KeypointBench(detector="mask-polygon", states=1, renders=1, kinds=("flat",))
    args.progress = False
    results = run_keypoint_bench(args)
    assert results["images"] == 12 and results["kinds"]["flat"]["images"] == 12
    assert results["pck20"] > 0.9, "a polygon on the true mask finds a flat towel's corners"
    assert 0 <= results["ap10"] <= 1 and results["git_revision"]
    assert keypoint_table(args, results).row_count == 2
    random = run_keypoint_bench(
        KeypointBench(detector="random", states=1, renders=1, kinds=("flat",), progress=False)
    )
    assert random["pck4"] < 0.1
