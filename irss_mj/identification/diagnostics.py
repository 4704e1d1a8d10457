"""Identifiability diagnostics of a fit: 95 % intervals and the flags that say when a
parameter's value or interval is not to be trusted.

A parameter is ``identifiable: false`` when the recordings do not excite it, when its
interval is wide or it lies in a null direction, when it correlates almost perfectly with
another one, or when the interval itself cannot be trusted: the fit does not explain the
data, the cost is ragged (a contact starting in one physics step or the next), or the cost
is far from quadratic over the interval.  Each flag adds its reason.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence

import numpy as np
from mujoco import sysid
from scipy.special import stdtrit

from irss_mj import params as registry
from irss_mj.identification.problem import COARSE_FD_STEP, FD_STEP, Problem, quiet

#: A parameter is identifiable when its 95% half-interval is below this fraction of its
#: value and it is not (almost) a linear combination of the others.
MAX_RELATIVE_INTERVAL = 0.10
MAX_CORRELATION = 0.995
#: Above this residual variance (in units of the declared noise) the fit is reported as
#: not explaining the data: intervals are then unreliable.
RESIDUAL_VARIANCE_WARN = 4.0
#: Noise-free recordings (declared noise 0) are reproduced exactly by a converged fit
#: (residual variance ~1e-17 of the floor); above this it stalled short of the optimum.
NOISE_FREE_RESIDUAL = 1e-6
#: Eigenvalues of J^T J below this fraction of the largest are null directions.
NULL_EIGENVALUE = 1e-12
#: The raggedness test (:func:`flag_ragged`): the launch steps of ball fits with bounces
#: (mm, cm/s; the envelope step set uses the larger), the largest ratio of intervals that
#: still counts as smooth, and the residual variance (in noise units) below which the fit
#: is exact and this test and the quadratic-model test (:func:`flag_nonlinear`) are
#: skipped: noise-free data reproduced exactly pin the values, whatever the shape of the
#: cost around them.
RAGGED_STEPS = (0.1, 1.0)
RAGGED_RATIO = 2.0
RAGGED_EXACT_FIT = 1e-6
#: A physical parameter whose residual sensitivity (central differences at the nominal
#: model) is below this fraction of the largest one is not excited by the recordings.
UNEXCITED = 1e-6
#: The quadratic-model check of the intervals (:func:`flag_nonlinear`): a parameter is
#: flagged when, at either end of its 95% interval along the linearised profile, the cost
#: rises by less than this fraction of what the quadratic model predicts.
NONLINEAR_RATIO = 0.5


@dataclasses.dataclass
class ParameterResult:
    """One fitted physical parameter: value, 95 % interval and whether to trust it."""

    name: str
    value: float
    ci_low: float
    ci_high: float
    nominal: float
    identifiable: bool
    reason: str
    unit: str
    group: str

    def as_dict(self) -> dict:
        return {"value": self.value, "ci_low": self.ci_low, "ci_high": self.ci_high,
                "nominal": self.nominal, "identifiable": self.identifiable,
                "reason": self.reason, "unit": self.unit, "group": self.group}




def central_jacobian(prob: Problem, pd: sysid.ParameterDict, steps: np.ndarray
                     ) -> np.ndarray:
    """Central-difference Jacobian of the normalised residuals at ``pd``'s decision vector,
    for its first ``len(steps)`` variables with those steps (one batched evaluation)."""
    x = pd.as_vector()
    m = len(steps)
    xs = np.repeat(x[:, None], 2 * m, axis=1)
    cols = np.arange(m)
    xs[cols, 2 * cols] += steps
    xs[cols, 2 * cols + 1] -= steps
    with quiet():
        rs, _, _ = prob.residual_fn(xs, pd.copy())
    rr = np.concatenate([np.asarray(v).reshape(-1, 2 * m) for v in rs])
    return (rr[:, 0::2] - rr[:, 1::2]) / (2 * np.asarray(steps))


def unexcited(prob: Problem) -> list[str]:
    """The physical parameters the recordings do not excite at the nominal model."""
    jac = central_jacobian(prob, prob.params, np.full(len(prob.names), FD_STEP))
    norms = np.linalg.norm(jac, axis=0)
    top = float(norms.max()) if norms.size else 0.0
    return [n for n, v in zip(prob.names, norms, strict=True) if v <= UNEXCITED * top]


def envelope_steps(x: np.ndarray, k: int, bounces: bool = False) -> np.ndarray:
    """Finite-difference steps that follow the cost's envelope at decision vector ``x``
    (``k`` physical variables first): ``COARSE_FD_STEP`` (relative) on the physical
    parameters, which straddles the small jumps of a contact that comes and goes between
    physics steps; on the start nuisance ``FD_STEP`` (relative), or for ball fits with
    bounces the larger launch step of ``RAGGED_STEPS`` (mm, cm/s)."""
    relative = np.maximum(np.abs(x), 1.0)  # scipy's relative steps, as the fit used
    nuisance = (np.full(len(x) - k, RAGGED_STEPS[-1]) if bounces
                else FD_STEP * relative[k:])
    return np.r_[COARSE_FD_STEP * relative[:k], nuisance]


def wider(own: tuple[dict[str, ParameterResult], np.ndarray, np.ndarray],
          envelope: tuple[dict[str, ParameterResult], np.ndarray, np.ndarray]
          ) -> tuple[dict[str, ParameterResult], np.ndarray, np.ndarray]:
    """Per parameter the wider of two :func:`intervals` results (the fit's own Jacobian's
    and the envelope's, :func:`envelope_steps`), with the envelope's correlation and
    covariance.

    The fit's own Jacobian (``FD_STEP``) also differentiates the small jumps of a contact
    that comes and goes between physics steps (a caster under a robot's step), which
    inflate its columns: measured on box draw 2 of the wheels at 1 mm, at the fit's optimum
    the robot mass's interval was +-0.46 % from the fit's Jacobian, +-0.57 % from central
    differences at the same step and +-0.92 % at steps of 1e-2 and 3e-2 (kv: +-0.50,
    0.71, 0.87, 0.87 %)."""
    res_own, _, _ = own
    res_env, corr, cov = envelope
    out = {}
    for name, p in res_own.items():
        q = res_env[name]
        out[name] = q if (q.ci_high - q.ci_low) > (p.ci_high - p.ci_low) else p
    return out, corr, cov


def flag(results: Iterable[ParameterResult], why: str) -> None:
    """Mark these parameter results not identifiable, adding ``why`` to their reasons."""
    for p in results:
        p.identifiable = False
        p.reason = f"{p.reason}; {why}" if p.reason else why


def flag_ragged(prob: Problem, opt_params: sysid.ParameterDict,
                results: dict[str, ParameterResult], bounces: bool = False,
                envelope: np.ndarray | None = None) -> None:
    """Flag the physical parameters of a fit (to noisy data, or noise-free data not
    reproduced exactly) whose interval is not to be trusted because the cost is ragged: the
    intervals from central-difference Jacobians with different finite-difference steps
    differ by more than ``RAGGED_RATIO``. On a smooth cost they agree (the coast-downs and
    the stand: within 10 %).  A flagged parameter reports the widest of these intervals
    (never a narrower one than the fit's own).

    Ball fits with bounces (``bounces``) compare four step sets: the fit's own
    (``FD_STEP`` on every decision variable, as the Gauss-Newton's Jacobian), the launch
    steps ``RAGGED_STEPS`` (mm, cm/s) with the physical ones at ``FD_STEP``, and the
    envelope (``COARSE_FD_STEP`` on the physical ones, the larger launch step).  The cost
    is a saw-tooth in the launch (a bounce starts in whichever physics step the ball first
    touches, see :func:`irss_mj.identification.fitting.ball_start_staged`); with
    noise a neighbouring tooth fits as well, a physics step's travel away, and the
    restitution moves with it (0.5 mm noise, two shots at a robot: +14 % with an interval
    of +-6 %).  The fit's own Jacobian sees one piece: measured on two box draws at 1 mm,
    rolling friction +-0.06 % and +-0.04 % there (errors -0.45 % and -0.08 %) against
    +-0.36 % and +-0.57 % on the envelope; the launch steps alone left it unflagged.

    Other fits compare three: every step ``FD_STEP``, a tenth of it, and the envelope
    (:func:`envelope_steps`). The reported interval is already the wider of the fit's own
    and the envelope's (:func:`wider`); a flagged parameter gets the widest of all. Floor
    wheel fits can land where a caster's touch comes and goes between physics steps
    (measured: kv's Jacobian column 54, 419, 91 at steps 1e-2, 1e-3, 1e-4 at one seed's
    optimum, 86 at every step at another's); there the kv interval was 0.8 % wide with the
    truth 3.8 % away; or where a motor reaches or leaves its force limit one physics step
    earlier (implicitfast's velocity derivative switches there; ``docs/sysid.md``).
    ``envelope``: the Jacobian at :func:`envelope_steps` where the caller
    already has it (not evaluated again).
    """
    k = len(prob.names)
    x = opt_params.as_vector()
    n = len(x)
    relative = np.maximum(np.abs(x), 1.0)  # scipy's relative steps, as the fit used
    if bounces:
        own = FD_STEP * relative
        step_sets = [own] + [np.r_[own[:k], np.full(n - k, h)] for h in RAGGED_STEPS]
        step_sets.append(envelope_steps(x, k, bounces=True))
    else:
        step_sets = [np.full(n, FD_STEP), np.full(n, FD_STEP / 10), envelope_steps(x, k)]
    halves = []
    for j, steps in enumerate(step_sets):
        last = j == len(step_sets) - 1  # the envelope: the caller's Jacobian when given
        jac = (envelope if last and envelope is not None
               else central_jacobian(prob, opt_params, steps))
        # interval half-widths up to a common factor (the pseudo-inverse: a near-null
        # direction elsewhere must not make every interval infinite)
        halves.append(np.sqrt(np.clip(np.diag(np.linalg.pinv(jac.T @ jac))[:k], 0, None)))
    halves = np.array(halves)
    ratio = halves.max(axis=0) / np.maximum(halves.min(axis=0), 1e-300)
    # the reported interval is the wider of the fit's own (set 0) and the envelope's (last)
    reported = np.maximum(halves[0], halves[-1])
    widen = halves.max(axis=0) / np.maximum(reported, 1e-300)
    for j, name in enumerate(prob.names):
        if ratio[j] > RAGGED_RATIO:
            p = results[name]
            why = ("a bounce starts in whichever physics step the ball first touches"
                   if bounces else
                   "a contact comes and goes, or a motor reaches or leaves its force "
                   "limit, one physics step earlier or later")
            if widen[j] > 1 and math.isfinite(p.ci_low) and math.isfinite(p.ci_high):
                p.ci_low = p.value - widen[j] * (p.value - p.ci_low)
                p.ci_high = p.value + widen[j] * (p.ci_high - p.value)
            flag([p], f"the cost is ragged (intervals change {ratio[j]:.1f}x with the "
                 f"finite-difference step: {why}; the widest is given); "
                 + ("value and interval unreliable" if prob.noise_free else
                    "with noisy data value and interval unreliable"))


def flag_noisy_bounces(results: Iterable[ParameterResult]) -> None:
    """Flag contact parameters (restitution) fitted to noisy bounces.

    A bounce starts in the physics step where the ball first touches, so the cost has a
    basin for each step the arrival can fall in; with noise the launch's phase within a
    step is not pinned by the samples before the contact, a neighbouring basin fits as
    well and the restitution moves with it.  No local test sees it: measured on two box
    draws at 1 mm noise, the truth with its true launches cost 22 and 83 less than the
    fit's optimum (residual variance 0.95 and 1.05, so "at the noise"), wall damping was
    -15 % and -10 % off and its interval (+-7 % and +-5 % from the fit's Jacobian, 3 to
    12 % at any finite-difference step up to 1 mm and 3 %) missed the truth by 1.5 to 3.5
    half-widths."""
    flag(results, "fitted to noisy bounces: a bounce starts in whichever physics step the "
         "ball first touches, so the cost has one basin per step of the arrival and a "
         "neighbouring one fits the noise as well (no local test sees it); value and "
         "interval unreliable")


def intervals(prob: Problem, opt_params: sysid.ParameterDict, res: Sequence[np.ndarray],
              jac: np.ndarray
              ) -> tuple[dict[str, ParameterResult], np.ndarray, np.ndarray]:
    """95% intervals (toolbox), with the residual variance floored at 1: residuals are in
    units of the declared noise (or the 0.1 mm floor), so a noise-free fit is judged by what
    such a sensor could resolve rather than by its round-off."""
    r = np.concatenate([np.asarray(v).ravel() for v in res])
    n, p = r.size, jac.shape[1]
    s2 = float(r @ r) / max(n - p, 1)
    cov, half = sysid.calculate_intervals([r], jac)
    half = np.asarray(half, float)
    cov = np.asarray(cov, float)
    # calculate_intervals gives every parameter an infinite interval as soon as one
    # direction is null (its eigenvector test leaks at round-off); keep infinity only for
    # parameters that carry weight in a null direction and use the pseudo-inverse for the
    # others.
    lam, vec = np.linalg.eigh(jac.T @ jac)
    null = lam <= NULL_EIGENVALUE * max(lam.max(), 1e-300)
    null_weight = (vec[:, null] ** 2).sum(axis=1)
    if null.any():
        inv = (vec[:, ~null] / lam[~null]) @ vec[:, ~null].T
        cov = s2 * inv
        tq = t_quantile(n - p)
        half = np.where(null_weight > 1e-2, np.inf, np.sqrt(np.clip(np.diag(cov), 0, None)) * tq)
    scale = math.sqrt(max(s2, 1.0) / s2) if s2 > 0 else 1.0
    half = half * scale
    cov = cov * scale**2
    k = len(prob.names)
    # With the noise declared by every recording the residual variance should be ~1; with
    # an unknown noise (e.g. the magnetic sensor's) it is the noise's estimate instead.
    declared = prob.noise_declared
    sd = np.sqrt(np.clip(np.diag(cov)[:k], 1e-300, None))
    corr = cov[:k, :k] / np.outer(sd, sd)
    # A direction the data cannot see (scaled Hessian nearly singular) shows as a near-null
    # eigenvector; its parameters get an infinite interval from calculate_intervals.
    out = {}
    for j, name in enumerate(prob.names):
        p_reg = registry.get_parameter(name)
        scale_val = float(opt_params[name].value[0])
        nom = prob.nominal[name]
        value = scale_val * nom
        h = float(half[j]) * nom
        rel = h / abs(value) if value else math.inf
        others = np.abs(np.delete(corr[j], j)) if k > 1 else np.zeros(1)
        max_corr = float(np.nanmax(others)) if others.size else 0.0
        reasons = []
        if not math.isfinite(rel):
            reasons.append("near-null direction (no sensitivity)")
        elif rel > MAX_RELATIVE_INTERVAL:
            reasons.append(f"95% interval +-{100 * rel:.0f}% of the value")
        if max_corr > MAX_CORRELATION:
            partner = prob.names[[i for i in range(k) if i != j][int(np.nanargmax(others))]]
            reasons.append(f"correlation {max_corr:.4f} with {partner}")
        if declared and s2 > RESIDUAL_VARIANCE_WARN:  # a poor fit pins nothing down
            reasons.append(f"the fit does not explain the data (residual variance {s2:.3g} x "
                           "the noise): value and interval unreliable")
        out[name] = ParameterResult(
            name, value, value - h if math.isfinite(h) else -math.inf,
            value + h if math.isfinite(h) else math.inf, nom, not reasons,
            "; ".join(reasons), p_reg.unit, p_reg.group)
    return out, corr, cov


def flag_nonlinear(prob: Problem, opt_params: sysid.ParameterDict, cost: float,
                   cov: np.ndarray, scale: float, results: dict[str, ParameterResult]
                   ) -> None:
    """Flag parameters whose linearised 95% interval is too narrow for the actual cost.

    Moving parameter j to the end of its interval, z sigma_j, with every other decision
    variable along the covariance's regression on it (the linearised profile: cov[:, j] /
    sigma_j), raises a quadratic cost by exactly z^2 * ``scale``. Where the cost rises by
    less than ``NONLINEAR_RATIO`` of that, the data allow the parameter further out than
    the interval says.  Measured on floor-only wheel fits (kv, mass, tau; 0.5 mm noise, 10
    seeds): the kv interval held the truth 6 times in 10, and its width swung between
    0.8 % and 5.7 % of the value from seed to seed as tau, poorly determined, landed.
    """
    x = opt_params.as_vector()
    z = t_quantile(max(prob.n_residuals() - len(x), 1))
    lo, hi = opt_params.get_bounds()
    cols, which = [], []
    for j, name in enumerate(prob.names):
        sd = math.sqrt(cov[j, j]) if cov[j, j] > 0 else math.inf
        if not results[name].identifiable or not math.isfinite(sd):
            continue
        d = z * cov[:, j] / sd
        for sign in (1.0, -1.0):
            end = x + sign * d
            if np.all((end >= lo) & (end <= hi)):  # an end past a bound: the bound holds it
                cols.append(end)
                which.append(j)
    if not cols:
        return
    rise = np.asarray(prob.cost(np.column_stack(cols)), float) - cost
    expected = z * z * scale
    for j in sorted(set(which)):
        r = min(rise[i] for i in range(len(which)) if which[i] == j) / expected
        if r < NONLINEAR_RATIO:
            flag([results[prob.names[j]]], f"the cost is far from quadratic over the "
                  f"interval (at one end it rises {r:.2f} x what the linearisation "
                  "predicts): the data allow values outside it")


def t_quantile(dof: int, alpha: float = 0.05) -> float:
    """Two-sided Student-t quantile, as calculate_intervals uses."""
    return float(stdtrit(max(dof, 1), 1 - alpha / 2))

