"""Mixture density network: multimodality, training smoke test, weight files, augmentation."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from clothlab.learning.augment import AugmentConfig, augment  # noqa: E402
from clothlab.learning.mdn import (  # noqa: E402
    MDN,
    MDNConfig,
    TrainConfig,
    count_parameters,
    save_mdn,
    train_mdn,
)
from clothlab.perception import relative_to_edge  # noqa: E402
from clothlab.policies.bc import MDNWeights  # noqa: E402


def _two_mode_problem(n=600, seed=0):
    """The same input leads to one of two equally likely pick-and-place vectors."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
    mode = rng.integers(0, 2, n)
    centre = np.where(mode[:, None] == 0, 0.5, -0.5) * np.ones((n, 4))
    y = centre + 0.2 * x[:, :1] + rng.normal(0, 0.03, (n, 4))
    return x, y.astype(np.float32)


def test_mdn_recovers_both_modes_where_one_gaussian_averages():
    x, y = _two_mode_problem()
    episodes = np.arange(len(x))
    config = TrainConfig(epochs=60, batch_size=64, learning_rate=3e-3, augment=None)
    mixture = train_mdn(x, y, episodes, MDNConfig(2, 3, (64, 64), relative=False), config).model
    single = train_mdn(x, y, episodes, MDNConfig(2, 1, (64, 64), relative=False), config).model
    query = torch.zeros((1, 2))
    with torch.no_grad():
        log_alpha, mu, _ = mixture(query)
        _, mu_single, _ = single(query)
    alpha = log_alpha.exp()[0].numpy()
    means = mu[0].numpy()
    strong = means[alpha > 0.2]
    assert len(strong) >= 2
    # Both modes (+0.5 and -0.5 in every coordinate) are represented by a strong component.
    assert np.min(np.abs(strong - 0.5).max(axis=1)) < 0.1
    assert np.min(np.abs(strong + 0.5).max(axis=1)) < 0.1
    # The single Gaussian sits between the modes, on neither.
    assert np.abs(mu_single[0, 0].numpy()).max() < 0.2


def test_parameter_count_and_seed_reproducibility():
    assert 40_000 < count_parameters(MDN(MDNConfig(num_components=7))) < 50_000
    x, y = _two_mode_problem(200)
    config = TrainConfig(epochs=3, seed=5, augment=None)
    a = train_mdn(x, y, np.arange(200) // 5, MDNConfig(2, 2, (16,), relative=False), config)
    b = train_mdn(x, y, np.arange(200) // 5, MDNConfig(2, 2, (16,), relative=False), config)
    assert a.train_loss == b.train_loss and a.validation_loss == b.validation_loss


def test_numpy_inference_equals_torch_and_bad_files_are_named(tmp_path):
    model = MDN(MDNConfig(input_dim=18, num_components=3, hidden=(32, 32)))
    path = tmp_path / "w.npz"
    save_mdn(model, path, {"cloth": "pentagon-0.35"})
    weights = MDNWeights(path)
    x = np.random.default_rng(0).normal(size=(5, 18)).astype(np.float32)
    x[:, 2::3] = np.abs(x[:, 2::3])  # every region visible
    x[1, 5] = -1.0  # one unseen
    alpha, mu, sigma = weights.mixture(x)
    relative, centre = relative_to_edge(x)  # the network works in edge-relative coordinates
    with torch.no_grad():
        log_alpha, mu_t, log_sigma = model(torch.from_numpy(relative))
    np.testing.assert_allclose(alpha, log_alpha.exp().numpy(), atol=1e-5)
    np.testing.assert_allclose(mu, mu_t.numpy() + np.tile(centre, 2)[:, None], atol=1e-5)
    np.testing.assert_allclose(sigma, log_sigma.exp().numpy(), rtol=1e-4)
    with pytest.raises(ValueError, match="features must have shape"):
        weights.mixture(x[:, :5])
    with pytest.raises(FileNotFoundError, match="clothlab train bc"):
        MDNWeights(tmp_path / "missing.npz")
    corrupt = tmp_path / "corrupt.npz"
    corrupt.write_bytes(path.read_bytes()[:200])
    with pytest.raises(ValueError, match="not a valid clothlab MDN weight file"):
        MDNWeights(corrupt)


def test_relative_coordinates_keep_the_edge_absolute_and_unseen_regions_unseen():
    features = np.array([[0.3, 0.2, 0.5, 0.0, 0.0, -1.0, 0.1, -0.1, 0.2]], np.float32)
    relative, centre = relative_to_edge(features)
    np.testing.assert_allclose(centre, [[0.1, -0.1]])
    np.testing.assert_allclose(relative, [[0.2, 0.3, 0.5, 0.0, 0.0, -1.0, 0.1, -0.1, 0.2]])


def test_augmentation_moves_features_and_labels_together():
    rng = np.random.default_rng(0)
    regions = np.array([[0.2, 0.1, 0.4], [-0.3, 0.2, 0.1], [0.0, 0.0, -1.0]])
    features = np.tile(regions.reshape(1, -1), (50, 1)).astype(np.float32)
    labels = np.tile(np.array([[0.2, 0.1, -0.3, 0.2]]), (50, 1)).astype(np.float32)
    config = AugmentConfig(deformation=0.0, probability=1.0)
    out_f, out_l = augment(features, labels, rng, config)
    out = out_f.reshape(50, 3, 3)
    # Labels were the positions of regions 0 and 1: they still are after rotation + scaling.
    np.testing.assert_allclose(out[:, 0, :2], out_l[:, :2], atol=1e-6)
    np.testing.assert_allclose(out[:, 1, :2], out_l[:, 2:], atol=1e-6)
    np.testing.assert_array_equal(out[:, 2], np.tile([0.0, 0.0, -1.0], (50, 1)))  # unseen
    np.testing.assert_allclose(out[:, 0, 2], 0.4, atol=1e-6)  # heights unchanged
    assert np.std(out[:, 0, 0]) > 0.05
