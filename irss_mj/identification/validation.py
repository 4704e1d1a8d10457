"""Validation on held-out recordings: simulated measurements of a problem's sequences
with given physical values, their RMSE against the measured ones, and the start
(nuisance) fit that gives every model the same fair start.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from mujoco import sysid

from irss_mj.identification.forward import CHANNEL_WIDTH, channels, simulate
from irss_mj.identification.problem import OPTIMIZER, Problem, quiet
from irss_mj.identification.recording import RecordedSequence
from irss_mj.identification.scenes import wrap


def predictions(prob: Problem, values: Mapping[str, float],
                nuisance: sysid.ParameterDict | None = None) -> list[np.ndarray]:
    """Simulated measurements (T, k) of every sequence with physical ``values``."""
    pd = (nuisance or prob.params).copy()
    for n in prob.names:
        pd[n].value = np.atleast_1d(values[n] / prob.nominal[n])
    models = {mount: prob.build_model(pd, spec) for mount, spec in prob.specs.items()}
    out = []
    for i, seq in enumerate(prob.sequences):
        model = models[seq.mount]
        s0 = prob.start_state(model, i, pd, prob.initial_states[i])
        out.append(simulate(model, prob.kind, seq, s0, prob.channels[i])[1])
    return out


def rmse(kind: str, sequences: Sequence[RecordedSequence], measured: Sequence[np.ndarray],
         predicted: Sequence[np.ndarray]) -> dict[str, float]:
    """RMSE over all samples of the sequences that measure each: position (m; robot or
    ball), heading (rad) and wheel encoder angle (rad)."""
    parts: dict[str, list[np.ndarray]] = {"position_m": [], "heading_rad": [],
                                          "wheel_angle_rad": []}
    for seq, m, p in zip(sequences, measured, predicted, strict=True):
        col = 0
        for c in channels(kind, seq):
            d = m[:, col:col + CHANNEL_WIDTH[c]] - p[:, col:col + CHANNEL_WIDTH[c]]
            if c == "wheels":
                parts["wheel_angle_rad"].append((d**2).ravel())
            else:
                parts["position_m"].append((d[:, :2] ** 2).sum(axis=1))
                if c == "pose":
                    parts["heading_rad"].append(wrap(d[:, 2]) ** 2)
            col += CHANNEL_WIDTH[c]
    return {k: float(np.sqrt(np.mean(np.concatenate(v)))) for k, v in parts.items() if v}


def fit_nuisance(prob: Problem, values: Mapping[str, float], max_iters: int = 20
                 ) -> sysid.ParameterDict:
    """Fit only the sequences' start (nuisance) parameters with the physical ones held at
    ``values``: how validation gives every model the same fair start on held-out data."""
    pd = prob.params.copy()
    for n in prob.names:
        pd[n].value = np.atleast_1d(values[n] / prob.nominal[n])
        pd[n].frozen = True
    if pd.size == 0:
        return pd
    with quiet():
        opt, _ = sysid.optimize(pd, prob.residual_fn, verbose=False, max_iters=max_iters,
                                **OPTIMIZER)
    return opt
