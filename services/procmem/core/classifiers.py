"""One-vs-rest linear SVMs (the paper's Eq. 1-2), kept as plain arrays.

``fit`` trains M binary hinge-loss problems with liblinear (``LinearSVC``, class i against the
rest) and keeps only ``coef_`` (M, d) and ``intercept_`` (M,); prediction is
argmax(x W^T + b), which gives LinearSVC's labels without its per-call validation overhead.
Columns from ``scale_from`` on are standardised (speeds and distances next to unit-length
SIFT), with the mean and scale stored alongside the weights.
"""

from __future__ import annotations

import warnings

import numpy as np


class LinearOvR:
    """Linear one-vs-rest classifier; saved and loaded through ``to_arrays``/``from_arrays``."""

    def __init__(
        self, *, C: float = 1.0, loss: str = "hinge", max_iter: int = 20000, scale_from: int | None = None
    ):
        self.C = C
        self.loss = loss
        self.max_iter = max_iter
        self.scale_from = scale_from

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
        svm = LinearSVC(C=self.C, loss=self.loss, dual=True, max_iter=self.max_iter, random_state=0)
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
        """(n, M) decision values w_i^T x + b_i."""
        return np.asarray(X, np.float64) @ self.coef_.T + self.intercept_

    def predict(self, X: np.ndarray) -> np.ndarray:
        return self.classes_[np.argmax(self.decision_function(X), axis=1)]

    def to_arrays(self, prefix: str) -> dict[str, np.ndarray]:
        """The learned arrays, named ``<prefix>_coef`` etc. (class names as a unicode array)."""
        return {
            f"{prefix}_coef": self.coef_,
            f"{prefix}_intercept": self.intercept_,
            f"{prefix}_classes": np.asarray(self.classes_, dtype=str),
        }

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], prefix: str) -> LinearOvR:
        model = cls()
        model.coef_ = np.asarray(arrays[f"{prefix}_coef"], np.float64)
        model.intercept_ = np.asarray(arrays[f"{prefix}_intercept"], np.float64)
        model.classes_ = np.asarray(arrays[f"{prefix}_classes"], dtype=str)
        if model.coef_.shape[0] != len(model.classes_) or model.intercept_.shape != (len(model.classes_),):
            raise ValueError(f"{prefix}: {model.coef_.shape} weights for {len(model.classes_)} classes")
        return model
