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
Files: :func:`save_qtables` / :func:`load_qtables` (npz with a versioned JSON header).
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

#: Table 1 of the paper, snake_case, in the order the tables store them.
ACTIONS: dict[str, tuple[str, ...]] = {
    "attacker": ("blocking", "wait_for_pass", "intercept"),
    "defender": ("blocking", "intercept", "guard_the_goal"),
}

FORMAT = "irss-mj-qtable"
FORMAT_VERSION = 1


class QTableFormatError(ValueError):
    """A Q-table file that cannot be read or does not match the team that loads it."""


@dataclasses.dataclass(frozen=True)
class LearningConfig:
    """Parameters of eq. (1) and of the selection.

    gamma: discount factor. backup: ``"max"`` (default, consistent with rewards) or
    ``"min"`` (eq. (1) as printed). eta0, eta_decay, eta_min: the per-pair learning rate
    (see the module docstring). temperature: Boltzmann temperature (Q units; Q lies in
    [-1, 1] with the paper's fitness, so 0.2 makes a 0.2 lead worth e times the odds).
    """

    gamma: float = 0.9
    backup: Backup = "max"
    eta0: float = 0.5
    eta_decay: float = 0.5
    eta_min: float = 0.05
    temperature: float = 0.2
    model: Model = "table"

    def __post_init__(self) -> None:
        if self.model not in ("table", "linear"):
            raise ValueError(f"model must be 'table' or 'linear', got {self.model!r}")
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


def boltzmann_probabilities(q: np.ndarray, temperature: float) -> np.ndarray:
    """Softmax of Q / temperature: higher Q, higher probability."""
    z = np.asarray(q, dtype=float) / temperature
    e = np.exp(z - z.max())
    return e / e.sum()


class QTable:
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
    def expected(self, state: int) -> float:
        """J_n(j): max_b Q_n(j, b) (``backup="max"``) or min_b (``"min"``, as printed)."""
        q = self.values(state)
        return float(q.max() if self.config.backup == "max" else q.min())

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

    def probabilities(self, state: int) -> np.ndarray:
        return boltzmann_probabilities(self.values(state), self.config.temperature)

    def select(self, state: int, rng: np.random.Generator) -> int:
        """An action index drawn by Boltzmann selection."""
        p = self.probabilities(state)
        return int(min(np.searchsorted(np.cumsum(p), rng.random(), side="right"), len(p) - 1))


class LinearQ:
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

    def expected(self, state: int) -> float:
        q = self.values(state)
        return float(q.max() if self.config.backup == "max" else q.min())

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

    def probabilities(self, state: int) -> np.ndarray:
        return boltzmann_probabilities(self.values(state), self.config.temperature)

    def select(self, state: int, rng: np.random.Generator) -> int:
        p = self.probabilities(state)
        return int(min(np.searchsorted(np.cumsum(p), rng.random(), side="right"), len(p) - 1))

    def memory_bytes(self) -> int:
        return int(self._w.nbytes + self._visits.nbytes)


def make_q(role: Role, config: LearningConfig) -> QTable | LinearQ:
    """The learner ``config.model`` names for ``role``."""
    return LinearQ(role, config) if config.model == "linear" else QTable(role, config)


# ---- persistence -------------------------------------------------------------------------
def _layout(role: Role) -> list:
    return [[name, list(labels)] for name, labels in STATE_VARIABLES[role]]


def save_qtables(path: str | os.PathLike, tables: Mapping[str, QTable],
                 state_config: StateConfig) -> Path:
    """Write the tables (one per role) to ``path`` (npz), atomically."""
    from irss_mj.io import write_atomic

    for role, table in tables.items():
        if not isinstance(table, QTable):
            raise QTableFormatError(f"the {role} learner is a {type(table).__name__}; only "
                                    "Q-tables are saved to files")
    header = {"format": FORMAT, "version": FORMAT_VERSION,
              "state_config": state_config.as_dict(), "roles": {}}
    arrays = {}
    for role, table in tables.items():
        states, q, visits = table.items()
        header["roles"][role] = {"actions": list(table.actions), "layout": _layout(role),
                                 "learning": dataclasses.asdict(table.config)}
        arrays[f"{role}_states"], arrays[f"{role}_q"], arrays[f"{role}_visits"] = (
            states, q, visits)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, header=np.array(json.dumps(header)), **arrays)
    return write_atomic(path, buffer.getvalue())


def load_qtables(path: str | os.PathLike, state_config: StateConfig,
                 learning: Mapping[str, LearningConfig]) -> dict[str, QTable]:
    """Read tables written by :func:`save_qtables` for a team with this configuration.

    Raises :class:`QTableFormatError` (one line) when the file is not a Q-table file, has
    another format version, or was learned with other roles, actions, state layout,
    thresholds or backup than the loading team's.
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
    if header.get("version") != FORMAT_VERSION:
        raise QTableFormatError(f"{name}: format version {header.get('version')!r}, "
                                f"this build reads version {FORMAT_VERSION}")
    if header.get("state_config") != state_config.as_dict():
        raise QTableFormatError(f"{name}: learned with other state thresholds "
                                f"({header.get('state_config')})")
    tables = {}
    for role, config in learning.items():
        meta = header.get("roles", {}).get(role)
        if meta is None:
            raise QTableFormatError(f"{name}: no table for role {role!r}")
        if meta.get("layout") != _layout(role) or meta.get("actions") != list(ACTIONS[role]):
            raise QTableFormatError(f"{name}: the {role} table has another state layout "
                                    "or action set")
        if meta.get("learning", {}).get("backup") != config.backup:
            raise QTableFormatError(f"{name}: the {role} table was learned with backup "
                                    f"{meta.get('learning', {}).get('backup')!r}, "
                                    f"not {config.backup!r}")
        try:
            states = arrays[f"{role}_states"]
            q, visits = arrays[f"{role}_q"], arrays[f"{role}_visits"]
        except KeyError as e:
            raise QTableFormatError(f"{name}: missing array {e}") from None
        n_actions = len(ACTIONS[role])
        if (states.ndim != 1 or q.shape != (len(states), n_actions)
                or visits.shape != q.shape or len(np.unique(states)) != len(states)
                or (len(states) and (states.min() < 0
                                     or states.max() >= state_space_size(role)))
                or not np.all(np.isfinite(q)) or (visits < 0).any()):
            raise QTableFormatError(f"{name}: the {role} table's arrays are inconsistent")
        table = QTable(role, config, capacity=max(len(states), 16))
        table._q[: len(states)] = q
        table._visits[: len(states)] = visits
        table._row = {int(s): i for i, s in enumerate(states)}
        tables[role] = table
    return tables
