"""FusionART semantics: fit/partial_fit/predict, committed-first search, >=, ties, growth."""

from __future__ import annotations

import numpy as np
import pytest

from procmem.core.fusion_art import FusionART, l1


def test_fit_resets_and_partial_fit_continues() -> None:
    x = np.array([[0.1, 0.2], [0.8, 0.9], [0.12, 0.2]])
    art = FusionART(widths=[2], rho=0.9)
    art.fit([x])
    assert art.n_nodes == 2 and art.labels_.tolist() == [0, 1, 0]
    art.partial_fit([x[:1]])
    assert art.labels_.tolist() == [0, 1, 0, 0]
    art.fit([x[1:2]])
    assert art.n_nodes == 1 and art.labels_.tolist() == [0]
    np.testing.assert_allclose(art.weights_[0], [[0.8, 0.9, 0.2, 0.1]])


def test_predict_does_not_learn() -> None:
    art = FusionART(widths=[2], rho=0.95).fit([np.array([[0.1, 0.1]])])
    before = art.weights_[0].copy()
    assert art.predict([np.array([[0.9, 0.9]])]).tolist() == [-1]  # fails vigilance
    assert art.predict([np.array([[0.9, 0.9]])], rho=0.0).tolist() == [0]
    np.testing.assert_array_equal(art.weights_[0], before)
    assert art.n_nodes == 1


def test_committed_first_search() -> None:
    """A committed node passing vigilance wins even when an all-ones node would have a higher T."""
    art = FusionART(widths=[1], alpha=1.0, rho=0.3).fit([np.array([[0.0]])])
    art.partial_fit([np.array([[0.65]])])  # m = 0.35 >= 0.3, T = 0.35/2 < T_unc = 1/3
    assert art.n_nodes == 1 and art.labels_.tolist() == [0, 0]


def test_vigilance_is_inclusive_and_ties_go_to_lowest_index() -> None:
    art = FusionART(widths=[4], rho=0.75)
    art.fit([np.eye(4)[[0, 1]]])
    assert art.n_nodes == 2  # one-hot classes: m = (n - 2)/n = 0.5 < 0.75
    art2 = FusionART(widths=[4], rho=0.5).fit([np.eye(4)[[0, 1, 2]]])
    # m == 0.5 exactly passes (>=); sample 2 then matches the shrunk node 0 with only 1/4
    assert art2.labels_.tolist() == [0, 0, 1]
    twin = FusionART(widths=[2], rho=1.0).fit([np.array([[1.0, 0.0]])])
    x = [c[0] for c in twin.code([np.array([1.0, 0.0])])]
    assert twin.learn_one(x, exclude=[0]) == (1, True)  # a duplicate node
    assert twin.search(x) == 0 and twin.search(x, exclude=[0]) == 1  # identical nodes: the lowest index


def test_multi_channel_needs_every_channel_to_resonate() -> None:
    art = FusionART(widths=[3, 2], rho=[1.0, 0.0], gamma=[0.5, 0.5])
    art.fit([np.array([[1, 0, 0], [1, 0, 0]]), np.array([[1, 0], [0, 1]])])
    assert art.labels_.tolist() == [0, 0]
    art = FusionART(widths=[3, 2], rho=[1.0, 1.0], gamma=[0.5, 0.5])
    art.fit([np.array([[1, 0, 0], [1, 0, 0]]), np.array([[1, 0], [0, 1]])])
    assert art.labels_.tolist() == [0, 1]


def test_growing_a_channel_equals_fitting_wide_from_the_start() -> None:
    grown = FusionART(widths=[2, 1]).fit([np.array([[1.0, 0.0]]), np.array([[0.5]])])
    grown.add_inputs(0, 2)
    grown.partial_fit([np.array([[0.0, 0.0, 1.0, 0.0]]), np.array([[0.5]])])
    wide = FusionART(widths=[4, 1]).fit(
        [np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]]), np.array([[0.5], [0.5]])]
    )
    for a, b in zip(grown.weights_, wide.weights_, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(grown.norms(0), l1(wide.weights_[0]))


def test_plain_channel_growth_and_deletion() -> None:
    art = FusionART(widths=[2], complement=False, rho=1.0).fit([np.array([[0.9, 1.0]])])
    art.add_inputs(0)
    np.testing.assert_array_equal(art.weights_[0], [[0.9, 1.0, 0.0]])
    art.delete_inputs(0, [0])
    np.testing.assert_array_equal(art.weights_[0], [[1.0, 0.0]])
    art.partial_fit([np.array([[0.0, 1.0]])])
    art.delete_nodes([0])
    np.testing.assert_array_equal(art.weights_[0], [[0.0, 1.0]])


def test_many_commits_keep_weights_and_norms() -> None:
    rng = np.random.default_rng(3)
    x = rng.random((200, 3))
    art = FusionART(widths=[3], rho=1.0).fit([x])
    assert art.n_nodes == 200
    np.testing.assert_array_equal(art.weights_[0], np.hstack([x, 1 - x]))
    np.testing.assert_array_equal(art.norms(0), l1(np.hstack([x, 1 - x])))


@pytest.mark.parametrize(
    ("kwargs", "channels"),
    [
        ({"widths": [2], "alpha": 0.0}, [np.zeros((1, 2))]),
        ({"widths": [2], "beta": 1.5}, [np.zeros((1, 2))]),
        ({"widths": [2], "rho": [0.5, 0.5]}, [np.zeros((1, 2))]),
        ({"widths": [2]}, [np.zeros((1, 3))]),
        ({"widths": [2]}, [np.full((1, 2), 2.0)]),
        ({"widths": [2, 2]}, [np.zeros((1, 2))]),
    ],
)
def test_bad_parameters_and_inputs(kwargs: dict, channels: list) -> None:  # type: ignore[type-arg]
    with pytest.raises(ValueError):
        FusionART(**kwargs).fit(channels)
