"""Tabular Q-learning by the paper's eq. (1), with a sparse table and Boltzmann selection.

Eq. (1): Q_{n+1}(i,a) = (1 - eta_n(i,a)) Q_n(i,a) + eta_n(i,a) [g(i,a,j) + gamma J_n(j)].

The paper prints J_n(j) = min_b Q_n(j,b), the expected *cost* of a cost-minimising
formulation, while its fitness (section 3.3) is a reward: +1 for a goal scored, -1 for one
conceded, 0 otherwise, and higher Q means a higher selection probability. With rewards the
consistent backup is the max, so ``backup="max"`` is the default; ``backup="min"`` is eq. (1)
exactly as printed, for the experiment that compares the two. A goal ends the play that
led to it (kickoff follows), so the update that credits a goal is terminal: J = 0.

The learning rate is per pair: eta_n(i,a) = max(eta_min, eta0 / (1 + n(i,a))^decay), with
n(i,a) the number of earlier updates of the pair. The floor keeps the table able to follow
an operator who changes style (section 3, Case 2).

The table is sparse: only visited states hold a row, so its memory grows with what was
seen, not with the 20,736 / 209,952 states of Table 2 (:meth:`QTable.memory_bytes`).
Selection is Boltzmann (softmax) over Q. ``temperature_scale="fixed"`` (the paper's
setting, the default) divides Q by ``temperature`` in Q units; ``"spread"`` (beyond the
paper) divides it by ``temperature`` times the spread max Q - min Q of the state, so the
temperature is relative: scaling every Q of a state by k > 0 leaves its probabilities
unchanged, and the best action is exp(1 / temperature) times as likely as the worst in
every state whose Q differ, however small the learner's Q are. :func:`greedy_action` is the
frozen policy's choice (argmax, ties drawn uniformly).

Files: :func:`save_qtables` / :func:`load_qtables` (npz with a versioned JSON header and
numeric arrays only, read with ``allow_pickle=False``), for both learners: the table's
visited states, Q and visits; the linear learner's weights, their visits and the states
it has updated.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import sys
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Literal

import numpy as np

from irss_mj.agents.state import (
    ROLES,
    STATE_VARIABLES,
    Role,
    StateConfig,
    decode,
    state_space_size,
)

Backup = Literal["max", "min"]
Model = Literal["table", "linear"]
TemperatureScale = Literal["fixed", "spread"]

#: Table 1 of the paper, snake_case, in the order the tables store them.
ACTIONS: dict[str, tuple[str, ...]] = {
    "attacker": ("blocking", "wait_for_pass", "intercept"),
    "defender": ("blocking", "intercept", "guard_the_goal"),
}

FORMAT = "irss-mj-qtable"
#: Version 1 held Q-tables only; 2 adds ``model`` per role and the linear learner's arrays.
#: Version 1 files (tables, the same arrays) are still read.
FORMAT_VERSION = 2
READ_VERSIONS = (1, 2)


class QTableFormatError(ValueError):
    """A Q-table file that cannot be read or does not match the team that loads it."""


@dataclasses.dataclass(frozen=True)
class LearningConfig:
    """Parameters of eq. (1) and of the selection.

    gamma: discount factor. backup: ``"max"`` (default, consistent with rewards) or
    ``"min"`` (eq. (1) as printed). eta0, eta_decay, eta_min: the per-pair learning rate
    (see the module docstring). temperature: Boltzmann temperature; with
    ``temperature_scale="fixed"`` in Q units (Q lies in [-1, 1] with the paper's fitness,
    so 0.2 makes a 0.2 lead worth e times the odds), with ``"spread"`` relative to the
    spread of Q in the state (dimensionless; the best action is exp(1 / temperature)
    times as likely as the worst). model: ``"table"`` (the paper's sparse Q-table) or
    ``"linear"`` (:class:`LinearQ`, beyond the paper).
    """

    gamma: float = 0.9
    backup: Backup = "max"
    eta0: float = 0.5
    eta_decay: float = 0.5
    eta_min: float = 0.05
    temperature: float = 0.2
    model: Model = "table"
    temperature_scale: TemperatureScale = "fixed"

    def __post_init__(self) -> None:
        if self.model not in ("table", "linear"):
            raise ValueError(f"model must be 'table' or 'linear', got {self.model!r}")
        if self.temperature_scale not in ("fixed", "spread"):
            raise ValueError("temperature_scale must be 'fixed' or 'spread', got "
                             f"{self.temperature_scale!r}")
        if self.backup not in ("max", "min"):
            raise ValueError(f"backup must be 'max' or 'min', got {self.backup!r}")
        if not 0 <= self.gamma <= 1:
            raise ValueError(f"gamma must be in [0, 1], got {self.gamma}")
        if not (0 < self.eta_min <= self.eta0 <= 1) or self.eta_decay < 0:
            raise ValueError("need 0 < eta_min <= eta0 <= 1 and eta_decay >= 0")
        if not self.temperature > 0:
            raise ValueError(f"temperature must be positive, got {self.temperature}")

    def learning_rate(self, visits: int | np.ndarray) -> float | np.ndarray:
        """eta_n(i,a) after ``visits`` earlier updates of the pair."""
        return np.maximum(self.eta_min, self.eta0 / (1.0 + np.asarray(visits)) ** self.eta_decay)

    def selection_temperature(self, q: np.ndarray) -> float:
        """The Boltzmann temperature for a state whose Q are ``q``, in Q units: the
        configured one (``"fixed"``) or that times the spread of ``q`` (``"spread"``;
        0 when every Q is equal, which selects uniformly)."""
        if self.temperature_scale == "fixed":
            return self.temperature
        q = np.asarray(q, dtype=float)
        return self.temperature * float(q.max() - q.min())

    def probabilities(self, q: np.ndarray) -> np.ndarray:
        """Selection probabilities of the actions of a state whose Q are ``q``."""
        temperature = self.selection_temperature(q)
        if temperature == 0.0:  # "spread" with all Q equal: nothing to prefer
            return np.full(len(q), 1.0 / len(q))
        return boltzmann_probabilities(q, temperature)


def boltzmann_probabilities(q: np.ndarray, temperature: float) -> np.ndarray:
    """Softmax of Q / temperature: higher Q, higher probability."""
    z = np.asarray(q, dtype=float) / temperature
    e = np.exp(z - z.max())
    return e / e.sum()


def draw(p: np.ndarray, rng: np.random.Generator) -> int:
    """An index drawn with probabilities ``p`` (one uniform number from ``rng``)."""
    return int(min(np.searchsorted(np.cumsum(p), rng.random(), side="right"), len(p) - 1))


def greedy_action(q: np.ndarray, rng: np.random.Generator) -> int:
    """The frozen policy's choice: the action of highest Q; a tie (e.g. a state never
    updated, all zeros) is drawn uniformly among the tied actions."""
    q = np.asarray(q, dtype=float)
    best = np.flatnonzero(q == q.max())
    return int(best[0]) if len(best) == 1 else int(best[rng.integers(len(best))])


class _ActionValues:
    """What a learner derives from its ``values(state)`` (Q of each action): the backup's
    J(j), Boltzmann selection and the frozen greedy choice; shared by both models."""

    config: LearningConfig

    def values(self, state: int) -> np.ndarray:
        raise NotImplementedError

    def expected(self, state: int) -> float:
        """J_n(j): max_b Q_n(j, b) (``backup="max"``) or min_b (``"min"``, as printed)."""
        q = self.values(state)
        return float(q.max() if self.config.backup == "max" else q.min())

    def probabilities(self, state: int) -> np.ndarray:
        return self.config.probabilities(self.values(state))

    def select(self, state: int, rng: np.random.Generator) -> int:
        """An action index drawn by Boltzmann selection."""
        return draw(self.probabilities(state), rng)

    def greedy(self, state: int, rng: np.random.Generator) -> int:
        """The frozen policy's action in ``state`` (:func:`greedy_action`)."""
        return greedy_action(self.values(state), rng)


class QTable(_ActionValues):
    """Sparse Q(i, a) for one role: rows only for visited states."""

    def __init__(self, role: Role, config: LearningConfig | None = None,
                 capacity: int = 256) -> None:
        if role not in ROLES:
            raise ValueError(f"unknown role {role!r}; roles: {', '.join(ROLES)}")
        self.role: Role = role
        self.config = config or LearningConfig()
        self.actions = ACTIONS[role]
        self.n_states = state_space_size(role)
        self._row: dict[int, int] = {}
        self._q = np.zeros((capacity, len(self.actions)))
        self._visits = np.zeros((capacity, len(self.actions)), dtype=np.int64)

    # ---- access ------------------------------------------------------------------------
    def __len__(self) -> int:
        """Number of states holding a row."""
        return len(self._row)

    def values(self, state: int) -> np.ndarray:
        """Q(state, .) (zeros for a state never updated); a copy."""
        r = self._row.get(state)
        return np.zeros(len(self.actions)) if r is None else self._q[r].copy()

    def visits(self, state: int) -> np.ndarray:
        r = self._row.get(state)
        return np.zeros(len(self.actions), dtype=np.int64) if r is None else self._visits[r].copy()

    def items(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(states (m,), Q (m, n_actions), visits (m, n_actions)), states sorted."""
        states = np.array(sorted(self._row), dtype=np.int64)
        rows = np.array([self._row[s] for s in states], dtype=np.int64)
        return states, self._q[rows].copy(), self._visits[rows].copy()

    def _ensure_row(self, state: int) -> int:
        r = self._row.get(state)
        if r is not None:
            return r
        if not 0 <= state < self.n_states:
            raise ValueError(f"state {state} out of range for {self.role}")
        r = len(self._row)
        if r == len(self._q):
            self._q = np.vstack([self._q, np.zeros_like(self._q)])
            self._visits = np.vstack([self._visits, np.zeros_like(self._visits)])
        self._row[state] = r
        return r

    def memory_bytes(self) -> int:
        """Bytes held: the used part of the arrays plus the state index (dict and keys)."""
        n = len(self._row)
        arrays = n * (self._q.itemsize + self._visits.itemsize) * len(self.actions)
        index = sys.getsizeof(self._row) + n * (sys.getsizeof(2**40) + sys.getsizeof(2**20))
        return int(arrays + index)

    # ---- learning ----------------------------------------------------------------------
    def update(self, state: int, action: int, reward: float,
               next_state: int | None) -> float:
        """Eq. (1) for the pair (state, action); ``next_state=None`` is terminal (J = 0).

        Returns the new Q value.
        """
        c = self.config
        future = 0.0 if next_state is None else self.expected(next_state)
        r = self._ensure_row(state)
        eta = float(c.learning_rate(self._visits[r, action]))
        q = (1.0 - eta) * self._q[r, action] + eta * (reward + c.gamma * future)
        self._q[r, action] = q
        self._visits[r, action] += 1
        return float(q)

    # ---- file form ---------------------------------------------------------------------
    def to_arrays(self) -> dict[str, np.ndarray]:
        """What a file keeps: ``states`` (m,), ``q`` (m, n_actions), ``visits``."""
        states, q, visits = self.items()
        return {"states": states, "q": q, "visits": visits}

    @classmethod
    def from_arrays(cls, role: Role, config: LearningConfig,
                    arrays: Mapping[str, np.ndarray]) -> QTable:
        """The table :meth:`to_arrays` described (ValueError if they do not fit)."""
        states, q, visits = arrays["states"], arrays["q"], arrays["visits"]
        n_actions = len(ACTIONS[role])
        if (states.dtype.kind not in "iu" or visits.dtype.kind not in "iu"
                or q.dtype.kind != "f" or states.ndim != 1 or q.shape != (len(states), n_actions)
                or visits.shape != q.shape or len(np.unique(states)) != len(states)
                or (len(states) and (states.min() < 0
                                     or states.max() >= state_space_size(role)))
                or not np.all(np.isfinite(q)) or (visits < 0).any()):
            raise ValueError("arrays are inconsistent")
        table = cls(role, config, capacity=max(len(states), 16))
        table._q[: len(states)] = q
        table._visits[: len(states)] = visits
        table._row = {int(s): i for i, s in enumerate(states)}
        return table


class LinearQ(_ActionValues):
    """Q(i, a) = sum over Table 2 variables v of w[v, level_v(i), a] (one-hot features).

    Beyond the paper (its section 4.4 asks for fewer state variables and a changed
    learning algorithm): a state never seen gets the values its levels learned elsewhere.
    Eq. (1) moves Q(i, a) by eta (g + gamma J(j) - Q(i, a)), the change spread equally
    over the active weights; eta follows the config's schedule on the visits of the
    least-visited active weight. The same interface as :class:`QTable` for the team.
    """

    def __init__(self, role: Role, config: LearningConfig | None = None) -> None:
        if role not in ROLES:
            raise ValueError(f"unknown role {role!r}; roles: {', '.join(ROLES)}")
        self.role: Role = role
        self.config = config or LearningConfig(model="linear")
        self.actions = ACTIONS[role]
        self.n_states = state_space_size(role)
        sizes = [len(levels) for _, levels in STATE_VARIABLES[role]]
        self._offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        self._w = np.zeros((int(sum(sizes)), len(self.actions)))
        self._visits = np.zeros_like(self._w, dtype=np.int64)
        self._seen: set[int] = set()

    def _features(self, state: int) -> np.ndarray:
        if not 0 <= state < self.n_states:
            raise ValueError(f"state {state} out of range for {self.role}")
        return self._offsets + np.array(decode(self.role, state), dtype=np.int64)

    def __len__(self) -> int:
        """Number of distinct states updated."""
        return len(self._seen)

    def values(self, state: int) -> np.ndarray:
        return self._w[self._features(state)].sum(axis=0)

    def update(self, state: int, action: int, reward: float,
               next_state: int | None) -> float:
        c = self.config
        future = 0.0 if next_state is None else self.expected(next_state)
        f = self._features(state)
        q = float(self._w[f, action].sum())
        eta = float(c.learning_rate(int(self._visits[f, action].min())))
        self._w[f, action] += eta * (reward + c.gamma * future - q) / len(f)
        self._visits[f, action] += 1
        self._seen.add(int(state))
        return float(self._w[f, action].sum())

    def memory_bytes(self) -> int:
        return int(self._w.nbytes + self._visits.nbytes)

    # ---- file form ---------------------------------------------------------------------
    def to_arrays(self) -> dict[str, np.ndarray]:
        """What a file keeps: ``weights`` (n_features, n_actions), their ``visits`` and the
        ``seen`` states (sorted)."""
        return {"weights": self._w.copy(), "visits": self._visits.copy(),
                "seen": np.array(sorted(self._seen), dtype=np.int64)}

    @classmethod
    def from_arrays(cls, role: Role, config: LearningConfig,
                    arrays: Mapping[str, np.ndarray]) -> LinearQ:
        """The learner :meth:`to_arrays` described (ValueError if they do not fit)."""
        learner = cls(role, config)
        weights, visits, seen = arrays["weights"], arrays["visits"], arrays["seen"]
        if weights.shape != learner._w.shape or visits.shape != learner._w.shape:
            raise ValueError(f"arrays do not fit: weights of shape {weights.shape}, not "
                             f"{learner._w.shape}")
        if (weights.dtype.kind != "f" or visits.dtype.kind not in "iu"
                or seen.dtype.kind not in "iu" or not np.all(np.isfinite(weights))
                or (visits < 0).any() or seen.ndim != 1
                or len(np.unique(seen)) != len(seen)
                or (len(seen) and (seen.min() < 0 or seen.max() >= learner.n_states))):
            raise ValueError("arrays are inconsistent")
        learner._w[:] = weights
        learner._visits[:] = visits
        learner._seen = {int(s) for s in seen}
        return learner


def make_q(role: Role, config: LearningConfig) -> QTable | LinearQ:
    """The learner ``config.model`` names for ``role``."""
    return LinearQ(role, config) if config.model == "linear" else QTable(role, config)


# ---- persistence -------------------------------------------------------------------------
def _layout(role: Role) -> list:
    return [[name, list(labels)] for name, labels in STATE_VARIABLES[role]]


def _model(learner: QTable | LinearQ) -> Model:
    if isinstance(learner, LinearQ):
        return "linear"
    if isinstance(learner, QTable):
        return "table"
    raise QTableFormatError(f"a {type(learner).__name__} is not a learner of this module")


_LEARNERS = {"table": QTable, "linear": LinearQ}
_NOUN = {"table": "table", "linear": "linear learner"}


def save_qtables(path: str | os.PathLike, tables: Mapping[str, QTable | LinearQ],
                 state_config: StateConfig) -> Path:
    """Write the learners (one per role, tables or linear) to ``path`` (npz), atomically."""
    from irss_mj.io import write_atomic

    header = {"format": FORMAT, "version": FORMAT_VERSION,
              "state_config": state_config.as_dict(), "roles": {}}
    arrays = {}
    for role, table in tables.items():
        model = _model(table)
        header["roles"][role] = {"model": model, "actions": list(table.actions),
                                 "layout": _layout(role),
                                 "learning": dataclasses.asdict(table.config)}
        arrays.update({f"{role}_{k}": v for k, v in table.to_arrays().items()})
    buffer = io.BytesIO()
    np.savez_compressed(buffer, header=np.array(json.dumps(header)), **arrays)
    return write_atomic(path, buffer.getvalue())


def load_qtables(path: str | os.PathLike, state_config: StateConfig,
                 learning: Mapping[str, LearningConfig]) -> dict[str, QTable | LinearQ]:
    """Read learners written by :func:`save_qtables` for a team with this configuration.

    Raises :class:`QTableFormatError` (one line) when the file is not a Q-table file, has
    a format version this build does not read, or was learned with other roles, actions,
    state layout, thresholds, backup or model (table or linear) than the loading team's.
    """
    name = os.fspath(path)
    try:
        with np.load(name, allow_pickle=False) as data:
            header = json.loads(str(data["header"]))
            arrays = {k: data[k] for k in data.files if k != "header"}
    except FileNotFoundError:
        raise QTableFormatError(f"{name}: no such Q-table file") from None
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError):
        raise QTableFormatError(f"{name}: not a readable Q-table file") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise QTableFormatError(f"{name}: not an {FORMAT} file")
    if header.get("version") not in READ_VERSIONS:
        raise QTableFormatError(f"{name}: format version {header.get('version')!r}, "
                                "this build reads versions "
                                f"{' and '.join(map(str, READ_VERSIONS))}")
    if header.get("state_config") != state_config.as_dict():
        raise QTableFormatError(f"{name}: learned with other state thresholds "
                                f"({header.get('state_config')})")
    roles = header.get("roles")
    if not isinstance(roles, dict):
        raise QTableFormatError(f"{name}: its header names no roles")
    tables = {}
    for role, config in learning.items():
        meta = roles.get(role)
        if not isinstance(meta, dict):
            raise QTableFormatError(f"{name}: no table for role {role!r}")
        model = meta.get("model", "table")  # version 1: tables only
        noun = _NOUN.get(model, "learner")
        if model != config.model:
            raise QTableFormatError(f"{name}: the {role} learner is a {noun} "
                                    f"(model {model!r}), the team's is model {config.model!r}")
        if meta.get("layout") != _layout(role) or meta.get("actions") != list(ACTIONS[role]):
            raise QTableFormatError(f"{name}: the {role} {noun} has another state layout "
                                    "or action set")
        learned = meta.get("learning")
        backup = learned.get("backup") if isinstance(learned, dict) else None
        if backup != config.backup:
            raise QTableFormatError(f"{name}: the {role} {noun} was learned with backup "
                                    f"{backup!r}, not {config.backup!r}")
        prefix = f"{role}_"
        own = {k[len(prefix):]: v for k, v in arrays.items() if k.startswith(prefix)}
        try:
            tables[role] = _LEARNERS[model].from_arrays(role, config, own)
        except KeyError as e:
            raise QTableFormatError(f"{name}: missing array '{prefix}{e.args[0]}'") from None
        except ValueError as e:
            raise QTableFormatError(f"{name}: the {role} {noun}'s {e}") from None
    return tables
