"""Cross-check FusionART against artlib 0.1.12 (docs/memory.md): identical labels and weights.

Grid on scikit-learn's bundled iris data, several presentation orders. artlib is test-only.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

artlib = pytest.importorskip("artlib")
from sklearn.datasets import load_iris  # noqa: E402

from procmem.core.fusion_art import FusionART  # noqa: E402

EPS = 1e-9
RHOS = (0.5, 0.6, 0.75, 0.9)
ALPHAS = (0.001, 0.1, 1.0)
BETAS = (1.0, 0.3)
ORDERS = (0, 1, 2)


def _order(seed: int) -> np.ndarray:
    n = load_iris().data.shape[0]
    return np.arange(n) if seed == 0 else np.random.default_rng(seed).permutation(n)


def _same(ours: FusionART, labels: np.ndarray, weights: list[list[np.ndarray]]) -> None:
    assert ours.n_nodes == len(weights)
    np.testing.assert_array_equal(ours.labels_, labels)
    for k, w in enumerate(ours.weights_):
        np.testing.assert_array_equal(w, np.array([node[k] for node in weights]))


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.slow
def test_fuzzy_art_single_channel(order: int) -> None:
    x = load_iris().data[_order(order)]
    for rho, alpha, beta in itertools.product(RHOS, ALPHAS, BETAS):
        ref = artlib.FuzzyART(rho=rho, alpha=alpha, beta=beta)
        xp = ref.prepare_data(x)
        ref.fit(xp)
        ours = FusionART(widths=[4], alpha=alpha, beta=beta, rho=rho).fit([xp[:, :4]])
        _same(ours, ref.labels_, [[w] for w in ref.W])


@pytest.mark.parametrize("order", ORDERS[:2])
@pytest.mark.slow
def test_fusion_art_two_channels(order: int) -> None:
    """Sepal | petal channels, gamma (0.5, 0.5); artlib with MT~ and rho - eps gives plain >= search.

    Both sides get the same vigilance rho - eps: a mathematical tie m == rho can come out 1 ulp
    below rho in floating point, where ``>= rho`` and ``> rho - eps`` would disagree.
    """
    x = load_iris().data[_order(order)]
    for rho, alpha, beta in itertools.product(
        (0.5, 0.75, 0.9), (0.001, 1.0), BETAS
    ):  # artlib's fusion is slow
        mods = [artlib.FuzzyART(rho=max(rho - EPS, 0.0), alpha=alpha, beta=beta) for _ in range(2)]
        ref = artlib.FusionART(mods, gamma_values=[0.5, 0.5], channel_dims=[4, 4])
        xp = ref.prepare_data([x[:, :2], x[:, 2:]])
        ref.fit(xp, match_tracking="MT~")
        ours = FusionART(widths=[2, 2], alpha=alpha, beta=beta, rho=max(rho - EPS, 0.0), gamma=[0.5, 0.5])
        ours.fit([xp[:, 0:2], xp[:, 4:6]])
        _same(ours, ref.labels_, ref.W)
        np.testing.assert_array_equal(ours.predict([xp[:, 0:2], xp[:, 4:6]], rho=0.0), ref.predict(xp))


@pytest.mark.slow
def test_one_hot_execution_channels() -> None:
    """The F2 layout: one-hot (object, action) pairs; rho = 1 gives one node per distinct pair."""
    rng = np.random.default_rng(7)
    n_obj, n_act = 9, 5
    obj, act = rng.integers(0, n_obj, 60), rng.integers(0, n_act, 60)
    o, b = np.eye(n_obj)[obj], np.eye(n_act)[act]
    for rho, alpha, beta in itertools.product((0.5, 0.8, 0.9, 1.0), (0.001, 0.1), (1.0, 0.5)):
        mods = [artlib.FuzzyART(rho=max(rho - EPS, 0.0), alpha=alpha, beta=beta) for _ in range(2)]
        for mod, n in zip(mods, (n_obj, n_act), strict=True):
            mod.set_data_bounds(np.zeros(n), np.ones(n))
        ref = artlib.FusionART(mods, gamma_values=[0.5, 0.5], channel_dims=[2 * n_obj, 2 * n_act])
        xp = ref.prepare_data([o, b])
        ref.fit(xp, match_tracking="MT~")
        ours = FusionART(widths=[n_obj, n_act], alpha=alpha, beta=beta, rho=rho, gamma=[0.5, 0.5])
        ours.fit([o, b])
        _same(ours, ref.labels_, ref.W)
        if rho == 1.0:
            assert ours.n_nodes == len(set(zip(obj.tolist(), act.tolist(), strict=True)))


class PlainFuzzyART(artlib.FuzzyART):  # type: ignore[misc,name-defined]
    """artlib FuzzyART on non-complement-coded inputs (the F3 case): its own search and learning."""

    def prepare_data(self, X: np.ndarray) -> np.ndarray:  # noqa: N803
        return X

    def validate_data(self, X: np.ndarray) -> None:  # noqa: N803
        assert np.all((X >= 0) & (X <= 1))

    def check_dimensions(self, X: np.ndarray) -> None:  # noqa: N803
        assert X.shape[1] == self.dim_

    def match_criterion(self, i, w, params, cache=None):  # type: ignore[no-untyped-def]
        size = float(np.sum(i))
        return (float(np.sum(np.minimum(i, w))) / size if size > 0 else 1.0), cache


def _noisy_episodes(rng: np.random.Generator, n: int, width: int) -> np.ndarray:
    """Synthetic EM-ART Y vectors: a few decayed steps at random F2 nodes, some with a wrong step."""
    ys = np.zeros((n, width))
    for row in ys:
        length = int(rng.integers(2, 6))
        nodes = rng.choice(width, size=length, replace=False)
        row[nodes] = 0.9 ** np.arange(length - 1, -1, -1)
    return ys


@pytest.mark.parametrize(("rho", "beta"), [(0.6, 1.0), (0.75, 1.0), (0.75, 0.3), (0.9, 0.5), (0.99, 1.0)])
@pytest.mark.slow
def test_f3_plain_channel(rho: float, beta: float) -> None:
    rng = np.random.default_rng(int(rho * 100) + int(beta * 10))
    base = _noisy_episodes(rng, 6, 12)
    ys = np.clip(base[rng.integers(0, 6, 40)] * rng.choice([1.0, 0.9], size=(40, 12)), 0, 1)
    ref = PlainFuzzyART(rho=rho, alpha=0.1, beta=beta)
    ref.dim_ = 12
    ref.fit(ys)
    ours = FusionART(widths=[12], alpha=0.1, beta=beta, rho=rho, complement=False).fit([ys])
    _same(ours, ref.labels_, [[w] for w in ref.W])
