"""EM-ART procedural memory (the paper's Section III; docs/memory.md, "The algorithm"): F1 -> F2 -> F3.

F1 holds an execution as two one-hot channels (object, action), complement coded; F2 has one node
per distinct execution (rho = 1); F3 has one node per procedure, whose weight is the recency
gradient y[e_t] = (1 - tau)^(L - t) over the F2 nodes of its steps (newest = 1), so reading the
weights in ascending order gives the steps in chronological order. Vocabularies are open: a new
label adds an input to its channel (0 in every stored weight), a new F2 node adds a dimension to
F3 (0 in every stored procedure). A repeated execution inside one procedure excludes the nodes
already active in it, so it gets a duplicate F2 node instead of erasing the earlier step.

Recall modes (docs/memory.md): ``seed`` (mode A, the paper's plain cue: T = |y ^ w| / (alpha + |w|),
reproducing the worked example of docs/memory.md), ``ordered`` (mode B: complement-coded values with (0, 0) "don't
care" for inactive nodes and per-candidate padding of the cue, which ranks true prefixes first)
and ``prefix`` (mode B in the cue's frame: each procedure's first steps are rescaled so that its
step n weighs 1 like the cue's newest, so a step found one position off costs the same in a long
procedure as in a short one; the choice counts the stored steps up to ``horizon`` past the cue,
so a procedure that continues is not punished for its length).

Real demonstrations of one task vary, so one nearest procedure is a poor answer: with ``vote``
the readout pools the F3 nodes by name, each voting with its demonstrations times
(T / T_max) ** (vote * cue steps). Learning then keeps every demonstration's evidence: an episode resonates only
with procedures of its own name (as ARTMAP's label check) whose template it matches from both
sides (as complement coding would), so a short demonstration never erases the first steps of a
longer one it ends like, and every node counts its own name's demonstrations.
"""

from __future__ import annotations

import inspect
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from procmem.core.fusion_art import FusionART
from procmem.core.voting import vote_sequences

Pair = tuple[str, str]
Mode = Literal["seed", "ordered", "prefix"]
MODES: tuple[Mode, ...] = ("seed", "ordered", "prefix")
RECALL_PARAMS = frozenset(
    {"mode", "horizon", "vote", "threshold", "whole_threshold", "rho_f2_recall", "rho_f3_recall", "readout"}
)
"""Parameters that only shape recall: ``set_params`` may change them after learning."""
READOUT_PARAMS = ("mode", "alpha_f3", "horizon", "vote", "rho_f2_recall", "rho_f3_recall", "threshold")
"""What one entry of ``readout`` may set for cues of its length (``alpha_f3`` there is the recall
choice only: at rho_f3 = 1 learning does not depend on it)."""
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


def _check_recall(p: Mapping[str, Any]) -> None:
    if p["mode"] not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, got {p['mode']!r}")
    h = p["horizon"]
    if isinstance(h, bool) or not isinstance(h, int) or h < 0:
        raise ValueError(f"horizon must be an integer >= 0, got {h!r}")
    if p["vote"] is not None and not p["vote"] >= 0:
        raise ValueError(f"vote must be None or >= 0, got {p['vote']!r}")
    for k in ("threshold", "whole_threshold"):
        if k in p and not 0.0 <= p[k] <= 1.0:
            raise ValueError(f"{k} must be in [0, 1], got {p[k]!r}")
    if not p["alpha_f3"] > 0:
        raise ValueError(f"alpha_f3 must be > 0, got {p['alpha_f3']!r}")


def _put(cache: np.ndarray | None, j: int, value: float) -> np.ndarray | None:
    """A per-procedure cache with entry ``j`` set (appended for a new procedure); None stays None."""
    if cache is None:
        return None
    if j == cache.size:
        return np.append(cache, value)
    cache[j] = value
    return cache


class ProceduralMemory:
    """The EM-ART of the paper. Parameters default to docs/memory.md's (the paper gives none).

    ``mode``, ``horizon`` and ``vote`` shape recall (module docstring); ``threshold`` is the
    familiarity below which a cue counts as a task never demonstrated (``known``),
    ``whole_threshold`` the same for a whole demonstration (``complete``); ``episodes`` makes
    ``consolidate`` keep every demonstration as its own procedure.
    """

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
        horizon: int = 0,
        vote: float | None = None,
        threshold: float = 0.0,
        whole_threshold: float = 0.0,
        episodes: bool = False,
        readout: Sequence[Mapping[str, Any]] | None = None,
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
        self.horizon = horizon
        self.vote = vote
        self.threshold = threshold
        self.whole_threshold = whole_threshold
        self.episodes = episodes
        self.readout = None if readout is None else [dict(r) for r in readout]
        self.forgetting = forgetting
        self.c0 = c0
        self.eta = eta
        self.delta = delta
        self.theta = theta
        self._init_state()

    def _validate(self) -> None:
        _check_recall(self._own())
        if self.readout is None:
            return
        if not isinstance(self.readout, list) or not all(isinstance(r, dict) for r in self.readout):
            raise ValueError("readout must be a list of dicts of recall parameters, one per cue length")
        for n, entry in enumerate(self.readout, 1):
            unknown = set(entry) - set(READOUT_PARAMS)
            if unknown:
                raise ValueError(f"readout for {n}-execution cues: unknown parameters {sorted(unknown)}")
            _check_recall({**self._own(), **entry})

    def _own(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in (*READOUT_PARAMS, "whole_threshold")}

    def recall_params(self, steps: int) -> dict[str, Any]:
        """The recall parameters for a cue of ``steps`` executions: ``readout[steps - 1]`` over the
        memory's own (cues longer than ``readout`` and memories without one use the memory's own)."""
        own = {k: getattr(self, k) for k in READOUT_PARAMS}
        if self.readout and 1 <= steps <= len(self.readout):
            own.update(self.readout[steps - 1])
        return own

    def _init_state(self) -> None:
        self._validate()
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
        self._demos: np.ndarray | None = None
        self._name_index: dict[str, int] = {}
        self._name_ids = np.zeros(16, dtype=np.int64)
        """Each F3 node's name as an index into ``_name_index``: a buffer grown by doubling."""
        self._pairs: dict[tuple[int, int], list[int]] | None = None
        """F2 nodes by (object, action): with rho_f2 = 1 every node keeps its exact code."""
        self._decoded: list[Pair] = []
        """Each F2 node's (object, action), filled by ``_decode``."""
        self._recall_cache: dict[tuple[float, ...], int] = {}
        """F2 recall searches by (vigilance, object, action, excluded nodes...), valid until F2 changes."""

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
        """F2 -> F1 readout: argmax of each channel's value half (memoised when vigilance 1 keeps
        every node its exact code: readouts of candidates' remaining steps run on every cue)."""
        if min(self.rho_f2) < 1.0:
            return self._argmax(node)
        while len(self._decoded) <= node:
            self._decoded.append(self._argmax(len(self._decoded)))
        return self._decoded[node]

    def _argmax(self, node: int) -> Pair:
        wo, wa = (w[node] for w in self.f2_.weights_)
        return (
            self.objects_[int(np.argmax(wo[: len(self.objects_)]))],
            self.actions_[int(np.argmax(wa[: len(self.actions_)]))],
        )

    def _gradient(self, n: int) -> np.ndarray:
        """(1 - tau)^(n - t) for steps t = 1..n, multiplied out one step at a time as the encoding does."""
        steps = np.full(n, 1.0 - self.tau)
        steps[:1] = 1.0
        return np.cumprod(steps)[::-1]

    def _encode(self, nodes: Sequence[int]) -> np.ndarray:
        """The recency gradient over F2 for distinct nodes (repeats got their own)."""
        y = np.zeros(self.n_executions)
        y[list(nodes)] = self._gradient(len(nodes))
        return y

    def _exact(self) -> dict[tuple[int, int], list[int]] | None:
        """The F2 nodes of each (object, action) when vigilance 1 keeps every node its exact code.

        Then resonance is equality and the search a lookup (the same node the search would pick:
        the lowest index among equal codes); None for rho_f2 < 1.
        """
        if min(self.rho_f2) < 1.0:
            return None
        if self._pairs is None:
            self._pairs = {}
            if self.n_executions:
                wo, wa = self.f2_.weights_
                obj = np.argmax(wo[:, : len(self.objects_)], axis=1).tolist()
                act = np.argmax(wa[:, : len(self.actions_)], axis=1).tolist()
                for j, pair in enumerate(zip(obj, act, strict=True)):
                    self._pairs.setdefault(pair, []).append(j)
        return self._pairs

    def _f2_learn(self, obj: int, act: int, active: list[int]) -> tuple[int, bool]:
        pairs = self._exact()
        if pairs is None:
            return self.f2_.learn_one(self._f1(obj, act), exclude=active)
        j = next((i for i in pairs.get((obj, act), ()) if i not in active), -1)
        if j >= 0:
            return j, False
        j = self.f2_.commit(self._f1(obj, act))
        pairs.setdefault((obj, act), []).append(j)
        return j, True

    def _learn_executions(self, executions: Sequence[Sequence[str]]) -> list[int]:
        active: list[int] = []
        for obj, act in executions:
            j, created = self._f2_learn(
                self._label(0, str(obj), True), self._label(1, str(act), True), active
            )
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
        that node keeps its first name (with ``vote``: only a same-name node matching both ways).
        """
        if not executions:
            raise ValueError("cannot learn an empty demonstration")
        y = self._encode(self._learn_executions(executions))
        others: Sequence[int] | np.ndarray = ()
        if self.vote is not None and name is not None:
            others = np.flatnonzero(self._name_ids[: self.n_procedures] != self._name_index.get(name, -1))
        j, created = self.f3_.learn_one([y], exclude=others, mutual=self.vote is not None)
        if created:
            self._name(name if name is not None else f"procedure-{j}")
            self.demonstrations_.append(1)
        else:
            self.demonstrations_[j] += 1
        self._learned(j)
        if self.forgetting:
            self._prune()
        return j

    def consolidate(self, sequences: Sequence[Sequence[Sequence[str]]], name: str | None = None) -> int:
        """Vote over repeated demonstrations (``vote_sequences``), then store the voted sequence.

        When ``name`` already names a procedure, that procedure is re-encoded with the voted
        sequence (one F3 node per name, its count = the demonstrations voted over). With
        ``episodes`` every demonstration stays an episode of its own: the newest is learned (what
        ``tune`` measures; real demonstrations of a task vary, and the pooled readout uses them all).
        """
        if self.episodes:
            return self.learn(sequences[-1], name)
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
        """Forgetting (off by default; docs/memory.md): drop F2 nodes whose confidence fell below theta, and their F3 inputs."""
        weak = np.flatnonzero(self.confidence_ < self.theta)
        if weak.size:
            self.f2_.delete_nodes(weak)
            self.f3_.delete_inputs(0, weak)
            self.confidence_ = np.delete(self.confidence_, weak)
            self._pairs = None
            self._decoded = []
            self._changed()

    def _changed(self) -> None:
        self._lengths = self._transposed = self._demos = None
        self._recall_cache.clear()

    def _learned(self, j: int) -> None:
        """Keep the recall caches up to date after F3 node ``j`` learned (new or changed): one
        column of the F2-major copy, one length, one count (a rebuild copies every weight)."""
        self._recall_cache.clear()
        w = self.f3_.weights_[0]
        n3, n2 = w.shape
        buf = self._transposed
        if buf is not None and (buf.shape[0] < n2 or buf.shape[1] < n3):
            rows, cols = buf.shape
            grown = np.zeros((max(rows, n2 + n2 // 4), max(cols, n3 + n3 // 2)))
            grown[:rows, :cols] = buf
            buf = self._transposed = grown
        if buf is not None:
            buf[:n2, j] = w[j]  # new F2 rows are zero in every stored procedure, as in the buffer
        self._lengths = _put(self._lengths, j, float((w[j] > EPS).sum()))
        self._demos = _put(self._demos, j, float(self.demonstrations_[j]))

    # -- recall ---------------------------------------------------------------------------------

    def cue_nodes(self, cue: Iterable[Sequence[str]], rho: float | None = None) -> list[int]:
        """The F2 nodes of a cue in recall mode: nearest known execution (vigilance ``rho``, default
        rho_f2_recall), no learning. An execution with a label never learned matches nothing and is skipped.
        """
        rho = self.rho_f2_recall if rho is None else rho
        nodes: list[int] = []
        for obj, act in cue:
            o, a = self._label(0, str(obj), False), self._label(1, str(act), False)
            if o < 0 or a < 0:
                continue
            exact = self._exact()
            if exact is not None:  # the exact code beats every other node's T; the lowest first
                j = next((i for i in exact.get((o, a), ()) if i not in nodes), -1)
                if j >= 0:
                    nodes.append(j)
                    continue
            key = (rho, o, a, *nodes)
            j = self._recall_cache.get(key, -2)
            if j == -2:
                if len(self._recall_cache) > CACHE:
                    self._recall_cache.clear()
                j = self._recall_cache[key] = self.f2_.search(self._f1(o, a), rho=rho, exclude=nodes)
            if j >= 0:
                nodes.append(j)
        return nodes

    def scores(
        self,
        nodes: Sequence[int],
        mode: Mode | None = None,
        *,
        alpha: float | None = None,
        horizon: int | None = None,
        whole: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """T and m of every F3 node for the cue whose F2 nodes are ``nodes`` (vectorised over F3).

        ``mode``, ``alpha`` (the choice alpha_f3) and ``horizon`` default to the memory's own.
        ``whole``: the cue is a whole demonstration, so m is the match from both sides,
        |y ^ w| / max(|y|, |w|) in the mode's code (as ``learn`` checks with ``vote``): a procedure
        that goes on past the cue no longer matches it fully.
        """
        mode = mode or self.mode
        alpha = self.alpha_f3 if alpha is None else alpha
        horizon = self.horizon if horizon is None else horizon
        n3 = self.n_procedures
        if not nodes or n3 == 0:
            return np.zeros(n3), np.ones(n3)
        idx = np.asarray(nodes, dtype=np.int64)
        yc = self._gradient(len(nodes))[:, None]
        w = self._by_execution()[idx]  # (cue steps, procedures), contiguous rows
        if mode == "seed":
            inter = np.minimum(w, yc).sum(axis=0)
            norms = self.f3_.norms(0)
            return inter / (alpha + norms), inter / (np.maximum(yc.sum(), norms) if whole else yc.sum())
        lengths = self.lengths()
        if mode == "prefix":
            n = len(nodes)
            # only stored steps count: a cue step's procedures are few of many (same sums, in row order)
            row, col = np.nonzero(w > EPS)
            # position recovery: a weight w is k = round(ln w / ln(1 - tau)) steps before the last
            back = np.rint(np.log(w[row, col]) / np.log(1.0 - self.tau)).astype(np.int64)
            ahead = n - lengths[col].astype(np.int64) + back  # steps before the cue's newest; < 0: after it
            seen = ahead >= 0
            row, col, ahead = row[seen], col[seen], np.minimum(ahead[seen], n - 1)
            aligned = self._gradient(n)[::-1][ahead]  # exactly the cue's values
            inter = np.bincount(col, weights=1.0 - np.abs(yc[row, 0] - aligned), minlength=n3)
            steps = np.minimum(lengths, n + horizon)
            return inter / (alpha + steps), inter / (np.maximum(lengths, n) if whole else n)
        row, col = np.nonzero(w > EPS)  # only stored steps count, as in prefix
        yhat = yc[row, 0] * (1.0 - self.tau) ** np.maximum(lengths[col] - len(nodes), 0)
        stored = w[row, col]
        term = np.minimum(yhat, stored) + np.minimum(1.0 - yhat, 1.0 - stored)
        inter = np.bincount(col, weights=term, minlength=n3)
        return inter / (alpha + lengths), inter / (np.maximum(lengths, len(nodes)) if whole else len(nodes))

    def _by_execution(self) -> np.ndarray:
        """F3 weights transposed (F2 node -> every procedure): a buffer kept up to date by
        ``learn`` (grown by a quarter in F2, a half in F3), rebuilt after any other change."""
        w = self.f3_.weights_[0]
        if self._transposed is None:
            self._transposed = np.ascontiguousarray(w.T)
        return self._transposed[: w.shape[1], : w.shape[0]]

    def lengths(self) -> np.ndarray:
        """Steps stored in each procedure (nonzero F3 weights), cached (``_learned``)."""
        if self._lengths is None:
            self._lengths = (self.f3_.weights_[0] > EPS).sum(axis=1).astype(float)
        return self._lengths

    def rank(
        self,
        t: np.ndarray,
        m: np.ndarray,
        steps: int,
        top: int | None = None,
        *,
        vote: float | None | Literal["own"] = "own",
        rho: float | None = None,
    ) -> np.ndarray:
        """F3 nodes with T > 0 and m >= rho (default rho_f3_recall), best first (ties: lowest index).

        ``t``, ``m``: ``scores`` of a cue of ``steps`` executions. Best = highest T; with ``vote``
        (default the memory's own), the nodes of the best-supported name first (then T): each node
        votes for its name with its demonstrations times (T / T_max) ** (vote * steps), so every
        execution seen sharpens the vote as it adds evidence (one nearly matching step is a near tie,
        five are not).
        """
        vote = self.vote if vote == "own" else vote
        ok = np.flatnonzero((t > 0) & (m >= (self.rho_f3_recall if rho is None else rho)))
        key = t[ok]
        if vote is not None and ok.size:
            ids = self._name_ids[: self.n_procedures]
            if self._demos is None:
                self._demos = np.asarray(self.demonstrations_, dtype=float)
            demos = self._demos
            weight = demos[ok] * (key / key.max()) ** (vote * max(steps, 1))
            key = np.bincount(ids[ok], weights=weight)[ids[ok]]
        if top is not None and 0 < top < ok.size:  # keep every node tied with the top-th best
            kth = np.partition(key, ok.size - top)[ok.size - top]
            ok, key = ok[key >= kth], key[key >= kth]
        return ok[np.lexsort((-t[ok], -key))][:top]

    def _name(self, name: str) -> None:
        """Name the newest F3 node."""
        j = len(self.names_)
        self.names_.append(name)
        if j == self._name_ids.size:
            self._name_ids = np.concatenate([self._name_ids, np.zeros_like(self._name_ids)])
        self._name_ids[j] = self._name_index.setdefault(name, len(self._name_index))

    def _recall(
        self, cue: Iterable[Sequence[str]], mode: Mode | None, top: int | None
    ) -> tuple[list[int], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Nodes, T, m and the ranked F3 nodes of a cue, with the recall parameters of its length."""
        pairs = [(str(o), str(a)) for o, a in cue]
        p = self.recall_params(len(pairs))
        if mode is not None:
            p["mode"] = mode
        nodes = self.cue_nodes(pairs, p["rho_f2_recall"])
        t, m = self.scores(nodes, p["mode"], alpha=p["alpha_f3"], horizon=p["horizon"])
        order = self.rank(t, m, len(nodes), top, vote=p["vote"], rho=p["rho_f3_recall"])
        return nodes, t, m, order, p

    def recognize(
        self, cue: Iterable[Sequence[str]], *, mode: Mode | None = None, top: int | None = None
    ) -> list[RecallCandidate]:
        """Procedures with T > 0 and m >= rho_f3_recall, best first (``rank``), with the recall
        parameters of the cue's length (``recall_params``; ``mode`` overrides its mode)."""
        nodes, t, m, order, _ = self._recall(cue, mode, top)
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

    def predict(self, cues: Iterable[Iterable[Sequence[str]]]) -> list[str | None]:
        """The task recognised from each cue, the best candidate's name (None: no candidate)."""
        names: list[str | None] = []
        for cue in cues:
            best = self._recall(cue, None, 1)[3]
            names.append(self.names_[best[0]] if best.size else None)
        return names

    def familiarity(
        self, cue: Iterable[Sequence[str]], *, mode: Mode | None = None, complete: bool = False
    ) -> float:
        """How well the memory knows a cue: the best candidate's match m times the share of the
        cue's executions that resonate with a stored one (0 when there is no candidate).

        ``complete``: the cue is a whole demonstration (its end was seen), so familiar means that a
        stored procedure resonates with it from both sides (``scores(whole=True)``; the best such
        match): a new task that starts like a known one but stops differs from it.
        """
        pairs = [(str(o), str(a)) for o, a in cue]
        nodes, t, m, best, p = self._recall(pairs, mode, 1)
        if not best.size:
            return 0.0
        match = float(m[best[0]])
        if complete:
            _, both = self.scores(nodes, p["mode"], alpha=p["alpha_f3"], horizon=p["horizon"], whole=True)
            match = float(both[t > 0].max())
        return min(match, 1.0) * sum(map(self._stored, pairs)) / len(pairs)

    def threshold_for(self, steps: int, complete: bool = False) -> float:
        """The familiarity below which a cue of ``steps`` executions is not ``known``:
        ``whole_threshold`` for a whole demonstration, else the threshold of its length."""
        return self.whole_threshold if complete else float(self.recall_params(steps)["threshold"])

    def known(
        self, cue: Iterable[Sequence[str]], *, mode: Mode | None = None, complete: bool = False
    ) -> bool:
        """False for a cue that looks like no demonstrated task (familiarity below
        ``threshold_for`` its length, or a whole demonstration's)."""
        pairs = [(str(o), str(a)) for o, a in cue]
        f = self.familiarity(pairs, mode=mode, complete=complete)
        return f > 0.0 and f >= self.threshold_for(len(pairs), complete)

    def _stored(self, pair: Pair) -> bool:
        """Whether an execution resonates with an F2 node at the learning vigilance."""
        o, a = self._label(0, pair[0], False), self._label(1, pair[1], False)
        if o < 0 or a < 0:
            return False
        exact = self._exact()
        if exact is not None:
            return (o, a) in exact
        return self.f2_.search(self._f1(o, a)) >= 0

    def _readout(self, procedure_id: int) -> list[int]:
        """F3 -> F2 readout: ascending activation = chronological."""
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

    def set_params(self, **params: Any) -> ProceduralMemory:
        """Change parameters (scikit-learn convention); returns the memory.

        A memory that has learned keeps what it learned, so then only the recall parameters may
        change (``vote`` between values, not to or from None: that changes how names are learned).
        """
        current = self.get_params()
        unknown = set(params) - set(current)
        if unknown:
            raise ValueError(f"unknown parameters {sorted(unknown)}")
        if not self.n_procedures:
            self.__init__(**{**current, **params})  # type: ignore[misc]
            return self
        for k, v in params.items():
            if k not in RECALL_PARAMS or (k == "vote" and (v is None) != (self.vote is None)):
                raise ValueError(f"{k} changes what the memory learns: make a new ProceduralMemory")
        for k, v in params.items():
            setattr(self, k, v)
        try:
            self._validate()
        except ValueError:
            for k in params:
                setattr(self, k, current[k])
            raise
        return self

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
        for name in z["names"]:
            mem._name(str(name))
        mem.demonstrations_ = [int(d) for d in z["demonstrations"]]
        mem.confidence_ = np.array(z["confidence"], dtype=float)
        return mem
