"""System identification of wheel and ball parameters, built on ``mujoco.sysid``.

The pieces the ``sysid`` workflows share:

- the *sysid scene*: the match scene with one robot per team (``ally0`` is measured, the
  other is parked) built through :mod:`irss_mj.scene` from the same XML;
- the *forward model* of one recorded sequence: where everything starts (robots settled
  on the floor, the ball launched rolling or sliding), the 60 Hz commands held over the
  physics steps, and the measured quantity (robot pose or ball position) at each sample;
- :func:`fit`: a ``mujoco.sysid`` problem (``ParameterDict`` with ``MjSpec`` modifiers,
  one ``ModelSequences`` holding every short sequence, ``build_residual_fn``) solved with a
  coarse quasi-random global search and then the toolbox's bounded Gauss-Newton
  (``optimize``), with intervals from ``calculate_intervals`` and an identifiability flag per
  parameter.

Physical parameters enter the optimiser as scale factors of their nominal values (so every
decision variable is of order 1).  Every sequence carries nuisance parameters for its
start, because a real log never knows it exactly: ball sequences the offsets of the
ball's launch position and velocity (first guess: a line through the first samples),
wheel sequences the offsets of the robot's start pose (first guess: the mean of the still
samples before the first command).  They are fitted with the physical parameters and
count in the intervals.

Wheel sequences may also measure the wheel encoders, and may be run on a *stand*: the
robot clamped above the floor with its wheels spinning free (``mount: "stand"`` in the
recording).  On the floor, gain, damping and the inertias enter the motion almost only as
ratios (of the robot's effective mass); on the stand the robot's mass drops out and the
wheel's own inertia (known from its geometry) is the yardstick, so stand runs pin down
``wheel.kv``, ``wheel.tau``, ``wheel.damping`` and ``wheel.armature`` and floor runs then
``robot.mass``.  Stand sequences are simulated in the sysid scene with the measured robot's
free joint removed (a second ``ModelSequences`` on that spec), and their encoders' zero is a
nuisance parameter.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence

import mujoco
import numpy as np
from absl import logging as absl_logging
from mujoco import sysid
from scipy.stats import qmc

from irss_mj import params as registry
from irss_mj.recording import MEASURED_ROBOT, MOUNTS, RecordedSequence, Recording
from irss_mj.scene import SceneConfig, build_spec

#: Robots settle on their wheels for this long (zero command) before a sequence starts.
SETTLE_S = 0.25
#: Noise floor (m) used to weight residuals and to judge identifiability when a recording
#: declares no noise: what a very good sensor (0.1 mm) could resolve.
POSITION_FLOOR_M = 1e-4
#: Angle noise floor (rad) of wheel encoders that declare no noise (about a 1000-line
#: quadrature encoder's resolution).
ENCODER_FLOOR_RAD = 1e-3
#: How far above the floor the stand holds the robot (m): its wheels touch nothing.
STAND_HEIGHT_M = 0.05
#: The stand scene steps this many times per match physics step, with the Euler
#: integrator.  A free wheel's servo settles in I / (kv r^2) = 1.3 ms, about one match
#: step; at that step ``implicitfast`` switches between two very different updates as the
#: motor enters and leaves its force limit (MuJoCo drops a clamped actuator's velocity
#: derivative), so the rollout jumps with the parameters (measured: the finite-difference
#: Jacobian of the armature changed 6x with the step).  At 1/8 of the step, Euler resolves
#: the servo (dt / tau = 0.1) and the rollout is smooth.
STAND_SUBSTEPS = 8
#: Coil spacing (m) that turns a position sigma into a heading sigma, sigma_p sqrt(2) / b
#: (DESIGN.md section 4; models/robot.xml).
COIL_SPACING_M = 0.065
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
#: Fit range of each physical parameter: nominal / FIT_RANGE .. nominal * FIT_RANGE, inside
#: the registry's limits; the global search looks within nominal / GLOBAL_RANGE .. * it.
FIT_RANGE = 10.0
GLOBAL_RANGE = 3.0
#: Finite-difference step on the scaled decision variables (contact solves are converged to
#: ~1e-10, so the default sqrt(eps) step would differentiate solver noise).
FD_STEP = 1e-3
#: The toolbox's scipy backend (bounded trust-region Gauss-Newton) with its batched MuJoCo
#: finite-difference Jacobian and Jacobian column scaling.  Measured on the wheel problem:
#: it converged to round-off in 9 evaluations where the "mujoco" backend's
#: Levenberg-Marquardt stalled at 1% (its regulariser climbed and it stopped on
#: insufficient reduction).
OPTIMIZER = {"optimizer": "scipy_parallel_fd", "diff_step": FD_STEP, "x_scale": "jac"}
#: Samples kept clear of a ball's first contact in the launch fit (the first guess of the
#: launch, from which the contact time is predicted, is off by a sample or so).
FREE_ROLL_MARGIN = 2
#: The raggedness test of ball fits with bounces (:func:`_flag_ragged`): launch steps (mm,
#: cm/s), the largest ratio of intervals that still counts as smooth, and the residual
#: variance (in noise units) below which the fit is exact and the test is skipped.
RAGGED_STEPS = (0.1, 1.0)
RAGGED_RATIO = 2.0
RAGGED_EXACT_FIT = 1e-6
#: Ball start nuisance: offsets in mm and cm/s, within these bounds.
NUISANCE_POS_MM = 30.0
NUISANCE_VEL_CMS = 30.0
NUISANCE_HEADING_MRAD = 100.0
NUISANCE_ENCODER_MRAD = 100.0


def sysid_spec(overrides: Mapping[str, float] | None = None, stand: bool = False
               ) -> mujoco.MjSpec:
    """The sysid scene: one robot per team and the ball, with parameter overrides.  With
    ``stand`` the measured robot is fixed :data:`STAND_HEIGHT_M` above its kickoff spot (its
    free joint removed), wheels spinning free."""
    spec = build_spec(SceneConfig(n_ally=1, n_opponent=1, overrides=dict(overrides or {})))
    if stand:
        root = spec.joint(f"{MEASURED_ROBOT}/root")
        body = root.parent
        spec.delete(root)
        body.pos = [body.pos[0], body.pos[1], body.pos[2] + STAND_HEIGHT_M]
        spec.option.timestep /= STAND_SUBSTEPS
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
        # Nothing touches anything on the stand: the parked robot and the ball stay where
        # they are without contacts or gravity (a wheel spinning about its own centre of
        # mass feels neither), and the rollout costs a third as much.
        spec.option.disableflags |= (mujoco.mjtDisableBit.mjDSBL_CONTACT
                                     | mujoco.mjtDisableBit.mjDSBL_GRAVITY)
    return spec


# ---- forward model of one sequence ---------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class _Index:
    #: name -> (qpos adr, dof adr) of the free joint, for the robots that have one (the
    #: measured robot on a stand has none)
    robots: dict[str, tuple[int, int]]
    ball_qpos: int
    ball_dof: int
    ctrl: tuple[int, int]  # measured robot's left, right actuator ids
    wheels: tuple[int, int]  # qpos adr of the measured robot's left, right wheel joints
    ball_radius: float

    @classmethod
    def of(cls, model: mujoco.MjModel) -> _Index:
        robots = {}
        for name in ("ally0", "opponent0"):
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{name}/root")
            if j >= 0:
                robots[name] = (int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j]))
        ball = model.joint("ball")
        ctrl = (model.actuator(f"{MEASURED_ROBOT}/wheel_left").id,
                model.actuator(f"{MEASURED_ROBOT}/wheel_right").id)
        wheels = (int(model.joint(f"{MEASURED_ROBOT}/wheel_left").qposadr[0]),
                  int(model.joint(f"{MEASURED_ROBOT}/wheel_right").qposadr[0]))
        return cls(robots, int(ball.qposadr[0]), int(ball.dofadr[0]), ctrl, wheels,
                   float(model.geom("ball").size[0]))


def _yaw(quat: np.ndarray) -> np.ndarray:
    w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def settled_state(model: mujoco.MjModel, robots: Mapping[str, Sequence[float]],
                  ball_xy: Sequence[float]) -> np.ndarray:
    """Full physics state (time 0) with the robots placed at rest, settled on their wheels
    for :data:`SETTLE_S`, and the ball at rest at ``ball_xy``."""
    idx = _Index.of(model)
    data = mujoco.MjData(model)
    parked = {"ally0": (-0.6, 0.5, 0.0), "opponent0": (0.6, -0.5, np.pi)}
    for name, (qa, _) in idx.robots.items():
        x, y, th = robots.get(name, parked[name])
        data.qpos[qa:qa + 7] = [x, y, 0.0, math.cos(th / 2), 0.0, 0.0, math.sin(th / 2)]
    b = idx.ball_qpos
    data.qpos[b:b + 7] = [ball_xy[0], ball_xy[1], idx.ball_radius, 1, 0, 0, 0]
    mujoco.mj_forward(model, data)
    mujoco.mj_step(model, data, int(round(SETTLE_S / model.opt.timestep)))
    data.time = 0.0
    return get_state(model, data)


def get_state(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    return state


def with_ball(model: mujoco.MjModel, state: np.ndarray, xy: Sequence[float],
              velocity: Sequence[float], spin: str) -> np.ndarray:
    """``state`` with the ball on the floor at ``xy`` moving at ``velocity``: rolling
    (spin z x v / r) or sliding (no spin)."""
    idx = _Index.of(model)
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    mujoco.mj_setState(model, data, state, spec)
    b, bv, r = idx.ball_qpos, idx.ball_dof, idx.ball_radius
    vx, vy = float(velocity[0]), float(velocity[1])
    data.qpos[b:b + 7] = [xy[0], xy[1], r, 1.0, 0.0, 0.0, 0.0]
    w = (-vy / r, vx / r) if spin == "rolling" else (0.0, 0.0)
    data.qvel[bv:bv + 6] = [vx, vy, 0.0, w[0], w[1], 0.0]
    return get_state(model, data)


def shifted_robot(model: mujoco.MjModel, state: np.ndarray, dx: float, dy: float,
                  dheading: float) -> np.ndarray:
    """``state`` with the measured robot moved by (dx, dy) and turned by ``dheading`` about
    the vertical (it is at rest, so only its pose changes)."""
    if dx == dy == dheading == 0.0:
        return state
    idx = _Index.of(model)
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    mujoco.mj_setState(model, data, state, spec)
    qa = idx.robots[MEASURED_ROBOT][0]
    data.qpos[qa] += dx
    data.qpos[qa + 1] += dy
    turn = np.array([math.cos(dheading / 2), 0.0, 0.0, math.sin(dheading / 2)])
    q = np.empty(4)
    mujoco.mju_mulQuat(q, turn, data.qpos[qa + 3:qa + 7].copy())
    data.qpos[qa + 3:qa + 7] = q
    return get_state(model, data)


def with_wheel_angles(model: mujoco.MjModel, state: np.ndarray,
                      angles: Sequence[float]) -> np.ndarray:
    """``state`` with the measured robot's wheel joints at ``angles`` (rad, left, right)."""
    idx = _Index.of(model)
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    mujoco.mj_setState(model, data, state, spec)
    data.qpos[idx.wheels[0]], data.qpos[idx.wheels[1]] = float(angles[0]), float(angles[1])
    return get_state(model, data)


def control_series(model: mujoco.MjModel, seq: RecordedSequence) -> sysid.TimeSeries:
    """The sequence's commands held (zero-order) over every physics step: ``n + 1`` rows for
    ``n`` steps (the toolbox drops the last), opponent motors at zero."""
    dt = model.opt.timestep
    n = int(round(seq.time[-1] / dt))
    times = np.arange(n + 1) * dt
    k = np.clip(np.searchsorted(seq.time, times + 1e-6 * dt, side="right") - 1, 0, None)
    ctrl = np.zeros((n + 1, model.nu))
    idx = _Index.of(model)
    ctrl[:, idx.ctrl[0]] = seq.control[k, 0]
    ctrl[:, idx.ctrl[1]] = seq.control[k, 1]
    return sysid.TimeSeries(times, ctrl, sysid.TimeSeries.compute_all_control_mapping(model))


#: Columns of each measured channel: the robot's pose (x, y, heading), its wheel encoders
#: (left, right) and the ball (x, y).
CHANNEL_WIDTH = {"pose": 3, "wheels": 2, "ball": 2}


def _default_channels(kind: str) -> tuple[str, ...]:
    """What a recording of ``kind`` measures when nothing else is said."""
    return ("pose",) if kind == "wheels" else ("ball",)


def channels(kind: str, seq: RecordedSequence) -> tuple[str, ...]:
    """What a sequence measures, in column order: ``("ball",)`` for ball sequences; for
    wheel sequences ``"pose"`` (on the floor) and/or ``"wheels"`` (encoders)."""
    if kind == "ball":
        return ("ball",)
    return (("pose",) if seq.has_pose else ()) + (("wheels",) if seq.has_encoders else ())


def measured_of(kind: str, seq: RecordedSequence) -> np.ndarray:
    """The sequence's measurements (T, k), columns as :func:`channels`."""
    parts = {"pose": seq.robot_pose, "wheels": seq.wheel_angle, "ball": seq.ball_xy}
    return np.column_stack([parts[c] for c in channels(kind, seq)])


def predicted_of(kind: str, model: mujoco.MjModel, qpos: np.ndarray,
                 chans: Sequence[str] | None = None) -> np.ndarray:
    """Measured quantities from qpos rows (T, nq), columns as ``chans`` (default: the
    robot's pose for ``wheels``, the ball's x, y for ``ball``)."""
    idx = _Index.of(model)
    cols = []
    for c in chans or _default_channels(kind):
        if c == "pose":
            qa = idx.robots[MEASURED_ROBOT][0]
            cols += [qpos[:, qa], qpos[:, qa + 1], _yaw(qpos[:, qa + 3:qa + 7])]
        elif c == "wheels":
            cols += [qpos[:, idx.wheels[0]], qpos[:, idx.wheels[1]]]
        else:
            cols += [qpos[:, idx.ball_qpos], qpos[:, idx.ball_qpos + 1]]
    return np.column_stack(cols)


def start_pose(seq: RecordedSequence) -> tuple[float, float, float]:
    """Mean measured pose over the still samples before the first command."""
    moving = np.flatnonzero(np.any(seq.control != 0.0, axis=1))
    n = int(moving[0]) if len(moving) else len(seq.time)
    p = seq.robot_pose[:max(n, 1)]
    th = math.atan2(np.sin(p[:, 2]).mean(), np.cos(p[:, 2]).mean())
    return float(p[:, 0].mean()), float(p[:, 1].mean()), th


def ball_start(seq: RecordedSequence, n: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Ball position and velocity at t = 0 from a line through the first ``n`` samples
    (before any bounce: a first guess that the fit refines)."""
    t, xy = seq.time[:n], seq.ball_xy[:n]
    coef = np.polyfit(t, xy, 1)
    return coef[1], coef[0]


def initial_state(model: mujoco.MjModel, kind: str, seq: RecordedSequence,
                  ball: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Where a sequence starts.  Wheels: every robot settled, the measured one at its mean
    still pose (or on the stand), its wheels at the first encoder reading.  Ball: robots
    settled where the metadata says, the ball launched from ``ball`` (position, velocity;
    default :func:`ball_start`) with the sequence's spin."""
    robots = dict(seq.robots)
    if kind == "wheels":
        if seq.has_pose:
            robots[MEASURED_ROBOT] = start_pose(seq)
        state = settled_state(model, robots, seq.ball)
        if seq.has_encoders:
            state = with_wheel_angles(model, state, seq.wheel_angle[0])
        return state
    state = settled_state(model, robots, (0.0, 0.6))
    xy, v = ball if ball is not None else ball_start(seq)
    return with_ball(model, state, xy, v, seq.ball_spin or "rolling")


def sigmas(kind: str, noise_m: float | None, chans: Sequence[str] | None = None,
           encoder_noise_rad: float | None = None) -> np.ndarray:
    """Per-column residual scale: position noise (floored at :data:`POSITION_FLOOR_M`), for
    poses the heading noise of two coils ``COIL_SPACING_M`` apart, for encoders their angle
    noise (floored at :data:`ENCODER_FLOOR_RAD`)."""
    s = max(float(noise_m or 0.0), POSITION_FLOOR_M)
    e = max(float(encoder_noise_rad or 0.0), ENCODER_FLOOR_RAD)
    per = {"pose": [s, s, math.sqrt(2.0) * s / COIL_SPACING_M], "wheels": [e, e],
           "ball": [s, s]}
    return np.array([v for c in chans or _default_channels(kind) for v in per[c]])


def simulate(model: mujoco.MjModel, kind: str, seq: RecordedSequence,
             state0: np.ndarray, chans: Sequence[str] | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
    """Roll a sequence out from ``state0``; returns (qpos at every physics step (n, nq),
    measured quantities ``chans`` (default :func:`channels`) at the sequence's sample times
    (T, k), first row the start)."""
    ctrl = control_series(model, seq)
    traj = sysid.sysid_rollout(model, mujoco.MjData(model), ctrl, state0)[0]
    qpos = traj.state.data[:, 1:1 + model.nq]
    q0 = state0[1:1 + model.nq][None]
    rows = np.rint(seq.time / model.opt.timestep).astype(int) - 1
    allq = np.vstack([q0, qpos])
    return qpos, predicted_of(kind, model, allq[rows + 1],
                              chans if chans is not None else channels(kind, seq))


# ---- the sysid problem ------------------------------------------------------------------

@dataclasses.dataclass
class ParameterResult:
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


class Problem:
    """A ``mujoco.sysid`` problem over some recordings of one kind.

    Args:
      recordings: recordings of one kind (``wheels`` or ``ball``).
      names: physical parameters to fit (default: the kind's group of
        :data:`irss_mj.params.SYSID_PARAMETERS`).
      nominal: overrides of the starting model (default: the models' own values).
    """

    def __init__(self, recordings: Sequence[Recording], names: Sequence[str] | None = None,
                 nominal: Mapping[str, float] | None = None, n_threads: int | None = None,
                 select: Callable[[RecordedSequence], bool] | None = None):
        kinds = {r.kind for r in recordings}
        if len(kinds) != 1:
            raise ValueError(f"recordings of one kind needed, got {sorted(kinds)}")
        self.kind = kinds.pop()
        self.names = list(names or registry.SYSID_PARAMETERS[self.kind])
        for n in self.names:
            registry.get_parameter(n)
        self.spec = sysid_spec(nominal)
        self.nominal = {n: registry.get_parameter(n).get(self.spec) for n in self.names}
        self.model0 = self.spec.compile()
        picked: list[tuple[RecordedSequence, Recording]] = []
        for rec in recordings:
            for seq in rec.sequences():
                if select is None or select(seq):
                    picked.append((seq, rec))
        if not picked:
            raise ValueError("no sequences to fit")
        # Floor sequences first, then stand ones: the order of the residuals (one
        # ModelSequences per mount, each on its own scene).
        picked.sort(key=lambda sr: MOUNTS.index(sr[0].mount))
        self.sequences: list[RecordedSequence] = [sq for sq, _ in picked]
        self.noise: list[float | None] = [r.noise_m for _, r in picked]
        self.encoder_noise: list[float | None] = [r.encoder_noise_rad for _, r in picked]
        self.channels = [channels(self.kind, sq) for sq in self.sequences]
        #: One scene per mount in use: the match's (floor) and the stand's.
        self.specs = {"floor": self.spec}
        self.models0 = {"floor": self.model0}
        if any(sq.on_stand for sq in self.sequences):
            self.specs["stand"] = sysid_spec(nominal, stand=True)
            self.models0["stand"] = self.specs["stand"].compile()
        self.params = sysid.ParameterDict()
        for n in self.names:
            self.params.add(self._physical(n))
        self._nuisance: list[tuple[str, ...]] = []
        self._ball0: list[tuple[np.ndarray, np.ndarray]] = []
        self._initial: list[np.ndarray] = []
        self._sensordata: list[sysid.TimeSeries] = []
        by_mount: dict[str, tuple[list, list, list, list]] = {}
        for i, seq in enumerate(self.sequences):
            model = self.models0[seq.mount]
            if self.kind == "ball":
                self._ball0.append(ball_start(seq))
                bounds = (NUISANCE_POS_MM, NUISANCE_POS_MM, NUISANCE_VEL_CMS, NUISANCE_VEL_CMS)
                cols = ("x0", "y0", "vx0", "vy0")
            else:  # start pose offsets (mm, mm, mrad) from the still samples' mean; the
                # encoders' zero offsets (mrad) from their first reading
                bounds, cols = (), ()
                if seq.has_pose:
                    bounds += (NUISANCE_POS_MM, NUISANCE_POS_MM, NUISANCE_HEADING_MRAD)
                    cols += ("x0", "y0", "heading0")
                if seq.has_encoders:
                    bounds += (NUISANCE_ENCODER_MRAD, NUISANCE_ENCODER_MRAD)
                    cols += ("left0", "right0")
            names_i = tuple(f"seq{i}.{c}" for c in cols)
            for c, bound in zip(names_i, bounds, strict=True):
                self.params.add(sysid.Parameter(c, 0.0, -bound, bound))
            self._nuisance.append(names_i)
            state = initial_state(model, self.kind, seq,
                                  self._ball0[i] if self._ball0 else None)
            meas = measured_of(self.kind, seq)
            ts = sysid.TimeSeries(
                seq.time[1:].copy(), meas[1:].copy(),
                {"measured": (sysid.SignalType.CustomObs, np.arange(meas.shape[1]))})
            self._initial.append(state)
            self._sensordata.append(ts)
            group = by_mount.setdefault(seq.mount, ([], [], [], []))
            for lst, v in zip(group, (seq.name, state, control_series(model, seq), ts),
                              strict=True):
                lst.append(v)
        self._seq_of = {id(st): i for i, st in enumerate(self._initial)}
        #: While True, residuals count only the free roll before each ball's first contact.
        self.free_roll_only = False
        self._free_roll: list[int] | None = None
        self._sigma = [sigmas(self.kind, nz, ch, en) for nz, ch, en in
                       zip(self.noise, self.channels, self.encoder_noise, strict=True)]
        self._models: dict[tuple, mujoco.MjModel] = {}
        with _quiet():
            #: The toolbox's groups: one ``ModelSequences`` per mount in use (``mounts``),
            #: floor first.
            self.mounts = [mount for mount in MOUNTS if mount in by_mount]
            self.model_sequences = [
                sysid.ModelSequences(
                    f"irss_mj_{self.kind}" + ("" if mount == "floor" else f"_{mount}"),
                    self.specs[mount], *by_mount[mount], allow_missing_sensors=True)
                for mount in self.mounts]
        self.residual_fn = sysid.build_residual_fn(
            models_sequences=self.model_sequences, build_model=self.build_model,
            modify_residual=self._modify_residual, custom_rollout=self._rollout,
            resample_true=False, n_threads=n_threads or os.cpu_count() or 1)

    # -- parameters --
    def _physical(self, name: str) -> sysid.Parameter:
        p = registry.get_parameter(name)
        nom = self.nominal[name]
        if nom > 0:
            lo, hi = max(p.min, nom / FIT_RANGE), min(p.max, nom * FIT_RANGE)
        else:
            raise ValueError(f"parameter {name!r} has nominal {nom:g}: a scale fit needs > 0")

        def modify(spec: mujoco.MjSpec, param: sysid.Parameter, _p=p, _nom=nom) -> None:
            _p.set(spec, float(param.value[0]) * _nom)

        return sysid.Parameter(name, 1.0, lo / nom, hi / nom, modifier=modify)

    def physical_values(self, pd: sysid.ParameterDict) -> dict[str, float]:
        return {n: float(pd[n].value[0]) * self.nominal[n] for n in self.names}

    def build_model(self, pd: sysid.ParameterDict, spec: mujoco.MjSpec) -> mujoco.MjModel:
        """Compile the candidate (cached: nuisance-only changes reuse the model)."""
        key = (id(spec), *(float(pd[n].value[0]) for n in self.names))
        model = self._models.get(key)
        for n in self.names:  # frozen ones too (validation holds them at given values)
            pd[n].apply_modifier(spec)
        if model is None:
            if len(self._models) > 256:
                self._models.clear()
            model = self._models[key] = spec.compile()
        return model

    # -- rollouts and residuals --
    def _start(self, model, i: int, pd: sysid.ParameterDict, base: np.ndarray) -> np.ndarray:
        if not self._nuisance[i]:
            return base
        if self.kind == "wheels":
            seq = self.sequences[i]
            off = [1e-3 * float(pd[c].value[0]) for c in self._nuisance[i]]
            state = shifted_robot(model, base, *off[:3]) if seq.has_pose else base
            if seq.has_encoders and any(off[-2:]):
                state = with_wheel_angles(model, state, seq.wheel_angle[0] + np.array(off[-2:]))
            return state
        dx, dy, dvx, dvy = (float(pd[c].value[0]) for c in self._nuisance[i])
        xy, v = self._ball0[i]
        return with_ball(model, base, xy + 1e-3 * np.array([dx, dy]),
                         v + 1e-2 * np.array([dvx, dvy]), self.sequences[i].ball_spin)

    def _rollout(self, models, datas, control_signal, initial_states, param_dicts,
                 rollout_signal_mapping, rollout_state_mapping, ctrl_mapping):
        i = self._seq_of[id(initial_states[0])]
        keys, unique = [], {}
        for m, pd in zip(models, param_dicts, strict=True):
            key = (id(m), tuple(float(pd[c].value[0]) for c in self._nuisance[i]))
            keys.append(key)
            if key not in unique:
                unique[key] = (m, self._start(m, i, pd, initial_states[0]))
        ms = [m for m, _ in unique.values()]
        trajs = sysid.sysid_rollout(
            ms, datas[:max(1, min(len(datas), len(ms)))], [control_signal[0]] * len(ms),
            [s for _, s in unique.values()], rollout_signal_mapping, rollout_state_mapping,
            ctrl_mapping)
        pos = {k: j for j, k in enumerate(unique)}
        return [trajs[pos[k]] for k in keys]

    def _modify_residual(self, params, pred_sensordata, measured_sensordata, model,
                         return_pred_all, state=None, **_):
        i = self._seq_of_times(measured_sensordata)
        rows = np.rint(measured_sensordata.times / model.opt.timestep).astype(int) - 1
        pred = predicted_of(self.kind, model, state[rows, 1:1 + model.nq], self.channels[i])
        res = measured_sensordata.data - pred
        if "pose" in self.channels[i]:
            res[:, 2] = wrap(res[:, 2])
        res = res / self._sigma[i]
        if self.free_roll_only:  # the launch fit: only samples before the first contact
            res = res.copy()
            res[self.free_roll_samples()[i]:] = 0.0
        ts = sysid.TimeSeries(measured_sensordata.times, pred,
                              measured_sensordata.signal_mapping)
        return res, ts, measured_sensordata

    def _seq_of_times(self, measured: sysid.TimeSeries) -> int:
        for i, ts in enumerate(self._sensordata):
            if ts is measured:
                return i
        raise RuntimeError("unknown sequence")

    def free_roll_samples(self) -> list[int]:
        """Ball sequences: how many residual rows (samples after the first) come before the
        ball's first contact with anything but the floor, with a margin of
        ``FREE_ROLL_MARGIN`` samples, in the nominal model from the first-guess launch."""
        if self._free_roll is None:
            m = self.model0
            ball = m.geom("ball").id
            floor = {g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE}
            out = []
            for i, seq in enumerate(self.sequences):
                d = mujoco.MjData(m)
                mujoco.mj_setState(m, d, self._initial[i],
                                   mujoco.mjtState.mjSTATE_FULLPHYSICS)
                t_contact = math.inf
                while d.time < seq.time[-1] and not math.isfinite(t_contact):
                    mujoco.mj_step(m, d)
                    for c in d.contact[:d.ncon]:
                        if ball in (c.geom1, c.geom2) and not {c.geom1, c.geom2} - {ball} <= floor:
                            t_contact = d.time
                            break
                first = int(np.searchsorted(seq.time, t_contact))  # first sample after it
                out.append(max(first - 1 - FREE_ROLL_MARGIN, 0))
            self._free_roll = out
        return self._free_roll

    def cost(self, x: np.ndarray) -> np.ndarray:
        """Sum of squared normalised residuals at one point (n,) or many (n, k)."""
        with _quiet():
            res, _, _ = self.residual_fn(x, self.params.copy())
        return sum((np.asarray(r) ** 2).sum(axis=0) for r in res)

    def _declared(self, i: int, channel: str) -> float | None:
        """The noise sigma sequence ``i``'s recording declares for ``channel``."""
        return self.encoder_noise[i] if channel == "wheels" else self.noise[i]

    @property
    def noise_free(self) -> bool:
        """Every measured channel of every sequence is declared noise-free."""
        return all(self._declared(i, c) == 0 for i, chs in enumerate(self.channels)
                   for c in chs)

    @property
    def noise_declared(self) -> bool:
        """Every measured channel's noise is known (else intervals use the residuals)."""
        return all(self._declared(i, c) is not None for i, chs in enumerate(self.channels)
                   for c in chs)

    def n_residuals(self) -> int:
        return sum((len(s.time) - 1) * sum(CHANNEL_WIDTH[c] for c in ch)
                   for s, ch in zip(self.sequences, self.channels, strict=True))


@contextlib.contextmanager
def _quiet():
    """Silence the toolbox's absl warnings (missing MjSensors: our observations are custom)
    and its optimiser's per-iteration printout."""
    old = absl_logging.get_verbosity()
    absl_logging.set_verbosity(absl_logging.ERROR)
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            yield
    finally:
        absl_logging.set_verbosity(old)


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
    held = _unexcited(prob)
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
        starts.append(_free_roll_start(prob, best_x, max_iters))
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
            with _quiet():
                opt_params, opt_result = sysid.optimize(
                    start, stage.residual_fn, verbose=False, max_iters=max_iters, **OPTIMIZER)
            x_phys = opt_params.as_vector()[:k]
            say(f"[{time.perf_counter() - t0:.1f} s] Gauss-Newton on {len(stage.sequences)} "
                f"sequences: cost {float(stage.cost(opt_params.as_vector())):.4g}")
        x = opt_params.as_vector()
        with _quiet():
            res, _, _ = prob.residual_fn(x, opt_params.copy())
        cost = float(sum((np.asarray(r) ** 2).sum() for r in res))
        if best is None or cost < best[0]:
            best = (cost, opt_params, opt_result, res)
    cost, opt_params, opt_result, res = best

    jac = np.asarray(opt_result.jac)
    results, corr, cov = _intervals(prob, opt_params, res, jac)
    s2 = cost / max(prob.n_residuals() - len(x), 1)  # residual variance, in noise units
    if s2 >= RAGGED_EXACT_FIT:
        _flag_ragged(prob, opt_params, results, bounces)
    _flag_nonlinear(prob, opt_params, cost, cov, max(s2, 1.0), results)
    if prob.noise_free and s2 > NOISE_FREE_RESIDUAL:
        _flag(results.values(), f"noise-free data not reproduced (residual RMS "
              f"{math.sqrt(s2):.2g} x the noise floor, {POSITION_FLOOR_M * 1e3:g} mm and "
              f"{ENCODER_FLOOR_RAD * 1e3:g} mrad): the fit stalled in a valley of traded-off "
              "parameters; value and interval unreliable")
    if getattr(opt_result, "status", 1) == 0:  # scipy: stopped at the evaluation limit
        _flag(results.values(), f"the optimiser stopped at its iteration limit ({max_iters}) "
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


#: A physical parameter whose residual sensitivity (central differences at the nominal
#: model) is below this fraction of the largest one is not excited by the recordings.
UNEXCITED = 1e-6


def _central_jacobian(prob: Problem, pd: sysid.ParameterDict, steps: np.ndarray
                      ) -> np.ndarray:
    """Central-difference Jacobian of the normalised residuals at ``pd``'s decision vector,
    for its first ``len(steps)`` variables with those steps (one batched evaluation)."""
    x = pd.as_vector()
    m = len(steps)
    xs = np.repeat(x[:, None], 2 * m, axis=1)
    cols = np.arange(m)
    xs[cols, 2 * cols] += steps
    xs[cols, 2 * cols + 1] -= steps
    with _quiet():
        rs, _, _ = prob.residual_fn(xs, pd.copy())
    rr = np.concatenate([np.asarray(v).reshape(-1, 2 * m) for v in rs])
    return (rr[:, 0::2] - rr[:, 1::2]) / (2 * np.asarray(steps))


def _unexcited(prob: Problem) -> list[str]:
    """The physical parameters the recordings do not excite at the nominal model."""
    jac = _central_jacobian(prob, prob.params, np.full(len(prob.names), FD_STEP))
    norms = np.linalg.norm(jac, axis=0)
    top = float(norms.max()) if norms.size else 0.0
    return [n for n, v in zip(prob.names, norms, strict=True) if v <= UNEXCITED * top]


def _flag(results, why: str) -> None:
    """Mark these parameter results not identifiable, adding ``why`` to their reasons."""
    for p in results:
        p.identifiable = False
        p.reason = f"{p.reason}; {why}" if p.reason else why


def _free_roll_start(prob: Problem, x: np.ndarray, max_iters: int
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
        with _quiet():
            launch, _ = sysid.optimize(pd, prob.residual_fn, verbose=False,
                                       max_iters=max_iters, **OPTIMIZER)
    finally:
        prob.free_roll_only = False
    full = x.copy()
    full[k:] = launch.as_vector()
    pd = prob.params.copy()
    pd.update_from_vector(full)
    for names in prob._nuisance:
        for c in names:
            pd[c].frozen = True
    pd.move_off_bounds()
    with _quiet():
        phys, _ = sysid.optimize(pd, prob.residual_fn, verbose=False, max_iters=max_iters,
                                 **OPTIMIZER)
    full[:k] = phys.as_vector()
    return full[:k].copy(), full


def _flag_ragged(prob: Problem, opt_params: sysid.ParameterDict,
                 results: dict[str, ParameterResult], bounces: bool = False) -> None:
    """Flag the physical parameters of a fit to noisy data whose interval is not to be
    trusted because the cost is ragged: the intervals from central-difference Jacobians
    with two finite-difference steps differ by more than ``RAGGED_RATIO``. On a smooth cost
    they agree (the coast-downs and the stand: within 10 %).

    Ball fits with bounces (``bounces``) vary the launch steps, ``RAGGED_STEPS`` (mm,
    cm/s): the cost is a saw-tooth in the launch (see :func:`_free_roll_start`). With
    noise-free data the fit lands on the tooth that reproduces the data exactly (cost ~0)
    and the value holds; with noise a neighbouring tooth fits as well, a physics step's
    travel away, and the restitution moves with it (0.5 mm noise, two shots at a robot:
    +14 % with an interval of +-6 %).

    Other fits vary every step, ``FD_STEP`` and a tenth of it. Floor wheel fits can land
    where a caster's touch comes and goes between physics steps (measured: kv's Jacobian
    column 54, 419, 91 at steps 1e-2, 1e-3, 1e-4 at one seed's optimum, 86 at every step
    at another's); there the kv interval was 0.8 % wide with the truth 3.8 % away.
    """
    k = len(prob.names)
    n = len(opt_params.as_vector())
    if bounces:
        step_sets = [np.r_[np.full(k, FD_STEP), np.full(n - k, h)] for h in RAGGED_STEPS]
    else:
        step_sets = [np.full(n, FD_STEP), np.full(n, FD_STEP / 10)]
    halves = []
    for steps in step_sets:
        jac = _central_jacobian(prob, opt_params, steps)
        # interval half-widths up to a common factor (the pseudo-inverse: a near-null
        # direction elsewhere must not make every interval infinite)
        halves.append(np.sqrt(np.clip(np.diag(np.linalg.pinv(jac.T @ jac))[:k], 0, None)))
    halves = np.array(halves)
    ratio = halves.max(axis=0) / np.maximum(halves.min(axis=0), 1e-300)
    for j, name in enumerate(prob.names):
        if ratio[j] > RAGGED_RATIO:
            why = ("a bounce starts in whichever physics step the ball first touches"
                   if bounces else "a contact comes and goes between physics steps")
            _flag([results[name]], f"the cost is ragged (intervals change {ratio[j]:.1f}x "
                  f"with the finite-difference step: {why}); with noisy data value and "
                  "interval unreliable")


def _intervals(prob: Problem, opt_params: sysid.ParameterDict, res, jac: np.ndarray):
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
        tq = sysid_t_quantile(n - p)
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


#: The quadratic-model check of the intervals (:func:`_flag_nonlinear`): a parameter is
#: flagged when, at either end of its 95% interval along the linearised profile, the cost
#: rises by less than this fraction of what the quadratic model predicts.
NONLINEAR_RATIO = 0.5


def _flag_nonlinear(prob: Problem, opt_params: sysid.ParameterDict, cost: float,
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
    z = sysid_t_quantile(max(prob.n_residuals() - len(x), 1))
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
            _flag([results[prob.names[j]]], f"the cost is far from quadratic over the "
                  f"interval (at one end it rises {r:.2f} x what the linearisation "
                  "predicts): the data allow values outside it")


def sysid_t_quantile(dof: int, alpha: float = 0.05) -> float:
    """Two-sided Student-t quantile, as calculate_intervals uses."""
    from scipy.special import stdtrit

    return float(stdtrit(max(dof, 1), 1 - alpha / 2))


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
        s0 = prob._start(model, i, pd, prob._initial[i])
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
    with _quiet():
        opt, _ = sysid.optimize(pd, prob.residual_fn, verbose=False, max_iters=max_iters,
                                **OPTIMIZER)
    return opt
