"""The recognition classifiers, kept as plain arrays: one-vs-rest linear SVMs and a random forest.

``LinearOvR`` (objects; the paper's Eq. 1-2): ``fit`` trains M binary hinge-loss problems with
liblinear (``LinearSVC``, class i against the rest) and keeps only ``coef_`` (M, d) and
``intercept_`` (M,); prediction is argmax(x W^T + b), which gives LinearSVC's labels without its
per-call validation overhead. Columns from ``scale_from`` on are standardised, with the mean and
scale folded into the weights. ``Forest`` (actions): sklearn's random forest as node arrays,
descended in numpy.
"""

from __future__ import annotations

import warnings

import numpy as np


class LinearOvR:
    """Linear one-vs-rest classifier; saved and loaded through ``to_arrays``/``from_arrays``."""

    def __init__(
        self,
        *,
        C: float = 1.0,
        loss: str = "hinge",
        max_iter: int = 20000,
        scale_from: int | None = None,
        class_weight: str | None = None,
    ):
        self.C = C
        self.loss = loss
        self.max_iter = max_iter
        self.scale_from = scale_from
        self.class_weight = class_weight

    def _scaled(self, X: np.ndarray) -> np.ndarray:
        return (np.asarray(X, np.float64) - self.mean_) / self.scale_

    def fit(self, X: np.ndarray, y: np.ndarray) -> LinearOvR:
        from sklearn.exceptions import ConvergenceWarning
        from sklearn.svm import LinearSVC

        X = np.asarray(X, np.float64)
        y = np.asarray(y)
        d = X.shape[1]
        self.mean_ = np.zeros(d)
        self.scale_ = np.ones(d)
        if self.scale_from is not None:
            cols = slice(self.scale_from, None)
            self.mean_[cols] = X[:, cols].mean(axis=0)
            std = X[:, cols].std(axis=0)
            self.scale_[cols] = np.where(std > 1e-12, std, 1.0)
        self.classes_ = np.unique(y)
        if len(self.classes_) < 2:
            raise ValueError(f"need at least 2 classes to train, got {list(self.classes_)}")
        svm = LinearSVC(
            C=self.C,
            loss=self.loss,
            dual=True,
            max_iter=self.max_iter,
            random_state=0,
            class_weight=self.class_weight,
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            svm.fit(self._scaled(X), y)
        coef, intercept = svm.coef_, svm.intercept_
        if len(self.classes_) == 2:  # liblinear learns one w for two classes: make it two rows
            coef, intercept = np.vstack([-coef, coef]), np.concatenate([-intercept, intercept])
        # fold the standardisation into the weights: w.(x-m)/s + b = (w/s).x + (b - w.(m/s))
        self.coef_ = coef / self.scale_[None, :]
        self.intercept_ = intercept - self.coef_ @ self.mean_
        return self

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """(n, M) decision values w_i^T x + b_i; a class with several rows (``extend``) scores
        the largest of them."""
        values = np.asarray(X, np.float64) @ self.coef_.T + self.intercept_
        rows = getattr(self, "rows_", None)
        if rows is None:
            return values
        out = np.full((len(values), len(self.classes_)), -np.inf)
        for row, k in enumerate(rows):
            np.maximum(out[:, k], values[:, row], out=out[:, k])
        return out

    def predict(self, X: np.ndarray) -> np.ndarray:
        return self.classes_[np.argmax(self.decision_function(X), axis=1)]

    def extend(self, label: str, coef: np.ndarray, intercept: float) -> LinearOvR:
        """Add one linear detector for ``label`` (a new class, or another view of one it knows:
        a real object the renders' class never saw); every other class keeps its weights."""
        rows = getattr(self, "rows_", None)
        rows = list(range(len(self.classes_))) if rows is None else list(rows)
        names = [str(c) for c in self.classes_]
        if label not in names:
            names.append(label)
        rows.append(names.index(label))
        self.coef_ = np.vstack([self.coef_, np.asarray(coef, np.float64)[None, :]])
        self.intercept_ = np.append(self.intercept_, float(intercept))
        self.classes_ = np.asarray(names, dtype=str)
        self.rows_ = np.asarray(rows, np.int64)
        return self

    def to_arrays(self, prefix: str) -> dict[str, np.ndarray]:
        """The learned arrays, named ``<prefix>_coef`` etc. (class names as a unicode array;
        ``<prefix>_rows``, each row's class index, once ``extend`` has added rows)."""
        arrays = {
            f"{prefix}_coef": self.coef_,
            f"{prefix}_intercept": self.intercept_,
            f"{prefix}_classes": np.asarray(self.classes_, dtype=str),
        }
        rows = getattr(self, "rows_", None)
        if rows is not None:
            arrays[f"{prefix}_rows"] = np.asarray(rows, np.int64)
        return arrays

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], prefix: str) -> LinearOvR:
        model = cls()
        model.coef_ = np.asarray(arrays[f"{prefix}_coef"], np.float64)
        model.intercept_ = np.asarray(arrays[f"{prefix}_intercept"], np.float64)
        model.classes_ = np.asarray(arrays[f"{prefix}_classes"], dtype=str)
        n = len(model.classes_)
        if f"{prefix}_rows" in arrays:
            model.rows_ = np.asarray(arrays[f"{prefix}_rows"], np.int64)
            n = len(model.rows_)
            if model.rows_.min(initial=0) < 0 or model.rows_.max(initial=0) >= len(model.classes_):
                raise ValueError(f"{prefix}: row classes outside the {len(model.classes_)} classes")
        if model.coef_.shape[0] != n or model.intercept_.shape != (n,):
            raise ValueError(f"{prefix}: {model.coef_.shape} weights for {n} rows")
        return model


class Forest:
    """Random forest kept as plain arrays; ``decision_function`` is the mean leaf class
    distribution (sklearn's ``predict_proba``), so the largest value is the predicted class.

    ``fit`` grows sklearn's ``RandomForestClassifier`` (seeded, one thread) and keeps its trees as
    concatenated node arrays; a leaf points to itself, so every tree is descended ``depth_``
    times in one vectorised step per level. Trees threshold each feature where the classes
    part, which suits kinematics whose telling range ("still" vs "slow") is a small part of
    their spread; the linear SVMs, even on standardised radial-basis bumps, could not use it.
    """

    def __init__(
        self,
        *,
        n_estimators: int = 100,
        min_samples_leaf: int = 3,
        max_leaf_nodes: int | None = None,
        random_state: int = 0,
    ):
        self.n_estimators = n_estimators
        self.min_samples_leaf = min_samples_leaf
        self.max_leaf_nodes = max_leaf_nodes
        """Leaves per tree at most (None: unbounded): bounds the model's size on large sets."""
        self.random_state = random_state

    def fit(self, X: np.ndarray, y: np.ndarray) -> Forest:
        from sklearn.ensemble import RandomForestClassifier

        X = np.asarray(X, np.float64)
        self.classes_ = np.unique(np.asarray(y))
        if len(self.classes_) < 2:
            raise ValueError(f"need at least 2 classes to train, got {list(self.classes_)}")
        rf = RandomForestClassifier(
            n_estimators=self.n_estimators,
            min_samples_leaf=self.min_samples_leaf,
            max_leaf_nodes=self.max_leaf_nodes,
            random_state=self.random_state,
            n_jobs=1,
        ).fit(X, y)
        feature, threshold, left, right, value, roots = [], [], [], [], [], []
        offset = 0
        for est in rf.estimators_:
            t = est.tree_
            nodes = np.arange(t.node_count)
            leaf = t.children_left < 0
            roots.append(offset)
            feature.append(np.where(leaf, 0, t.feature))
            threshold.append(np.where(leaf, 0.0, t.threshold))
            left.append(np.where(leaf, nodes, t.children_left) + offset)
            right.append(np.where(leaf, nodes, t.children_right) + offset)
            v = t.value[:, 0, :]
            value.append(v / v.sum(axis=1, keepdims=True))
            offset += t.node_count
        self.feature_ = np.concatenate(feature).astype(np.int32)
        self.threshold_ = np.concatenate(threshold)
        self.left_ = np.concatenate(left).astype(np.int32)
        self.right_ = np.concatenate(right).astype(np.int32)
        self.value_ = np.concatenate(value).astype(np.float32).astype(np.float64)  # as saved
        self.roots_ = np.asarray(roots, np.int32)
        self.depth_ = max(est.tree_.max_depth for est in rf.estimators_)
        self.n_features_in_ = X.shape[1]
        return self

    def decision_function(self, X: np.ndarray) -> np.ndarray:
        """(n, M) fraction of the trees' training samples of each class in the reached leaves.

        All trees descend together, one level per step (a gather of each tree's current node),
        so a frame costs trees x depth lookups whatever the forest's node count."""
        # sklearn compares float32 features with float64 thresholds; so does this
        X = np.asarray(X, np.float64).astype(np.float32).astype(np.float64)
        out = np.empty((len(X), len(self.classes_)))
        feature, threshold, left, right = self.feature_, self.threshold_, self.left_, self.right_
        for i, x in enumerate(X):
            node = self.roots_
            for _ in range(self.depth_):  # ``take``: the same gathers, a third cheaper than indexing
                node = np.where(
                    x.take(feature.take(node)) > threshold.take(node), right.take(node), left.take(node)
                )
            out[i] = self.value_.take(node, axis=0).mean(axis=0)
        return out

    def predict(self, X: np.ndarray) -> np.ndarray:
        return self.classes_[np.argmax(self.decision_function(X), axis=1)]

    def to_arrays(self, prefix: str) -> dict[str, np.ndarray]:
        """The node arrays, named ``<prefix>_feature`` etc. (class probabilities as float32)."""
        return {
            f"{prefix}_feature": self.feature_.astype(np.int16),
            f"{prefix}_threshold": self.threshold_,
            f"{prefix}_left": self.left_,
            f"{prefix}_right": self.right_,
            f"{prefix}_value": self.value_.astype(np.float32),
            f"{prefix}_roots": self.roots_,
            f"{prefix}_shape": np.asarray([self.depth_, self.n_features_in_]),
            f"{prefix}_classes": np.asarray(self.classes_, dtype=str),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], prefix: str) -> Forest:
        model = cls()
        model.feature_ = np.asarray(arrays[f"{prefix}_feature"], np.int32)
        model.threshold_ = np.asarray(arrays[f"{prefix}_threshold"], np.float64)
        model.left_ = np.asarray(arrays[f"{prefix}_left"], np.int32)
        model.right_ = np.asarray(arrays[f"{prefix}_right"], np.int32)
        model.value_ = np.asarray(arrays[f"{prefix}_value"], np.float64)
        model.roots_ = np.asarray(arrays[f"{prefix}_roots"], np.int32)
        model.depth_, model.n_features_in_ = (int(v) for v in arrays[f"{prefix}_shape"])
        model.classes_ = np.asarray(arrays[f"{prefix}_classes"], dtype=str)
        n = len(model.feature_)
        sizes = {len(a) for a in (model.threshold_, model.left_, model.right_, model.value_)}
        links = np.concatenate([model.left_, model.right_, model.roots_])
        if sizes != {n} or model.value_.shape[1:] != (len(model.classes_),) or links.min(initial=0) < 0:
            raise ValueError(f"{prefix}: node arrays do not fit {n} nodes and {len(model.classes_)} classes")
        if links.max(initial=0) >= n or model.feature_.max(initial=0) >= model.n_features_in_:
            raise ValueError(f"{prefix}: node links or features out of range")
        return model
