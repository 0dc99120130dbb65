"""EM-ART procedural memory (paper Section III, emart-spec section 3): F1 -> F2 -> F3.

F1 holds an execution as two one-hot channels (object, action), complement coded; F2 has one node
per distinct execution (rho = 1); F3 has one node per procedure, whose weight is the recency
gradient y[e_t] = (1 - tau)^(L - t) over the F2 nodes of its steps (newest = 1), so reading the
weights in ascending order gives the steps in chronological order. Vocabularies are open: a new
label adds an input to its channel (0 in every stored weight), a new F2 node adds a dimension to
F3 (0 in every stored procedure). A repeated execution inside one procedure excludes the nodes
already active in it, so it gets a duplicate F2 node instead of erasing the earlier step.

Recall modes (spec 3.3): ``seed`` (mode A, the paper's plain cue: T = |y ^ w| / (alpha + |w|),
reproducing spec section 5) and ``ordered`` (mode B: complement-coded values with (0, 0) "don't
care" for inactive nodes and per-candidate padding of the cue, which ranks true prefixes first).
"""

from __future__ import annotations

import inspect
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from procmem.core.fusion_art import FusionART
from procmem.core.voting import vote_sequences

Pair = tuple[str, str]
Mode = Literal["seed", "ordered"]
EPS = 1e-9
CACHE = 100_000
"""F2 recall searches kept before the cache is cleared."""


@dataclass(frozen=True, slots=True)
class RecallCandidate:
    """A procedure ranked against a cue: choice T, match m and the steps after the cue."""

    procedure_id: int
    name: str
    activation: float
    match: float
    remaining: list[Pair]


class ProceduralMemory:
    """The EM-ART of the paper. Parameters default to emart-spec section 4."""

    def __init__(
        self,
        *,
        tau: float = 0.1,
        alpha_f2: float = 0.1,
        beta_f2: float = 1.0,
        gamma_f2: tuple[float, float] = (0.5, 0.5),
        rho_f2: tuple[float, float] = (1.0, 1.0),
        rho_f2_recall: float = 0.0,
        alpha_f3: float = 0.1,
        beta_f3: float = 1.0,
        rho_f3: float = 1.0,
        rho_f3_recall: float = 0.0,
        mode: Mode = "seed",
        forgetting: bool = False,
        c0: float = 0.5,
        eta: float = 0.5,
        delta: float = 0.001,
        theta: float = 0.01,
    ) -> None:
        self.tau = tau
        self.alpha_f2 = alpha_f2
        self.beta_f2 = beta_f2
        self.gamma_f2 = gamma_f2
        self.rho_f2 = rho_f2
        self.rho_f2_recall = rho_f2_recall
        self.alpha_f3 = alpha_f3
        self.beta_f3 = beta_f3
        self.rho_f3 = rho_f3
        self.rho_f3_recall = rho_f3_recall
        self.mode = mode
        self.forgetting = forgetting
        self.c0 = c0
        self.eta = eta
        self.delta = delta
        self.theta = theta
        self._init_state()

    def _init_state(self) -> None:
        if self.mode not in ("seed", "ordered"):
            raise ValueError(f"mode must be 'seed' or 'ordered', got {self.mode!r}")
        self.objects_: list[str] = []
        self.actions_: list[str] = []
        self.f2_ = FusionART(
            widths=[0, 0], alpha=self.alpha_f2, beta=self.beta_f2, gamma=self.gamma_f2, rho=self.rho_f2
        )
        self.f3_ = FusionART(
            widths=[0], alpha=self.alpha_f3, beta=self.beta_f3, gamma=1.0, rho=self.rho_f3, complement=False
        )
        self.names_: list[str] = []
        self.demonstrations_: list[int] = []
        self.confidence_ = np.zeros(0)
        self._index: dict[str, dict[str, int]] = {"o": {}, "a": {}}
        self._lengths: np.ndarray | None = None
        self._transposed: np.ndarray | None = None
        self._recall_cache: dict[tuple[int, ...], int] = {}
        """F2 recall searches by (object, action, excluded nodes...), valid until F2 changes."""

    # -- sizes ----------------------------------------------------------------------------------

    @property
    def n_executions(self) -> int:
        """F2 nodes."""
        return self.f2_.n_nodes

    @property
    def n_procedures(self) -> int:
        """F3 nodes."""
        return self.f3_.n_nodes

    # -- F1 / F2 --------------------------------------------------------------------------------

    def _label(self, channel: int, label: str, grow: bool) -> int:
        vocab = self.objects_ if channel == 0 else self.actions_
        index = self._index["oa"[channel]]
        if label not in index and grow:
            index[label] = len(vocab)
            vocab.append(label)
            self.f2_.add_inputs(channel)
        return index.get(label, -1)

    def _f1(self, obj: int, act: int) -> list[np.ndarray]:
        """Complement-coded one-hots (built directly: this runs for every execution and cue)."""
        out = []
        for hot, n in ((obj, len(self.objects_)), (act, len(self.actions_))):
            x = np.zeros(2 * n)
            x[hot] = 1.0
            x[n:] = 1.0
            x[n + hot] = 0.0
            out.append(x)
        return out

    def _decode(self, node: int) -> Pair:
        """F2 -> F1 readout: argmax of each channel's value half."""
        wo, wa = (w[node] for w in self.f2_.weights_)
        return (
            self.objects_[int(np.argmax(wo[: len(self.objects_)]))],
            self.actions_[int(np.argmax(wa[: len(self.actions_)]))],
        )

    def _encode(self, nodes: Sequence[int]) -> np.ndarray:
        """The recency gradient over F2 (spec 3.2): decay the active nodes, then set the newest to 1."""
        y = np.zeros(self.n_executions)
        for t, j in enumerate(nodes):
            y[list(nodes[:t])] *= 1.0 - self.tau
            y[j] = 1.0
        return y

    def _learn_executions(self, executions: Sequence[Sequence[str]]) -> list[int]:
        active: list[int] = []
        for obj, act in executions:
            x = self._f1(self._label(0, str(obj), True), self._label(1, str(act), True))
            j, created = self.f2_.learn_one(x, exclude=active)
            if created:
                self.f3_.add_inputs(0)
                self.confidence_ = np.append(self.confidence_, self.c0)
            if self.forgetting:
                self.confidence_[j] += self.eta * (1.0 - self.confidence_[j])
                self.confidence_ *= 1.0 - self.delta
            active.append(j)
        return active

    # -- learning -------------------------------------------------------------------------------

    def learn(self, executions: Sequence[Sequence[str]], name: str | None = None) -> int:
        """Store one demonstration (a sequence of (object, action) pairs); returns its F3 node.

        An identical sequence resonates with its existing node (m = 1) and leaves it unchanged;
        that node keeps its first name.
        """
        if not executions:
            raise ValueError("cannot learn an empty demonstration")
        y = self._encode(self._learn_executions(executions))
        j, created = self.f3_.learn_one([y])
        if created:
            self.names_.append(name if name is not None else f"procedure-{j}")
            self.demonstrations_.append(1)
        else:
            self.demonstrations_[j] += 1
        self._changed()
        if self.forgetting:
            self._prune()
        return j

    def consolidate(self, sequences: Sequence[Sequence[Sequence[str]]], name: str | None = None) -> int:
        """Vote over repeated demonstrations (spec 3.6), then store the voted sequence.

        When ``name`` already names a procedure, that procedure is re-encoded with the voted
        sequence (one F3 node per name, its count = the demonstrations voted over).
        """
        voted = vote_sequences(sequences)
        if name is None or name not in self.names_:
            j = self.learn(voted, name)
            self.demonstrations_[j] = max(self.demonstrations_[j], len(sequences))
            return j
        j = self.names_.index(name)
        y = self._encode(self._learn_executions(voted))
        self.f3_.assign(j, [y])
        self.demonstrations_[j] = len(sequences)
        self._changed()
        if self.forgetting:
            self._prune()
        return j

    def _prune(self) -> None:
        """Forgetting (spec 3.7): drop F2 nodes whose confidence fell below theta, and their F3 inputs."""
        weak = np.flatnonzero(self.confidence_ < self.theta)
        if weak.size:
            self.f2_.delete_nodes(weak)
            self.f3_.delete_inputs(0, weak)
            self.confidence_ = np.delete(self.confidence_, weak)
            self._changed()

    def _changed(self) -> None:
        self._lengths = self._transposed = None
        self._recall_cache.clear()

    # -- recall ---------------------------------------------------------------------------------

    def cue_nodes(self, cue: Iterable[Sequence[str]]) -> list[int]:
        """The F2 nodes of a cue in recall mode: nearest known execution (rho_f2_recall), no learning.

        An execution with a label never learned matches nothing and is skipped.
        """
        nodes: list[int] = []
        for obj, act in cue:
            o, a = self._label(0, str(obj), False), self._label(1, str(act), False)
            if o < 0 or a < 0:
                continue
            key = (o, a, *nodes)
            j = self._recall_cache.get(key, -2)
            if j == -2:
                if len(self._recall_cache) > CACHE:
                    self._recall_cache.clear()
                j = self._recall_cache[key] = self.f2_.search(
                    self._f1(o, a), rho=self.rho_f2_recall, exclude=nodes
                )
            if j >= 0:
                nodes.append(j)
        return nodes

    def scores(self, nodes: Sequence[int], mode: Mode | None = None) -> tuple[np.ndarray, np.ndarray]:
        """T and m of every F3 node for the cue whose F2 nodes are ``nodes`` (vectorised over F3)."""
        mode = mode or self.mode
        n3 = self.n_procedures
        if not nodes or n3 == 0:
            return np.zeros(n3), np.ones(n3)
        idx = np.asarray(nodes, dtype=np.int64)
        yc = self._encode(nodes)[idx][:, None]
        w = self._by_execution()[idx]  # (cue steps, procedures), contiguous rows
        if mode == "seed":
            inter = np.minimum(w, yc).sum(axis=0)
            return inter / (self.alpha_f3 + self.f3_.norms(0)), inter / yc.sum()
        lengths = self.lengths()
        yhat = yc * (1.0 - self.tau) ** np.maximum(lengths - len(nodes), 0)
        term = np.minimum(yhat, w) + np.minimum(1.0 - yhat, 1.0 - w)
        inter = (term * (w > EPS)).sum(axis=0)
        return inter / (self.alpha_f3 + lengths), inter / len(nodes)

    def _by_execution(self) -> np.ndarray:
        """F3 weights transposed (F2 node -> every procedure), cached until the next learning."""
        if self._transposed is None:
            self._transposed = np.ascontiguousarray(self.f3_.weights_[0].T)
        return self._transposed

    def lengths(self) -> np.ndarray:
        """Steps stored in each procedure (nonzero F3 weights), cached until the next learning."""
        if self._lengths is None:
            self._lengths = (self.f3_.weights_[0] > EPS).sum(axis=1).astype(float)
        return self._lengths

    def recognize(
        self, cue: Iterable[Sequence[str]], *, mode: Mode | None = None, top: int | None = None
    ) -> list[RecallCandidate]:
        """Procedures with T > 0 and m >= rho_f3_recall, best T first (ties: lowest index)."""
        nodes = self.cue_nodes(cue)
        t, m = self.scores(nodes, mode)
        ok = np.flatnonzero((t > 0) & (m >= self.rho_f3_recall))
        if top is not None and 0 < top < ok.size:  # keep every node tied with the top-th best
            kth = np.partition(t[ok], ok.size - top)[ok.size - top]
            ok = ok[t[ok] >= kth]
        order = ok[np.argsort(-t[ok], kind="stable")][:top]
        return [
            RecallCandidate(
                procedure_id=int(j),
                name=self.names_[j],
                activation=float(t[j]),
                match=float(min(m[j], 1.0)),
                remaining=self.remaining(int(j), nodes),
            )
            for j in order
        ]

    def _readout(self, procedure_id: int) -> list[int]:
        """F3 -> F2 readout (spec 3.4): ascending activation = chronological."""
        if not 0 <= procedure_id < self.n_procedures:
            raise KeyError(f"no procedure {procedure_id}")
        w = self.f3_.weights_[0][procedure_id]
        order = np.argsort(w, kind="stable")
        return order[w[order] > EPS].tolist()

    def recall(self, procedure_id: int) -> list[Pair]:
        """The full sequence of a procedure, read out of its F3 weights, in order."""
        return [self._decode(i) for i in self._readout(procedure_id)]

    def remaining(self, procedure_id: int, nodes: Sequence[int]) -> list[Pair]:
        """Steps after the last cue node in the procedure (all of them if it is not there)."""
        seq = self._readout(procedure_id)
        last = nodes[-1] if nodes else -1
        after = seq[seq.index(last) + 1 :] if last in seq else seq
        return [self._decode(i) for i in after]

    # -- parameters and state -------------------------------------------------------------------

    def get_params(self) -> dict[str, Any]:
        """The constructor's parameters (scikit-learn convention)."""
        names = list(inspect.signature(type(self).__init__).parameters)[1:]
        return {k: getattr(self, k) for k in names}

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The learned state as plain arrays (``procmem.persistence.memory_file`` stores them)."""
        w_obj, w_act = self.f2_.weights_
        return {
            "objects": np.array(self.objects_, dtype=str),
            "actions": np.array(self.actions_, dtype=str),
            "f2_object": w_obj,
            "f2_action": w_act,
            "f3": self.f3_.weights_[0],
            "names": np.array(self.names_, dtype=str),
            "demonstrations": np.array(self.demonstrations_, dtype=np.int64),
            "confidence": self.confidence_,
        }

    @classmethod
    def from_arrays(cls, z: dict[str, np.ndarray], params: dict[str, Any]) -> ProceduralMemory:
        """A memory with ``params`` (``get_params``) and the state of ``to_arrays``."""
        for k in ("gamma_f2", "rho_f2"):
            params[k] = tuple(params[k])
        mem = cls(**params)
        mem.objects_ = [str(s) for s in z["objects"]]
        mem.actions_ = [str(s) for s in z["actions"]]
        mem._index = {
            "o": {s: i for i, s in enumerate(mem.objects_)},
            "a": {s: i for i, s in enumerate(mem.actions_)},
        }
        mem.f2_.set_state([z["f2_object"], z["f2_action"]], [len(mem.objects_), len(mem.actions_)])
        mem.f3_.set_state([z["f3"]], [z["f2_object"].shape[0]])
        mem.names_ = [str(s) for s in z["names"]]
        mem.demonstrations_ = [int(d) for d in z["demonstrations"]]
        mem.confidence_ = np.array(z["confidence"], dtype=float)
        return mem
