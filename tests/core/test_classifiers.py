import numpy as np
import pytest

from procmem.core.classifiers import Forest, LinearOvR


def _blobs(n=60, seed=0):
    rng = np.random.default_rng(seed)
    centres = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]])
    X = np.vstack([rng.normal(c, 0.3, (n, 2)) for c in centres])
    y = np.repeat(np.array(["a", "b", "c"]), n)
    return X, y


def test_one_vs_rest_separates_three_known_classes_and_matches_sklearn():
    from sklearn.svm import LinearSVC

    X, y = _blobs()
    model = LinearOvR().fit(X, y)
    assert model.coef_.shape == (3, 2) and list(model.classes_) == ["a", "b", "c"]
    Xt, yt = _blobs(seed=1)
    assert (model.predict(Xt) == yt).mean() > 0.98
    ref = LinearSVC(loss="hinge", dual=True, max_iter=20000, random_state=0).fit(X, y)
    assert np.allclose(model.decision_function(Xt), ref.decision_function(Xt))


def test_two_classes_get_two_opposite_rows():
    X, y = _blobs()
    keep = y != "c"
    model = LinearOvR().fit(X[keep], y[keep])
    assert model.coef_.shape == (2, 2)
    assert np.allclose(model.coef_[0], -model.coef_[1])
    assert model.predict(np.array([[0.0, 0.0], [3.0, 0.0]])).tolist() == ["a", "b"]


def test_standardised_columns_are_folded_into_the_weights():
    X, y = _blobs()
    X = np.hstack([X, 1000.0 * X[:, :1] + 5000.0])  # a badly scaled copy of column 0
    model = LinearOvR(scale_from=2).fit(X, y)
    assert model.scale_[2] > 100 and model.scale_[0] == 1.0
    assert (model.predict(X) == y).mean() > 0.98
    again = LinearOvR.from_arrays(model.to_arrays("m"), "m")
    assert np.array_equal(again.decision_function(X), model.decision_function(X))


def test_rejects_one_class_and_mismatched_arrays():
    with pytest.raises(ValueError, match="2 classes"):
        LinearOvR().fit(np.zeros((3, 2)), np.array(["a"] * 3))
    arrays = LinearOvR().fit(*_blobs()).to_arrays("m")
    arrays["m_classes"] = arrays["m_classes"][:2]
    with pytest.raises(ValueError, match="weights"):
        LinearOvR.from_arrays(arrays, "m")


def test_forest_from_arrays_matches_sklearn_and_is_deterministic():
    from sklearn.ensemble import RandomForestClassifier

    X, y = _blobs()
    X = np.hstack([X, np.random.default_rng(2).normal(0, 1, (len(X), 3))])  # 3 noise columns
    model = Forest(n_estimators=20).fit(X, y)
    Xt, yt = _blobs(seed=1)
    Xt = np.hstack([Xt, np.zeros((len(Xt), 3))])
    assert (model.predict(Xt) == yt).mean() > 0.95
    ref = RandomForestClassifier(n_estimators=20, min_samples_leaf=3, random_state=0).fit(X, y)
    assert np.allclose(model.decision_function(Xt), ref.predict_proba(Xt), atol=1e-6)
    again = Forest.from_arrays(model.to_arrays("m"), "m")
    assert np.array_equal(again.decision_function(Xt), model.decision_function(Xt))
    refit = Forest(n_estimators=20).fit(X, y).to_arrays("m")
    assert all(np.array_equal(v, refit[k]) for k, v in model.to_arrays("m").items())


def test_forest_rejects_one_class_and_broken_arrays():
    with pytest.raises(ValueError, match="2 classes"):
        Forest().fit(np.zeros((3, 2)), np.array(["a"] * 3))
    arrays = Forest(n_estimators=3).fit(*_blobs()).to_arrays("m")
    short = {**arrays, "m_threshold": arrays["m_threshold"][:-1]}
    with pytest.raises(ValueError, match="node arrays"):
        Forest.from_arrays(short, "m")
    dangling = {**arrays, "m_left": arrays["m_left"] + len(arrays["m_left"])}
    with pytest.raises(ValueError, match="out of range"):
        Forest.from_arrays(dangling, "m")
