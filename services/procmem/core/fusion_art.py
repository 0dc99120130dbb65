"""Multi-channel fusion ART (the paper's eqs. 3-5; docs/memory.md), scikit-learn style, vectorised over nodes.

Both EM-ART layers are this network: F1 -> F2 with two complement-coded one-hot channels
(object, action), F2 -> F3 with one plain channel (the decayed sequence vector). The search is
committed-first (a new node only after every committed node failed vigilance), resonance needs
``m^k >= rho^k`` on every channel, ties go to the lowest index and there is no match tracking.
Because no reset changes another node's choice or match value, "try nodes in descending T until
one resonates" equals "the best-T node among those that pass vigilance": one masked argmax, no
loop over nodes. Sums run left to right (``np.cumsum``), like artlib's numba loops, so exact ties
(m == rho) fall the same way in both.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

Floats = float | Sequence[float]


def l1(a: np.ndarray) -> np.ndarray:
    """Row sums of a non-negative array, added strictly left to right (reproducible ties)."""
    if a.shape[-1] == 0:
        return np.zeros(a.shape[:-1])
    return np.cumsum(a, axis=-1)[..., -1]


def _per_channel(value: Floats, n: int, name: str) -> np.ndarray:
    arr = np.full(n, float(value)) if isinstance(value, int | float) else np.asarray(value, dtype=float)
    if arr.shape != (n,):
        raise ValueError(f"{name} needs one value per channel ({n}), got {value!r}")
    return arr


class FusionART:
    """Fusion ART over K channels with per-channel choice, learning rate, contribution and vigilance.

    ``widths`` are the raw channel widths n_k (before complement coding); ``complement`` says per
    channel whether inputs are complement coded (x = (I, 1 - I), |x| = n_k) or used as they are
    (|x| = sum x). Learned state: ``weights_`` (one array per channel, shape (nodes, coded width))
    and ``labels_`` (the node each sample learned into, -1 if none).
    """

    def __init__(
        self,
        *,
        widths: Sequence[int],
        alpha: Floats = 0.1,
        beta: Floats = 1.0,
        gamma: Floats | None = None,
        rho: Floats = 0.0,
        complement: bool | Sequence[bool] = True,
    ) -> None:
        self.widths = widths
        self.alpha = alpha
        self.beta = beta
        self.gamma = gamma
        self.rho = rho
        self.complement = complement

    # -- parameters and state ------------------------------------------------------------------

    def _check(self) -> None:
        k = len(self.widths)
        self._alpha = _per_channel(self.alpha, k, "alpha")
        self._beta = _per_channel(self.beta, k, "beta")
        self._gamma = _per_channel(1.0 / k if self.gamma is None else self.gamma, k, "gamma")
        self._rho = _per_channel(self.rho, k, "rho")
        cc = self.complement
        self._cc = [bool(cc)] * k if isinstance(cc, bool) else [bool(c) for c in cc]
        if len(self._cc) != k:
            raise ValueError(f"complement needs one flag per channel ({k})")
        if np.any(self._alpha <= 0) or np.any((self._beta <= 0) | (self._beta > 1)):
            raise ValueError("alpha must be > 0 and beta in (0, 1]")

    def _reset(self) -> None:
        self._check()
        self._n = [int(w) for w in self.widths]
        self._W = [np.ones((0, self._coded(k))) for k in range(len(self._n))]
        self._norm = [np.zeros(0) for _ in self._n]
        self.labels_ = np.zeros(0, dtype=np.int64)

    def _ensure(self) -> None:
        if not hasattr(self, "_W"):
            self._reset()

    def _coded(self, k: int) -> int:
        return 2 * self._n[k] if self._cc[k] else self._n[k]

    @property
    def n_nodes(self) -> int:
        """Committed nodes."""
        self._ensure()
        return int(self._W[0].shape[0]) if self._W else 0

    @property
    def weights_(self) -> list[np.ndarray]:
        """Per channel, the (nodes, coded width) weight matrix (complement coded where coded)."""
        self._ensure()
        return self._W

    def set_state(self, weights: Sequence[np.ndarray], widths: Sequence[int]) -> FusionART:
        """Restore learned weights (from ``save``d arrays); norms are recomputed."""
        self._check()
        self._n = [int(w) for w in widths]
        self._W = [np.array(w, dtype=float).reshape(-1, self._coded(k)) for k, w in enumerate(weights)]
        self._norm = [l1(w) for w in self._W]
        self.labels_ = np.zeros(0, dtype=np.int64)
        return self

    # -- coding ---------------------------------------------------------------------------------

    def code(self, channels: Sequence[np.ndarray]) -> list[np.ndarray]:
        """Complement-code the raw (samples, n_k) channel arrays that need it."""
        self._ensure()
        if len(channels) != len(self._n):
            raise ValueError(f"expected {len(self._n)} channels, got {len(channels)}")
        out = []
        for k, raw in enumerate(channels):
            a = np.asarray(raw, dtype=float)
            a = a.reshape(1, -1) if a.ndim == 1 else a
            if a.shape[1] != self._n[k]:
                raise ValueError(f"channel {k} has width {a.shape[1]}, expected {self._n[k]}")
            if a.size and (a.min() < 0 or a.max() > 1):
                raise ValueError(f"channel {k} has values outside [0, 1]")
            out.append(np.hstack([a, 1.0 - a]) if self._cc[k] else a)
        return out

    # -- the network ----------------------------------------------------------------------------

    def activation(self, x: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Choice T (nodes,) and per-channel match m (K, nodes) of one coded sample."""
        self._ensure()
        n = self.n_nodes
        t = np.zeros(n)
        m = np.ones((len(self._n), n))
        for k, xk in enumerate(x):
            nz = np.flatnonzero(xk)
            if nz.size < xk.size:  # zero inputs add exact zeros: skip them (same sums, bit for bit)
                inter = l1(np.minimum(self._W[k][:, nz], xk[nz]))
            else:
                inter = l1(np.minimum(self._W[k], xk))
            t = t + (inter / (self._alpha[k] + self._norm[k])) * self._gamma[k]
            size = self._size(k, xk)
            if size > 0:
                m[k] = inter / size
        return t, m

    def _size(self, k: int, xk: np.ndarray) -> float:
        """|x^k|: n_k for a complement-coded channel, the sum otherwise."""
        return float(self._n[k]) if self._cc[k] else float(l1(xk))

    def search(
        self,
        x: Sequence[np.ndarray],
        *,
        rho: Floats | None = None,
        exclude: Sequence[int] | np.ndarray = (),
        mutual: bool = False,
    ) -> int:
        """The resonating node for coded sample ``x`` (-1 if none), committed nodes only.

        ``mutual`` also requires |x ^ w| / |w| >= rho on every channel (the template matched from
        its side too, as complement coding gives): an input then never erases a template's values
        beyond its own.
        """
        t, m = self.activation(x)
        vig = self._rho if rho is None else _per_channel(rho, len(self._n), "rho")
        ok = np.all(m >= vig[:, None], axis=0)
        if mutual:
            for k, xk in enumerate(x):
                inter = m[k] * self._size(k, xk)
                ok &= inter >= vig[k] * self._norm[k] - 1e-12 * np.maximum(self._norm[k], 1.0)
        if len(exclude):
            ok[np.asarray(exclude, dtype=np.int64)] = False
        if not ok.any():
            return -1
        return int(np.argmax(np.where(ok, t, -np.inf)))

    def learn_one(
        self, x: Sequence[np.ndarray], *, exclude: Sequence[int] | np.ndarray = (), mutual: bool = False
    ) -> tuple[int, bool]:
        """Search, then learn into the winner or commit a new node (w = x); returns (node, created)."""
        j = self.search(x, exclude=exclude, mutual=mutual)
        if j < 0:
            return self.commit(x), True
        for k, xk in enumerate(x):
            w = self._W[k][j]
            b = self._beta[k]
            new = b * np.minimum(xk, w) + (1 - b) * w
            self._W[k][j] = new
            self._norm[k][j] = l1(new)
        return j, False

    def commit(self, x: Sequence[np.ndarray]) -> int:
        """Commit a new node w = x without a search (the caller knows none resonates); its index."""
        self._ensure()
        self._append([np.asarray(xk, dtype=float) for xk in x])
        return self.n_nodes - 1

    def assign(self, node: int, x: Sequence[np.ndarray]) -> None:
        """Overwrite a committed node's weights with coded sample ``x`` (re-encoding a procedure)."""
        for k, xk in enumerate(x):
            self._W[k][node] = xk
            self._norm[k][node] = l1(np.asarray(xk, dtype=float))

    def norms(self, channel: int) -> np.ndarray:
        """|w_j| of every committed node on ``channel`` (kept up to date, not recomputed)."""
        self._ensure()
        return self._norm[channel]

    def _append(self, x: list[np.ndarray]) -> None:
        """Commit a node w = x; rows live in buffers grown by doubling (amortised O(1) commits)."""
        n = self.n_nodes
        for k, xk in enumerate(x):
            w = self._W[k]
            buf = w.base
            owned = (
                isinstance(buf, np.ndarray)
                and buf.ndim == 2
                and buf.shape[1] == w.shape[1]
                and buf.ctypes.data == w.ctypes.data
            )
            if not owned or buf is None or buf.shape[0] <= n:
                grown = np.empty((max(16, 2 * n), w.shape[1]))
                grown[:n] = self._W[k]
                buf = grown
            buf[n] = xk
            self._W[k] = buf[: n + 1]
            self._norm[k] = np.append(self._norm[k], l1(xk))

    def add_inputs(self, channel: int, count: int = 1) -> None:
        """Grow channel ``channel`` by ``count`` raw inputs that no stored sample had (value 0)."""
        self._ensure()
        k, n = channel, self._n[channel]
        w = self._W[k]
        zeros = np.zeros((w.shape[0], count))
        if self._cc[k]:
            self._W[k] = np.hstack([w[:, :n], zeros, w[:, n:], np.ones_like(zeros)])
            self._norm[k] = self._norm[k] + count
        else:
            self._W[k] = np.hstack([w, zeros])
        self._n[k] = n + count

    def delete_inputs(self, channel: int, index: Sequence[int] | np.ndarray) -> None:
        """Remove raw inputs ``index`` of a channel from every weight (forgetting prunes F2 nodes)."""
        self._ensure()
        k, n = channel, self._n[channel]
        idx = np.asarray(index, dtype=np.int64)
        cols = np.concatenate([idx, idx + n]) if self._cc[k] else idx
        self._W[k] = np.delete(self._W[k], cols, axis=1)
        self._norm[k] = l1(self._W[k])
        self._n[k] = n - len(idx)

    def delete_nodes(self, index: Sequence[int] | np.ndarray) -> None:
        """Remove committed nodes (later nodes move down)."""
        self._ensure()
        idx = np.asarray(index, dtype=np.int64)
        self._W = [np.delete(w, idx, axis=0) for w in self._W]
        self._norm = [np.delete(s, idx) for s in self._norm]

    # -- scikit-learn interface -----------------------------------------------------------------

    def partial_fit(self, channels: Sequence[np.ndarray]) -> FusionART:
        """Learn the samples (rows of every channel array, raw, in [0, 1]) in order."""
        self._ensure()
        coded = self.code(channels)
        labels = [self.learn_one([c[i] for c in coded])[0] for i in range(coded[0].shape[0])]
        self.labels_ = np.concatenate([self.labels_, np.asarray(labels, dtype=np.int64)])
        return self

    def fit(self, channels: Sequence[np.ndarray]) -> FusionART:
        """Forget everything, then learn the samples in order."""
        self._reset()
        return self.partial_fit(channels)

    def predict(self, channels: Sequence[np.ndarray], *, rho: Floats | None = None) -> np.ndarray:
        """The resonating committed node of each sample (-1 if none) without learning.

        ``rho`` overrides the vigilance (0 gives plain argmax T, like artlib's ``predict``).
        """
        coded = self.code(channels)
        return np.asarray(
            [self.search([c[i] for c in coded], rho=rho) for i in range(coded[0].shape[0])], dtype=np.int64
        )
