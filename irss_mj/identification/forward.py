"""The forward model of one recorded sequence.

Where everything starts (robots settled on the floor, the ball launched rolling or
sliding), the 60 Hz commands held over the physics steps, and the measured quantities
(robot pose, wheel encoder angles or ball position) at each sample, with the residual
scale of each measured column.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco import sysid

from irss_mj.identification.recording import MEASURED_ROBOT, RecordedSequence
from irss_mj.identification.scenes import (
    SceneIndex,
    settled_state,
    with_ball,
    with_wheel_angles,
    yaw,
)

#: Noise floor (m) used to weight residuals and to judge identifiability when a recording
#: declares no noise: what a very good sensor (0.1 mm) could resolve.
POSITION_FLOOR_M = 1e-4
#: Angle noise floor (rad) of wheel encoders that declare no noise (about a 1000-line
#: quadrature encoder's resolution).
ENCODER_FLOOR_RAD = 1e-3
#: Coil spacing (m) that turns a position sigma into a heading sigma, sigma_p sqrt(2) / b
#: (models/robot.xml).
COIL_SPACING_M = 0.065


def control_series(model: mujoco.MjModel, seq: RecordedSequence) -> sysid.TimeSeries:
    """The sequence's commands held (zero-order) over every physics step: ``n + 1`` rows for
    ``n`` steps (the toolbox drops the last), opponent motors at zero."""
    dt = model.opt.timestep
    n = int(round(seq.time[-1] / dt))
    times = np.arange(n + 1) * dt
    k = np.clip(np.searchsorted(seq.time, times + 1e-6 * dt, side="right") - 1, 0, None)
    ctrl = np.zeros((n + 1, model.nu))
    idx = SceneIndex.of(model)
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
    idx = SceneIndex.of(model)
    cols = []
    for c in chans or _default_channels(kind):
        if c == "pose":
            qa = idx.robots[MEASURED_ROBOT][0]
            cols += [qpos[:, qa], qpos[:, qa + 1], yaw(qpos[:, qa + 3:qa + 7])]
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

