"""The fit: a coarse global search, then the toolbox's bounded Gauss-Newton, then
intervals and identifiability flags (:mod:`irss_mj.identification.diagnostics`).

:func:`fit` builds a :class:`~irss_mj.identification.problem.Problem` (``ParameterDict``
with ``MjSpec`` modifiers, one ``ModelSequences`` per mount, ``build_residual_fn``) and
solves it with ``mujoco.sysid.optimize``; intervals come from ``calculate_intervals``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence

import numpy as np
from mujoco import sysid
from scipy.stats import qmc

from irss_mj import params as registry
from irss_mj.identification.diagnostics import (
    NOISE_FREE_RESIDUAL,
    RAGGED_EXACT_FIT,
    RESIDUAL_VARIANCE_WARN,
    ParameterResult,
    flag,
    flag_nonlinear,
    flag_ragged,
    intervals,
    unexcited,
)
from irss_mj.identification.forward import ENCODER_FLOOR_RAD, POSITION_FLOOR_M
from irss_mj.identification.problem import OPTIMIZER, Problem, quiet
from irss_mj.identification.recording import RecordedSequence, Recording

#: The global search looks within nominal / GLOBAL_RANGE .. nominal * GLOBAL_RANGE (inside
#: the fit's bounds).
GLOBAL_RANGE = 3.0


@dataclasses.dataclass
class FitResult:
    kind: str
    parameters: dict[str, ParameterResult]
    correlation: np.ndarray  # between the fitted physical parameters
    cost_initial: float
    cost_global: float
    cost_final: float
    wall_s: float
    problem: Problem
    opt_params: sysid.ParameterDict
    opt_result: object
    #: Residual variance in units of the declared noise: about 1 when the model explains
    #: the data down to the noise; well above 1 means a poor fit (or a wrong noise_m).
    residual_variance: float = float("nan")

    @property
    def fits_to_noise(self) -> bool:
        return self.residual_variance < RESIDUAL_VARIANCE_WARN

    def values(self) -> dict[str, float]:
        return {n: p.value for n, p in self.parameters.items()}



def gentle(seq: RecordedSequence, limit_ms: float = 0.15) -> bool:
    """A sequence whose forward command stays small (spins allowed): the robot never pitches
    hard onto a caster, so its cost is smooth in the parameters.  Hard straight steps make
    the cost ragged away from the optimum (pitching onto the casters comes and goes).
    Stand runs are always gentle."""
    if seq.on_stand:
        return True
    forward = np.abs(seq.control.mean(axis=1))
    return bool(forward.max() <= limit_ms)


def fit(recordings: Sequence[Recording], names: Sequence[str] | None = None, *,
        nominal: Mapping[str, float] | None = None, global_samples: int = 32,
        max_iters: int = 40, seed: int = 0,
        progress: Callable[[str], None] | None = None) -> FitResult:
    """Fit physical parameters to recordings: a coarse global start, Gauss-Newton on the
    gentle sequences (when there are both gentle and hard ones), Gauss-Newton on all of
    them from there, then intervals and identifiability.

    A parameter the recordings do not excite at all (no sensitivity at the nominal model,
    e.g. the tyres' friction when the wheels never slip) is held at its nominal value and
    reported ``identifiable: false``: left free, it drifts along its null direction and
    doubles the optimiser's iterations (45 against 21 evaluations on the six wheel
    parameters)."""
    t0 = time.perf_counter()
    say = progress or (lambda _msg: None)
    prob = Problem(recordings, names, nominal)
    held = unexcited(prob)
    if held:
        keep = [n for n in prob.names if n not in held]
        if not keep:
            raise ValueError(f"the recordings excite none of {', '.join(prob.names)}: "
                             "nothing to fit (see docs/sysid.md for what excites what)")
        say(f"[{time.perf_counter() - t0:.1f} s] not excited by these recordings, held at "
            f"nominal: {', '.join(held)}")
        all_names, held_nominal = prob.names, {n: prob.nominal[n] for n in held}
        prob = Problem(recordings, keep, nominal)
        names = keep
    stages = [prob]
    if prob.kind == "wheels":
        n_gentle = sum(gentle(s) for s in prob.sequences)
        if 0 < n_gentle < len(prob.sequences):
            stages.insert(0, Problem(recordings, names, nominal, select=gentle))
    x0 = prob.params.as_vector()
    cost0 = float(prob.cost(x0))
    say(f"[{time.perf_counter() - t0:.1f} s] {len(prob.sequences)} sequences, {len(x0)} "
        f"decision variables ({len(prob.names)} physical), initial cost {cost0:.4g}")

    # Coarse global start: Sobol points, log-uniform in nominal / 3 .. nominal * 3 (within
    # the bounds) over the physical scales, nuisance at its first estimate.
    first = stages[0]
    k = len(prob.names)
    xs = first.params.as_vector()
    best_x, best_cost = xs, float(first.cost(xs))
    if global_samples > 0:
        lo, hi = first.params.get_bounds()
        u = qmc.Sobol(k, scramble=True, seed=seed).random(global_samples)
        glo = np.log(np.maximum(lo[:k], 1 / GLOBAL_RANGE))
        ghi = np.log(np.minimum(hi[:k], GLOBAL_RANGE))
        cand = np.repeat(xs[:, None], global_samples, axis=1)
        cand[:k] = np.exp(glo[:, None] + u.T * (ghi - glo)[:, None])
        costs = first.cost(cand)
        j = int(np.argmin(costs))
        if costs[j] < best_cost:
            best_x, best_cost = cand[:, j].copy(), float(costs[j])
    say(f"[{time.perf_counter() - t0:.1f} s] global start ({len(first.sequences)} "
        f"sequences): cost {best_cost:.4g}")

    # Gauss-Newton from the global start and from the nominal values (when they differ):
    # the wheel problem has a spurious basin (low mass and low tyre friction, wheels
    # slipping) that a lucky quasi-random point can fall into.
    starts = [(best_x[:k], None)]
    if not np.allclose(best_x[:k], xs[:k]):
        starts.append((xs[:k], None))
    bounces = prob.kind == "ball" and any(
        n < len(seq.time) - 1 for n, seq in zip(prob.free_roll_samples(), prob.sequences,
                                                strict=True))
    if bounces:
        starts.append(free_roll_start(prob, best_x, max_iters))
        say(f"[{time.perf_counter() - t0:.1f} s] launches from the free roll, then the "
            f"physical parameters: cost {float(prob.cost(starts[-1][1])):.4g}")
    best = None
    for x_start, full_start in starts:
        x_phys = x_start
        for stage in stages:
            start = stage.params.copy()
            xv = start.as_vector() if full_start is None else full_start.copy()
            xv[:k] = x_phys
            start.update_from_vector(xv)
            start.move_off_bounds()
            with quiet():
                opt_params, opt_result = sysid.optimize(
                    start, stage.residual_fn, verbose=False, max_iters=max_iters, **OPTIMIZER)
            x_phys = opt_params.as_vector()[:k]
            say(f"[{time.perf_counter() - t0:.1f} s] Gauss-Newton on {len(stage.sequences)} "
                f"sequences: cost {float(stage.cost(opt_params.as_vector())):.4g}")
        x = opt_params.as_vector()
        with quiet():
            res, _, _ = prob.residual_fn(x, opt_params.copy())
        cost = float(sum((np.asarray(r) ** 2).sum() for r in res))
        if best is None or cost < best[0]:
            best = (cost, opt_params, opt_result, res)
    cost, opt_params, opt_result, res = best

    jac = np.asarray(opt_result.jac)
    results, corr, cov = intervals(prob, opt_params, res, jac)
    s2 = cost / max(prob.n_residuals() - len(x), 1)  # residual variance, in noise units
    if s2 >= RAGGED_EXACT_FIT:
        flag_ragged(prob, opt_params, results, bounces)
    flag_nonlinear(prob, opt_params, cost, cov, max(s2, 1.0), results)
    if prob.noise_free and s2 > NOISE_FREE_RESIDUAL:
        flag(results.values(), f"noise-free data not reproduced (residual RMS "
              f"{math.sqrt(s2):.2g} x the noise floor, {POSITION_FLOOR_M * 1e3:g} mm and "
              f"{ENCODER_FLOOR_RAD * 1e3:g} mrad): the fit stalled in a valley of traded-off "
              "parameters; value and interval unreliable")
    if getattr(opt_result, "status", 1) == 0:  # scipy: stopped at the evaluation limit
        flag(results.values(), f"the optimiser stopped at its iteration limit ({max_iters}) "
              "before converging: value and interval unreliable (raise max_iters)")
    if held:
        for n, v in held_nominal.items():
            reg = registry.get_parameter(n)
            results[n] = ParameterResult(
                n, v, -math.inf, math.inf, v, False, "not excited by these recordings (no "
                "sensitivity at the nominal model): held at its nominal value", reg.unit,
                reg.group)
        results = {n: results[n] for n in all_names}
    wall = time.perf_counter() - t0
    return FitResult(prob.kind, results, corr, cost0, best_cost, cost, wall, prob,
                     opt_params, opt_result, s2)




def free_roll_start(prob: Problem, x: np.ndarray, max_iters: int
                     ) -> tuple[np.ndarray, np.ndarray]:
    """A start for ball problems, ``(physical, full vector)``: the launches fitted to the
    free roll before each first contact, then the physical parameters with the launches
    held.

    A bounce starts in the physics step where the ball first touches, so the rollout's
    dependence on the launch is a saw-tooth with the period of one step's travel (0.8 mm at
    0.8 m/s): Gauss-Newton on launch and restitution together can stall on it far from the
    optimum (it did for ball-robot restitution, at nominal, 36 % off). The free roll has
    no contact, so the launch fit is smooth; with the launches held the bounce starts in
    the same step for every restitution, so that fit is smooth too.
    """
    k = len(prob.names)
    pd = prob.params.copy()
    pd.update_from_vector(x)
    for n in prob.names:
        pd[n].frozen = True
    prob.free_roll_only = True
    try:
        with quiet():
            launch, _ = sysid.optimize(pd, prob.residual_fn, verbose=False,
                                       max_iters=max_iters, **OPTIMIZER)
    finally:
        prob.free_roll_only = False
    full = x.copy()
    full[k:] = launch.as_vector()
    pd = prob.params.copy()
    pd.update_from_vector(full)
    for names in prob.nuisance_names:
        for c in names:
            pd[c].frozen = True
    pd.move_off_bounds()
    with quiet():
        phys, _ = sysid.optimize(pd, prob.residual_fn, verbose=False, max_iters=max_iters,
                                 **OPTIMIZER)
    full[:k] = phys.as_vector()
    return full[:k].copy(), full

