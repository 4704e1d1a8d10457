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
    UNEXCITED,
    ParameterResult,
    central_jacobian,
    envelope_steps,
    flag,
    flag_noisy_bounces,
    flag_nonlinear,
    flag_ragged,
    intervals,
    unexcited,
    wider,
)
from irss_mj.identification.forward import ENCODER_FLOOR_RAD, POSITION_FLOOR_M
from irss_mj.identification.problem import (
    COARSE_FD_STEP,
    FD_STEP,
    OPTIMIZER,
    Problem,
    quiet,
)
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
    #: Where the fit went on to :func:`cross_kinks` (:func:`crossing_can_help`):
    #: ``"free roll"`` and ``"contact"`` (the staged ball start's two stages) and/or
    #: ``"final"``.
    kinks_crossed: tuple[str, ...] = ()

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
        max_iters: int = 100, seed: int = 0, ball_substeps: int = 1,
        progress: Callable[[str], None] | None = None) -> FitResult:
    """Fit physical parameters to recordings, then intervals and identifiability.

    Wheel fits (and ball fits without bounces): Gauss-Newton on the gentle sequences (when
    there are both gentle and hard ones), then on all of them, from the nominal values;
    when that does not fit the data to the noise, again from the best of a coarse global
    search, and the lower cost wins.  Ball fits with bounces: the staged start of
    :func:`ball_start_staged`, then Gauss-Newton on everything.  A fit still short of a
    reachable noise floor (noise-free or declared noise) whose Gauss-Newton did not run out
    of its budget then crosses the kinks of its cost (:func:`crossing_can_help`,
    :func:`cross_kinks`).  ``max_iters`` bounds the function evaluations of each
    Gauss-Newton run (:func:`solve`).  ``ball_substeps``: see :class:`Problem`.

    A parameter the recordings do not excite at all (no sensitivity at the nominal model,
    e.g. the tyres' friction when the wheels never slip) is held at its nominal value and
    reported ``identifiable: false``: left free, it drifts along its null direction and
    doubles the optimiser's iterations (45 against 21 evaluations on the six wheel
    parameters)."""
    t0 = time.perf_counter()
    say = progress or (lambda _msg: None)

    def stamp() -> str:
        return f"[{time.perf_counter() - t0:.1f} s]"

    prob = Problem(recordings, names, nominal, ball_substeps=ball_substeps)
    held = unexcited(prob)
    if held:
        keep = [n for n in prob.names if n not in held]
        if not keep:
            raise ValueError(f"the recordings excite none of {', '.join(prob.names)}: "
                             "nothing to fit (see docs/sysid.md for what excites what)")
        say(f"{stamp()} not excited by these recordings, held at nominal: {', '.join(held)}")
        all_names, held_nominal = prob.names, {n: prob.nominal[n] for n in held}
        prob = Problem(recordings, keep, nominal, ball_substeps=ball_substeps)
        names = keep
    stages = [prob]
    if prob.kind == "wheels":
        n_gentle = sum(gentle(s) for s in prob.sequences)
        if 0 < n_gentle < len(prob.sequences):
            stages.insert(0, Problem(recordings, names, nominal, select=gentle))
    x0 = prob.params.as_vector()
    cost0 = float(prob.cost(x0))
    k = len(prob.names)
    say(f"{stamp()} {len(prob.sequences)} sequences, {len(x0)} decision variables ({k} "
        f"physical), initial cost {cost0:.4g}")
    bounces = prob.kind == "ball" and any(
        n < len(seq.time) - 1 for n, seq in zip(prob.free_roll_samples(), prob.sequences,
                                                strict=True))
    def gauss_newton(x_start: np.ndarray) -> tuple:
        """Gauss-Newton through the stages from ``x_start`` (physical scales, or a full
        vector of the first stage): (cost, parameters, optimiser result, residuals).  A
        later stage (more sequences) carries the physical scales over and starts its
        sequences' offsets at zero."""
        x_phys = x_start[:k]
        for stage in stages:
            start = stage.params.copy()
            xv = start.as_vector()
            if len(x_start) == len(xv):
                xv = x_start.copy()
            xv[:k] = x_phys
            start.update_from_vector(xv)
            start.move_off_bounds()
            opt_params, opt_result = solve(start, stage.residual_fn, max_iters,
                                           prob.noise_free)
            x_phys = opt_params.as_vector()[:k]
            say(f"{stamp()} Gauss-Newton on {len(stage.sequences)} sequences: cost "
                f"{2 * opt_result.cost:.4g} ({opt_result.nfev} evaluations, "
                f"{'converged' if opt_result.converged else 'not converged'})")
        cost, res = evaluate(prob, opt_params)
        return cost, opt_params, opt_result, res

    crossed: list[str] = []
    contact: list[str] = []  # parameters without effect on the free roll (restitution)
    if bounces:
        x_staged = ball_start_staged(prob, x0, max_iters, global_samples, seed, say, stamp,
                                     crossed, contact)
        best_cost = float(prob.cost(x_staged))
        best = gauss_newton(x_staged)
    else:
        # From the nominal values first; when that does not fit the data to the noise,
        # again from the best point of a coarse global search, and the better one wins
        # (the wheel problem also has a spurious basin, low mass and low tyre friction
        # with the wheels slipping, that a quasi-random point can fall into).
        first = stages[0]
        xs = first.params.as_vector()
        best_cost = float(first.cost(xs))
        best = gauss_newton(xs)
        if not (at_noise_floor(prob, best[0], len(x0))
                or in_optimum_basin(prob, best[0], len(x0))):
            best_x, global_cost = global_start(first, xs, range(k), global_samples, seed)
            say(f"{stamp()} global start ({len(first.sequences)} sequences): cost "
                f"{global_cost:.4g}")
            if not np.allclose(best_x[:k], xs[:k]):
                other = gauss_newton(best_x[:k])
                if other[0] < best[0]:
                    best, best_cost = other, global_cost
    if crossing_can_help(prob, best[0], len(x0), best[2]):
        crossed.append("final")
        best = cross_kinks(prob, best, max_iters, seed, say, stamp)
    elif not prob.noise_free and not bounces:
        best = polish(prob, best, max_iters, say, stamp)
    cost, opt_params, opt_result, res = best
    x = opt_params.as_vector()

    jac = np.asarray(opt_result.jac)
    results, corr, cov = intervals(prob, opt_params, res, jac)
    s2 = cost / max(prob.n_residuals() - len(x), 1)  # residual variance, in noise units
    if s2 >= RAGGED_EXACT_FIT:  # an exact fit holds its value whatever the cost's shape
        env = central_jacobian(prob, opt_params, envelope_steps(x, k, bounces))
        results, corr, cov = wider((results, corr, cov), intervals(prob, opt_params, res, env))
        flag_ragged(prob, opt_params, results, bounces, envelope=env)
        flag_nonlinear(prob, opt_params, cost, cov, max(s2, 1.0), results)
    if contact and not prob.noise_free:
        flag_noisy_bounces(results[n] for n in contact)
    if prob.noise_free and s2 > NOISE_FREE_RESIDUAL:
        flag(results.values(), f"noise-free data not reproduced (residual RMS "
             f"{math.sqrt(s2):.2g} x the noise floor, {POSITION_FLOOR_M * 1e3:g} mm and "
             f"{ENCODER_FLOOR_RAD * 1e3:g} mrad): the fit stopped short of the optimum, in "
             "a valley of traded-off parameters or on a ragged cost; value and interval "
             "unreliable")
    if not opt_result.converged:
        left = ("noise-free data not yet reproduced" if prob.noise_free else
                f"one more Gauss-Newton step would lower the cost by "
                f"{opt_result.remaining_decrease:.3g}, above {CONVERGED_DECREASE:g} x the "
                "residual variance")
        flag(results.values(), f"the optimiser stopped at its iteration limit ({max_iters}) "
             f"before converging ({left}): value and interval unreliable (raise max_iters)")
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
                     opt_params, opt_result, s2, tuple(crossed))


def evaluate(prob: Problem, pd: sysid.ParameterDict) -> tuple[float, list[np.ndarray]]:
    """The cost (sum of squared normalised residuals) at ``pd`` and the residuals."""
    with quiet():
        res, _, _ = prob.residual_fn(pd.as_vector(), pd.copy())
    return float(sum((np.asarray(r) ** 2).sum() for r in res)), res


#: Crossing the kinks of a fit's cost (:func:`cross_kinks`, with the coarse
#: finite-difference step :data:`~irss_mj.identification.problem.COARSE_FD_STEP`): how many
#: restarts are drawn around the point it reaches (from its envelope covariance), and how
#: many rounds it runs at most.
RESTART_SAMPLES = 32
KINK_ROUNDS = 5


def cross_kinks(prob: Problem, best: tuple, max_iters: int, seed: int,
                say: Callable[[str], None], stamp: Callable[[], str]) -> tuple:
    """Carry a fit that stopped short of the noise floor across the kinks of its cost.

    A cost with jumps stops Gauss-Newton, whose finite differences see one piece, at a
    piece's edge. Until the ball-floor pair had its own friction reference
    (``models/field.xml``) a ball that slipped hopped on the floor at the match's physics
    step (up to 2 mm at 1.5 m/s) and made the sliding coasts' cost piecewise (measured then:
    13.6 / 2.2 / 139 at sliding friction -0.1 % / 0 / +0.1 % on ``coast_sliding_1.5``; the
    fit stopped 0.6 % to 2.6 % from the truth, noise-free); a struck ball now stays within
    0.5 mm of the floor up to 3 m/s (``tests/test_physics.py``).  Wheel fits stop short too,
    in the valley where gain, damping and armature trade off or where a caster's touch
    comes and goes between physics steps (a box draw: kv -2.9 %, cost 1064, reproduced
    from there).  So:

    1. Gauss-Newton with finite-difference steps of :data:`COARSE_FD_STEP`, which straddle
       many pieces and so follow the cost's envelope (a stall at -2.6 % went to -0.13 %);
    2. :data:`RESTART_SAMPLES` points drawn around it from the envelope's covariance,
       (J^T J)^-1 of its coarse central-difference Jacobian (one standard error of the
       declared noise, or of the floor for noise-free data), scored in one batch;
       Gauss-Newton from the best one (even when it costs more than the coarse point: it
       starts afresh, with a Jacobian of its own piece) lands in the piece of the
       optimum (noise-free, two sliding coasts at 1.3 x nominal: the data reproduced
       from the best of 64 draws at 0.5, 1 and 2 x that spread).

    Step 2 runs up to :data:`KINK_ROUNDS` times (fresh draws each) until the fit reaches
    the noise floor.  ``best`` is ``(cost, parameters, optimiser result, residuals)``;
    returned improved, or as given when nothing lowers the cost."""
    rng = np.random.default_rng(seed)
    cost, opt_params, _, _ = best
    lo, hi = opt_params.get_bounds()  # of the free decision variables (frozen ones held)
    start = opt_params.copy()
    start.move_off_bounds()
    coarse, coarse_result = solve(start, prob.residual_fn, max_iters, prob.noise_free,
                                  diff_step=COARSE_FD_STEP)
    coarse_cost, coarse_res = evaluate(prob, coarse)
    say(f"{stamp()} coarse Gauss-Newton (step {COARSE_FD_STEP:g}): cost {coarse_cost:.4g} "
        f"({coarse_result.nfev} evaluations; from {cost:.4g})")
    if coarse_cost < cost:
        best = (coarse_cost, coarse, coarse_result, coarse_res)
    x = coarse.as_vector()
    jac = central_jacobian(prob, coarse, COARSE_FD_STEP * np.maximum(np.abs(x), 1.0))
    cov = np.linalg.pinv(jac.T @ jac)
    w, v = np.linalg.eigh((cov + cov.T) / 2)
    root = v * np.sqrt(np.clip(w, 0.0, None))
    for _ in range(KINK_ROUNDS):
        if at_noise_floor(prob, best[0], len(x)):
            break
        cand = x[:, None] + root @ rng.standard_normal((len(x), RESTART_SAMPLES))
        cand = np.clip(cand, lo[:, None], hi[:, None])
        scores = np.concatenate([_costs(prob, opt_params, cand[:, a:a + SEARCH_BATCH])
                                 for a in range(0, cand.shape[1], SEARCH_BATCH)])
        pick = int(np.argmin(scores))
        start = opt_params.copy()
        start.update_from_vector(cand[:, pick])
        start.move_off_bounds()
        pd, result = solve(start, prob.residual_fn, max_iters, prob.noise_free)
        new_cost, res = evaluate(prob, pd)
        say(f"{stamp()} restart from the best of {RESTART_SAMPLES} draws (cost "
            f"{scores[pick]:.4g}): Gauss-Newton to {new_cost:.4g} ({result.nfev} "
            f"evaluations; best so far {best[0]:.4g})")
        if new_cost < best[0]:
            best = (new_cost, pd, result, res)
    return best


def polish(prob: Problem, best: tuple, max_iters: int, say: Callable[[str], None],
           stamp: Callable[[], str]) -> tuple:
    """Carry a fit to noisy data (no bounces) from where its Gauss-Newton stopped to the
    optimum of the cost's envelope: Gauss-Newton with the coarse finite-difference step
    :data:`COARSE_FD_STEP`, then with the fit's own step from there; the lower cost wins.

    A contact that comes and goes between physics steps (a caster under a robot's step)
    leaves small jumps in the cost, which the fit's finite differences (``FD_STEP``) also
    differentiate: their Jacobian then says the fit has converged where the cost still
    falls.  Measured on box draw 2 of the wheels at 1 mm: the Gauss-Newton from nominal
    stopped "converged" at cost 4444.2 with kv +0.94 %, tau +0.33 %, damping +0.66 %,
    mass +0.66 %, every interval but the mass's missing the truth; the coarse Gauss-Newton
    from there reached 4441.3 (13 evaluations), the fine one 4440.8 (4), kv +0.08 %, tau
    +0.07 %, damping +0.11 %, mass +0.08 %: where Gauss-Newton from the truth stops too.
    Noise-free fits and those that crossed the kinks (:func:`cross_kinks`, which starts
    with the same coarse Gauss-Newton) skip it.  ``best`` as :func:`cross_kinks`'s."""
    cost = best[0]
    start = best[1].copy()
    start.move_off_bounds()
    coarse, coarse_result = solve(start, prob.residual_fn, max_iters,
                                  diff_step=COARSE_FD_STEP)
    start = coarse.copy()
    start.move_off_bounds()
    fine, fine_result = solve(start, prob.residual_fn, max_iters)
    fine_cost, fine_res = evaluate(prob, fine)
    say(f"{stamp()} polish: coarse Gauss-Newton ({coarse_result.nfev} evaluations), then "
        f"fine ({fine_result.nfev}): cost {fine_cost:.6g} (from {cost:.6g})")
    if fine_cost < cost:
        return (fine_cost, fine, fine_result, fine_res)
    return best


#: Points scored per batched evaluation (bounds the rollouts' memory).
SEARCH_BATCH = 64


def _costs(prob: Problem, template: sysid.ParameterDict, xs: np.ndarray) -> np.ndarray:
    """Costs at the columns of ``xs``: decision vectors of ``template``'s free variables."""
    with quiet():
        res, _, _ = prob.residual_fn(xs, template.copy())
    return np.atleast_1d(sum((np.asarray(r) ** 2).sum(axis=0) for r in res))


def crossing_can_help(prob: Problem, cost: float, n_variables: int, result) -> bool:
    """Whether :func:`cross_kinks` may carry a fit further: the noise floor is reachable
    (noise-free data, or every channel's noise declared: with undeclared noise, e.g. the
    magnetic sensor's, the floor is unknown and the fit never stands at it), the fit
    stands short of it, and its last Gauss-Newton run stopped for a reason other than its
    evaluation budget (scipy's status 0).  A fit that ran out of ``max_iters`` is reported
    as such and the user raises ``max_iters``; crossing kinks there only spends another
    budget's worth of evaluations on a fit that is flagged anyway."""
    return (prob.noise_declared  # noise-free data declare noise 0
            and not at_noise_floor(prob, cost, n_variables)
            and int(getattr(result, "status", 1)) != 0)


def at_noise_floor(prob: Problem, cost: float, n_variables: int) -> bool:
    """Whether a fit's cost is at the noise: reproduced exactly (noise-free data) or a
    residual variance below :data:`RESIDUAL_VARIANCE_WARN` (declared noise)."""
    s2 = cost / max(prob.n_residuals() - n_variables, 1)
    if prob.noise_free:
        return s2 <= NOISE_FREE_RESIDUAL
    return prob.noise_declared and s2 < RESIDUAL_VARIANCE_WARN


def in_optimum_basin(prob: Problem, cost: float, n_variables: int) -> bool:
    """Whether a noise-free fit already reproduces its data to within the floor a sensor
    resolves (residual variance at most 1 in units of the 0.1 mm and 0.1 mrad floor,
    short of exact): it stands in the optimum's basin, and what keeps it from the optimum
    is a kink (:func:`cross_kinks`), not another basin, so the global search is skipped.
    Measured on the wheels at 0.8 x nominal (the default experiments, seed 3): the
    Gauss-Newton from nominal stopped at cost 93 (residual variance 0.021, kv +0.62 %);
    the one from the global search's best point went to 959 in 24 evaluations and lost.
    The kink there: from where a fresh Gauss-Newton stops next (cost 31.4), a step of
    1e-4 of its own direction puts both motors of ``spin_chirp_0.3`` at their force limit
    one physics step earlier (step 729), and the wheels turn 0.27 mrad further in that
    step (implicitfast drops a motor's velocity derivative while it is at its limit,
    ``models/field.xml``): that sequence's cost jumps from 4.8 to 59."""
    return prob.noise_free and cost / max(prob.n_residuals() - n_variables, 1) <= 1.0


def global_start(prob: Problem, x: np.ndarray, which: Sequence[int], samples: int,
                 seed: int) -> tuple[np.ndarray, float]:
    """The best of ``x`` and ``samples`` Sobol points that vary the decision variables
    ``which`` (physical scales) log-uniformly in nominal / GLOBAL_RANGE .. * GLOBAL_RANGE,
    within their bounds, the others held: ``(vector, cost)``."""
    best_x, best_cost = x, float(prob.cost(x))
    which = list(which)
    if samples <= 0 or not which:
        return best_x, best_cost
    lo, hi = prob.params.get_bounds()
    u = qmc.Sobol(len(which), scramble=True, seed=seed).random(samples)
    glo = np.log(np.maximum(lo[which], 1 / GLOBAL_RANGE))
    ghi = np.log(np.minimum(hi[which], GLOBAL_RANGE))
    cand = np.repeat(x[:, None], samples, axis=1)
    cand[which] = np.exp(glo[:, None] + u.T * (ghi - glo)[:, None])
    costs = prob.cost(cand)
    j = int(np.argmin(costs))
    if costs[j] < best_cost:
        best_x, best_cost = cand[:, j].copy(), float(costs[j])
    return best_x, best_cost


#: A Gauss-Newton run has converged when one more full step from where it stands would
#: lower the cost by less than this fraction of the residual variance (floored at 1, the
#: declared noise): the remaining step is then under 0.1 standard error in every direction
#: (the decrease of a Gauss-Newton step is the step's squared length in the metric of
#: J^T J, whose inverse is the covariance).
CONVERGED_DECREASE = 1e-2


def remaining_decrease(jac: np.ndarray, residuals: np.ndarray,
                       free: np.ndarray | None = None) -> float:
    """The cost decrease of one full Gauss-Newton step from a point with Jacobian ``jac``
    and ``residuals`` (linearised: |J s|^2 for the least-squares step s), over the decision
    variables ``free`` (default all; those held on a bound excluded)."""
    jac = np.asarray(jac, float)
    if free is not None:
        jac = jac[:, np.asarray(free, bool)]
    if jac.size == 0:
        return 0.0
    step = np.linalg.lstsq(jac, -np.asarray(residuals, float), rcond=None)[0]
    return float(np.sum((jac @ step) ** 2))


def solve(start: sysid.ParameterDict, residual_fn: Callable, max_iters: int,
          exact: bool = False, diff_step: float = FD_STEP
          ) -> tuple[sysid.ParameterDict, object]:
    """The toolbox's Gauss-Newton (:data:`OPTIMIZER`) from ``start`` for at most
    ``max_iters`` evaluations, and whether it converged: scipy's own step, gradient or
    cost-change test fired, or one more full step would gain less than
    :data:`CONVERGED_DECREASE`, or (noise-free data, ``exact``) the data are reproduced
    (residual variance at most :data:`NOISE_FREE_RESIDUAL` of the floor; the run stops
    there).  Scipy's relative tests never fire on a noise-free fit (the cost keeps halving
    towards round-off), so such a fit used to run to its limit and be reported
    unconverged.  ``diff_step`` is the finite-difference step (:func:`cross_kinks` uses a
    coarse one).  The result carries ``converged`` and ``remaining_decrease``."""

    def reproduced(intermediate_result) -> None:  # scipy's callback: this name is its API
        r = np.asarray(intermediate_result.fun, float)
        if float(r @ r) / max(r.size - len(intermediate_result.x), 1) <= NOISE_FREE_RESIDUAL:
            raise StopIteration

    with quiet():
        pd, result = sysid.optimize(start, residual_fn, verbose=False, max_iters=max_iters,
                                    callback=reproduced if exact else None,
                                    **{**OPTIMIZER, "diff_step": diff_step})
    r = np.asarray(result.fun, float)
    s2 = float(r @ r) / max(r.size - len(result.x), 1)
    free = np.asarray(result.active_mask) == 0
    result.remaining_decrease = remaining_decrease(result.jac, r, free)
    result.converged = bool(result.status > 0 or result.status == -2
                            or result.remaining_decrease < CONVERGED_DECREASE * max(s2, 1.0))
    return pd, result


def _holding(pd: sysid.ParameterDict, names: Sequence[str]) -> sysid.ParameterDict:
    """A copy of ``pd`` with ``names`` frozen at their values."""
    out = pd.copy()
    for n in names:
        out[n].frozen = True
    return out


def ball_start_staged(prob: Problem, x0: np.ndarray, max_iters: int, global_samples: int,
                      seed: int, say: Callable[[str], None], stamp: Callable[[], str],
                      crossed: list[str] | None = None,
                      contact_out: list[str] | None = None) -> np.ndarray:
    """A start for ball problems with bounces (full decision vector), in two smooth fits.

    A bounce starts in the physics step where the ball first touches, so the rollout's
    dependence on the launch is a saw-tooth with the period of one step's travel (0.8 mm at
    0.8 m/s): Gauss-Newton on launch and restitution together can stall on it far from the
    optimum.  And the first-guess launch (a line through the first samples) is off by
    ~15 cm/s for a ball launched sliding, which decelerates at mu g while it slips: scored
    with those launches, the global search preferred a sliding friction of 0.4 x nominal
    (truth 1.3 x) and the fit stalled there (cost 6e5 from 4e7, noise-free).  So:

    1. the parameters that act on the free roll (rolling and sliding friction) and every
       launch, fitted to the samples before each ball's first contact with anything but
       the floor (no contact; :func:`cross_kinks` crosses any kink left when this fit
       stops short of the noise floor) from the nominal values;
    2. with those held, the contact parameters (restitution): the bounce now starts in the
       same step for every restitution; a global search over them first (cheap: launches
       are right), then Gauss-Newton, crossing the kinks where it stops short of the
       floor (:func:`contact_stage`: the floor's contact after the bounce still comes
       and goes between steps).

    ``crossed`` (a list) gets ``"free roll"`` appended when stage 1 crossed the kinks and
    ``"contact"`` when stage 2 did;
    ``contact_out`` (a list) gets the contact parameters of stage 2.
    """
    k = len(prob.names)
    pd = prob.params.copy()
    pd.update_from_vector(x0)
    prob.free_roll_only = True
    try:
        sens = np.linalg.norm(central_jacobian(prob, pd, np.full(k, FD_STEP)), axis=0)
        rolling = [n for n, v in zip(prob.names, sens, strict=True)
                   if v > UNEXCITED * max(float(sens.max()), 1e-300)]
        contact = [n for n in prob.names if n not in rolling]
        if contact_out is not None:
            contact_out.extend(contact)
        pd, result = solve(_holding(pd, contact), prob.residual_fn, max_iters,
                           prob.noise_free)
        cost, _ = evaluate(prob, pd)
        if crossing_can_help(prob, cost, len(pd.as_vector()), result):
            if crossed is not None:
                crossed.append("free roll")
            # the free roll stopped short of a reachable floor: cross what stopped it
            cost, pd, result, _ = cross_kinks(prob, (cost, pd, result, None), max_iters,
                                              seed, say, stamp)
            result.cost = cost / 2
    finally:
        prob.free_roll_only = False
    say(f"{stamp()} free roll: {', '.join(rolling) or 'launches only'} and launches: cost "
        f"{2 * result.cost:.4g} on the free roll ({result.nfev} evaluations)")
    x = pd.as_vector(include_frozen=True)
    if contact:
        x = contact_stage(prob, x, contact, max_iters, global_samples, seed, say, stamp,
                          crossed)
    return x


def contact_stage(prob: Problem, x: np.ndarray, contact: Sequence[str], max_iters: int,
                  global_samples: int, seed: int, say: Callable[[str], None],
                  stamp: Callable[[], str], crossed: list[str] | None = None) -> np.ndarray:
    """Stage 2 of :func:`ball_start_staged`: the ``contact`` parameters (restitution) from
    the full decision vector ``x``, everything else held (the launches and frictions of
    the free roll): a global search over them, Gauss-Newton, and, where it stops short of
    a reachable noise floor (:func:`crossing_can_help`), :func:`cross_kinks` on the same
    held problem (``crossed`` gets ``"contact"``).  Returns the full decision vector.

    With the launches held the bounce starts in the same physics step for every
    restitution, but what follows it need not: the ball rides on the floor's contact,
    which fires on some physics steps and not on others, and the wall bounce lifts it
    slightly, so the steps in which the floor catches it during and after the bounce
    depend on the restitution.  Measured on box draw 9 (``wall_60``, launches and
    frictions at the truth): at wall damping -1.9 % of the truth the floor contact fired
    during the wall contact one physics step earlier than at -1.8 %, the ball then rose
    0.22 mm above its resting height instead of 0.06 mm, and wall_60's cost jumped from
    561 to 2237; Gauss-Newton from the global search's best point (wall damping -14.5 %)
    stopped converged at the minimum of that piece, -2.01 % (cost 2625).  The coarse
    Gauss-Newton of the crossing reproduced the data from there (7e-7, 12 evaluations)."""
    which = [prob.names.index(n) for n in contact]
    x, cost = global_start(prob, x, which, global_samples, seed)
    say(f"{stamp()} global start over {', '.join(contact)}: cost {cost:.4g}")
    pd = prob.params.copy()
    pd.update_from_vector(x)
    nuisance = [c for names in prob.nuisance_names for c in names]
    held = _holding(pd, [n for n in prob.names if n not in contact] + nuisance)
    held.move_off_bounds()
    pd, result = solve(held, prob.residual_fn, max_iters, prob.noise_free)
    say(f"{stamp()} contact parameters with the launches held: cost "
        f"{2 * result.cost:.4g} ({result.nfev} evaluations)")
    cost, res = evaluate(prob, pd)
    if crossing_can_help(prob, cost, len(pd.as_vector()), result):
        if crossed is not None:
            crossed.append("contact")
        cost, pd, result, _ = cross_kinks(prob, (cost, pd, result, res), max_iters, seed,
                                          say, stamp)
        say(f"{stamp()} contact parameters after crossing the kinks: cost {cost:.4g}")
    return pd.as_vector(include_frozen=True)
