"""The compiled SOM training gives MiniSom's weights bit for bit (methods/kohonen/som_training.py)."""

from __future__ import annotations

import numpy as np
import pytest
from minisom import MiniSom

from gslbench.methods.kohonen.classifier import KohonenClassifier
from gslbench.methods.kohonen.som_training import train_som
from gslbench.methods.tiny_rooms import tiny_rooms


def _pair(shape: tuple[int, int], sigma: float, lr: float, seed: int, z: np.ndarray, pca: bool) -> tuple[MiniSom, MiniSom]:
    maps = []
    for _ in range(2):
        som = MiniSom(*shape, 2, sigma=sigma, learning_rate=lr, random_seed=seed)
        som.pca_weights_init(z) if pca else som.random_weights_init(z)
        maps.append(som)
    return maps[0], maps[1]


@pytest.mark.parametrize("shape, sigma, lr, n, iterations, pca", [
    ((8, 8), 1.0, 0.5, 700, 3000, True),       # the method's defaults, fewer iterations
    ((10, 10), 1.35, 0.89, 120, 2000, False),  # more iterations than samples: each sample several times
    ((3, 7), 0.6, 0.2, 5000, 1500, True),      # fewer iterations than samples; a non-square map
])
def test_compiled_training_equals_minisom_bit_for_bit(shape, sigma, lr, n, iterations, pca):
    rng = np.random.default_rng(n)
    z = rng.normal(size=(n, 2)) * [1.0, 0.4] + rng.uniform(-1, 1, size=2)
    reference, compiled = _pair(shape, sigma, lr, n, z, pca)
    reference.train(z, iterations, random_order=True)
    train_som(compiled, z, iterations)
    assert np.array_equal(reference.get_weights(), compiled.get_weights())
    # the generator was drawn exactly as by train: its next draws agree
    assert reference._random_generator.rand() == compiled._random_generator.rand()


def test_the_kohonen_method_trains_the_maps_minisom_would():
    """A fitted Kohonen's room maps against MiniSom.train run on the same centred clouds and seeds."""
    train, y, _, _ = tiny_rooms(train_per_room=2)
    model = KohonenClassifier(iterations=1500, fine_shift=False, prune_dormant=False, random_state=3)
    clouds = model.prepare(train)
    model.fit(clouds, y)
    seeds = np.random.RandomState(3).randint(0, 2**31 - 1, size=len(model.classes_))
    for label, seed, weights in zip(model.classes_, seeds, model.weights_):
        points = np.concatenate([c for c, lab in zip(clouds, y) if lab == label])
        centre, scale = points.mean(axis=0), np.sqrt(float(points.var(axis=0).mean()))
        som = MiniSom(8, 8, 2, sigma=model.sigma, learning_rate=model.learning_rate, random_seed=int(seed))
        som.pca_weights_init((points - centre) / scale)
        som.train((points - centre) / scale, 1500, random_order=True)
        assert np.array_equal(weights, som.get_weights().reshape(-1, 2) * scale + centre)


def test_train_som_refuses_no_iterations():
    som = MiniSom(2, 2, 2, random_seed=0)
    with pytest.raises(ValueError, match="num_iteration"):
        train_som(som, np.zeros((3, 2)), 0)
