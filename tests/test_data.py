"""Datasets (format, atomic writes, recorder), marker features and the demonstrator."""

import json
import os
import stat

import imageio.v3 as iio
import numpy as np
import pytest

from clothlab.cloth import build_mesh, make_cloth
from clothlab.data import Dataset, DatasetWriter
from clothlab.dmp.action_demos import DEMO_DISTANCES, record_action_demos
from clothlab.perception import fabric_features, feature_dim, feature_visibility
from clothlab.render import Appearance, Camera, Renderer


def _episode(rng, steps=2, frames=(5, 7)):
    return {
        "observation.rgb": rng.integers(0, 255, (steps, 8, 8, 3), dtype=np.uint8),
        "observation.depth": rng.uniform(0.5, 1.0, (steps, 8, 8)).astype(np.float32),
        "action": rng.uniform(-1, 1, (steps, 4)).astype(np.float32),
        "reward": rng.normal(size=steps).astype(np.float32),
        "info.coverage": rng.uniform(0, 1, steps),
        "feature.fabric": rng.normal(size=(steps, 18)).astype(np.float32),
        "frames.gripper": rng.normal(size=(sum(frames), 3)).astype(np.float32),
        "frame_offsets": np.concatenate([[0], np.cumsum(frames)]),
    }


def test_dataset_round_trip_and_partial_files_are_invisible(tmp_path):
    rng = np.random.default_rng(0)
    writer = DatasetWriter(tmp_path / "d", {"task": "flatten", "env": {"cloth": "pentagon-0.35"}})
    arrays = _episode(rng)
    path = writer.write_episode(arrays, {"seed": 3})
    # A recording killed mid-write leaves only a hidden temporary file behind.
    (tmp_path / "d" / ".episode_000001-x.tmp").write_bytes(b"partial")
    dataset = Dataset(tmp_path / "d")
    assert len(dataset) == 1
    episode = dataset.episode(0)
    assert episode["episode"] == {"seed": 3} and dataset.episode_meta(0) == {"seed": 3}
    for key, value in arrays.items():
        np.testing.assert_array_equal(episode[key], value)
    offsets = episode["frame_offsets"]
    np.testing.assert_array_equal(
        episode["frames.gripper"][offsets[1] : offsets[2]], arrays["frames.gripper"][5:]
    )
    assert dataset.steps(("feature.fabric",))["feature.fabric"].shape == (2, 18)
    # Files are as readable as any other file the user makes (not mkstemp's 0600).
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
    assert stat.S_IMODE((tmp_path / "d" / "meta.json").stat().st_mode) == 0o666 & ~umask
    # Other settings are refused, naming the setting; the same settings need resume.
    with pytest.raises(ValueError, match=r"other settings: env\.cloth"):
        DatasetWriter(tmp_path / "d", {"task": "flatten", "env": {"cloth": "tshirt"}})
    with pytest.raises(ValueError, match="--resume"):
        DatasetWriter(tmp_path / "d", {"task": "flatten", "env": {"cloth": "pentagon-0.35"}})
    again = DatasetWriter(
        tmp_path / "d", {"task": "flatten", "env": {"cloth": "pentagon-0.35"}}, resume=True
    )
    assert again.recorded_seeds() == {3}
    again.write_episode(_episode(rng), {"seed": 4})
    assert len(Dataset(tmp_path / "d")) == 2
    with pytest.raises(FileNotFoundError, match="clothlab record"):
        Dataset(tmp_path / "nothing")
    (tmp_path / "d" / "episode_000002.npz").write_bytes(b"garbage")
    with pytest.raises(ValueError, match="not a valid episode file"):
        Dataset(tmp_path / "d").episode(2)
    meta = json.loads((tmp_path / "d" / "meta.json").read_text())
    assert meta["format_version"] == 2


@pytest.mark.parametrize("color", ["white", "purple", "yellow"])
def test_features_of_a_flat_pentagon_find_every_marked_corner(color):
    mesh = build_mesh(make_cloth("pentagon-0.35"))
    camera = Camera.top_down(resolution=128, extent=0.7)
    angle = 0.4
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    xy = mesh.rest_positions @ rotation.T + [0.05, -0.03]
    positions = np.concatenate([xy, np.full((len(xy), 1), 0.0015)], axis=1)[None]
    out = Renderer(camera, mesh, Appearance.fabric(color)).render(positions)
    features = fabric_features(out.rgb, out.depth, camera.plane_depth(0.0), 5)
    assert features.shape == (1, feature_dim(5)) == (1, 18)
    assert feature_visibility(features).all()
    regions = features.reshape(6, 3)
    pixels, _ = camera.project(positions[0, mesh.corner_indices])
    truth = pixels / 127 * 2 - 1
    # A corner region's centre lies a few pixels inside its corner (the mark is a disk).
    assert np.abs(regions[:5, :2] - truth).max() * 63.5 < 4.0
    assert np.all(np.abs(regions[:, 2]) < 0.2)  # flat: heights near zero
    # Folding a corner under hides it: its slot says "not visible".
    hidden = positions.copy()
    corner = xy[mesh.corner_indices[2]]
    inward = -corner / np.linalg.norm(corner)  # toward the centre
    depth_into = (xy - corner) @ inward
    flap = depth_into < 0.05
    hidden[0, flap, :2] += (2 * (0.05 - depth_into[flap]))[:, None] * inward
    hidden[0, flap, 2] = 0.0005  # under the layer at 1.5 mm
    out = Renderer(camera, mesh, Appearance.fabric(color)).render(hidden)
    visibility = feature_visibility(fabric_features(out.rgb, out.depth, camera.plane_depth(0.0), 5))
    assert visibility[0].tolist() == [True, True, False, True, True, True]


def test_action_demonstrations_are_noisy_lifts_to_the_place_point():
    demos = record_action_demos()
    assert sorted(demos) == list(DEMO_DISTANCES)
    for distance, trajectories in demos.items():
        assert len(trajectories) == 5
        heights = [t[:, 3].max() for t in trajectories]
        assert 0.2 * distance < min(heights) and max(heights) < 0.5 * distance + 0.03
        for t in trajectories:
            np.testing.assert_allclose(t[-1, 1:], [distance, 0, 0])
        assert np.std(heights) > 0  # the person varies
    np.testing.assert_array_equal(record_action_demos()[0.35][2], demos[0.35][2])


def test_recorder_writes_labelled_episodes_and_resume_skips_recorded_seeds(tmp_path):
    from clothlab.data.record import RecordConfig, record

    config = RecordConfig(out=tmp_path / "demos", episodes=2, num_envs=2, progress=False)
    summary = record(config)
    dataset = Dataset(config.out)
    assert len(dataset) == 2 and summary["states"] == len(dataset.steps()["action"])
    assert dataset.meta["env"]["color"] == "white" and dataset.meta["env"]["markers"] is True
    assert dataset.meta["policy"] == "demonstrator" and dataset.meta["labeler"] is None
    episode = dataset.episode(0)
    assert episode["feature.fabric"].shape[1] == 18
    assert episode["observation.rgb"].shape[1:] == (128, 128, 3)
    assert episode["frame_offsets"][-1] == len(episode["frames.gripper"]) > 0
    assert episode["info.coverage"][-1] > episode["info.initial_coverage"][0]
    assert sorted(dataset.episode_meta(i)["seed"] for i in range(2)) == [0, 1]
    # The same command again is refused (it would duplicate the seeds) ...
    with pytest.raises(ValueError, match="--resume"):
        record(config)
    # ... other settings are refused before anything is simulated ...
    with pytest.raises(ValueError, match="other settings: env.color"):
        record(RecordConfig(out=config.out, episodes=3, color="purple", progress=False))
    # ... and --resume records exactly the missing seeds.
    more = record(RecordConfig(out=config.out, episodes=3, resume=True, progress=False))
    assert more["episodes"] == 1 and more["skipped"] == 2
    seeds = sorted(Dataset(config.out).episode_meta(i)["seed"] for i in range(3))
    assert seeds == [0, 1, 2]


def test_export_to_the_lerobot_layout_keeps_every_frame(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    from clothlab.cli import main
    from clothlab.data.record import RecordConfig, record

    record(RecordConfig(out=tmp_path / "demos", episodes=2, num_envs=2, progress=False))
    main(["export", "lerobot", str(tmp_path / "demos"), str(tmp_path / "lerobot")])
    root = tmp_path / "lerobot"
    info = json.loads((root / "meta" / "info.json").read_text())
    source = Dataset(tmp_path / "demos")
    total = sum(len(source.episode(i)["action"]) for i in range(2))
    assert info["codebase_version"] == "v3.0" and info["total_episodes"] == 2
    assert info["total_frames"] == total
    assert info["features"]["observation.images.rgb"]["dtype"] == "image"
    frames = pq.read_table(root / "data" / "chunk-000" / "file-000.parquet").to_pydict()
    assert frames["index"] == list(range(total))
    first = source.episode(0)
    np.testing.assert_allclose(frames["action"][: len(first["action"])], first["action"])
    png = frames["observation.images.rgb"][0]["bytes"]
    np.testing.assert_array_equal(iio.imread(png), first["observation.rgb"][0])
    episodes = pq.read_table(root / "meta" / "episodes" / "chunk-000" / "file-000.parquet")
    rows = episodes.to_pylist()
    assert [r["dataset_to_index"] - r["dataset_from_index"] for r in rows] == [
        len(source.episode(i)["action"]) for i in range(2)
    ]
    stats = json.loads((root / "meta" / "stats.json").read_text())
    assert np.array(stats["observation.images.rgb"]["mean"]).shape == (3, 1, 1)
    assert stats["action"]["count"] == [total]
    with pytest.raises(SystemExit):  # the output exists: refused without --overwrite
        main(["export", "lerobot", str(tmp_path / "demos"), str(root)])
