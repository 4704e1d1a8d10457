"""Size of a run checkpoint after 200 games: this format against the pickle of format 1.

    python benchmarks/checkpoint_size.py [--games 200] [--attacker-states 3281]
                                         [--defender-states 4290]

The state is built, not played: a learning team whose Q-tables hold as many states as the
200-game sim-human run ended with (docs/experiments.md: 3,281 attacker and 4,290 defender
rows), about 0.6 updates per (state, action) pair as that run had, and one real row and
game-log entry per game (from a 1-second game played here) repeated ``--games`` times.
Format 1 pickled the whole state (the teams' objects, their Q arrays at capacity) beside
the rows; this format keeps the rows, the timings and ``state_arrays`` (the Q-table file's
bytes, games played, the log).
"""

from __future__ import annotations

import argparse
import pickle
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--games", type=int, default=200)
    parser.add_argument("--attacker-states", type=int, default=3281)
    parser.add_argument("--defender-states", type=int, default=4290)
    args = parser.parse_args()

    from experiments import _match, sim_human
    from irss_mj import runs

    config = {**sim_human.base_config(True), "game_seconds": 1.0, "ally": "learning"}
    spec = runs.RunSpec.in_module("experiments._match", "learning_seed0", config, 0, args.games)
    state = _match.setup(config, 0)
    row = {**spec.labels, "game": 0, **_match.play(state, config, 0, runs.game_seed(0, 0))}
    team = state["ally"]
    rng = np.random.default_rng(0)
    for role, n in (("attacker", args.attacker_states), ("defender", args.defender_states)):
        table = team.tables[role]
        for s in rng.choice(table.n_states, n, replace=False):
            for _ in range(1 + rng.poisson(0.8)):  # ~1.8 updates per state, 0.6 per pair
                table.update(int(s), int(rng.integers(3)), float(rng.choice(
                    [-1.0, 0.0, 1.0], p=[0.02, 0.96, 0.02])), int(rng.integers(table.n_states)))
    rows = [{**row, "game": g} for g in range(args.games)]
    team.game_log = team.game_log * args.games
    team.games_played = args.games
    walls, physics = [10.0] * args.games, [8.0] * args.games

    old = pickle.dumps({"version": 1, "fingerprint": spec.fingerprint(), "rows": rows,
                        "state": state, "wall_s": walls, "physics_s": physics},
                       protocol=pickle.HIGHEST_PROTOCOL)
    t = time.perf_counter()
    data, arrays = _match.state_arrays(state)
    new = runs.encode_checkpoint(runs.Checkpoint(spec.key, spec.fingerprint(), rows, walls,
                                                 physics, data, arrays))
    encode_s = time.perf_counter() - t
    t = time.perf_counter()
    ck = runs.decode_checkpoint(new)
    fresh = _match.setup(config, 0)
    _match.restore(fresh, ck.state_json, ck.state_arrays)
    decode_s = time.perf_counter() - t
    header = len(new) - sum(a.nbytes for a in arrays.values()) - 16 * args.games
    print(f"{args.games} games, Q rows {args.attacker_states} + {args.defender_states}")
    print(f"  format 1 (pickle of the state): {len(old):9,d} bytes")
    print(f"  format 2 (data):                {len(new):9,d} bytes = x{len(new) / len(old):.2f}"
          f"  (Q-table file {arrays['ally.qtables'].nbytes:,d}, JSON header ~{header:,d})")
    print(f"  format 2: write {1000 * encode_s:.0f} ms (state_arrays + encode), "
          f"read {1000 * decode_s:.0f} ms (decode + setup + restore)")


if __name__ == "__main__":
    main()
