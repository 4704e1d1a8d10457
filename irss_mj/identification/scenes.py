"""The sysid scene and edits of its physics state.

The *sysid scene* is the match scene with one robot per team (``ally0`` is measured, the
other is parked) and the ball, built through :mod:`irss_mj.scene` from the same XML.  A
wheel sequence may run on a *stand*: the measured robot clamped above the floor, its free
joint removed, wheels spinning free (:func:`sysid_spec` with ``stand``).  The functions
here place robots and the ball in a full physics state (``mjSTATE_FULLPHYSICS``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence

import mujoco
import numpy as np

from irss_mj.identification.recording import MEASURED_ROBOT
from irss_mj.scene import SceneConfig, build_spec

#: Robots settle on their wheels for this long (zero command) before a sequence starts.
SETTLE_S = 0.25
#: How far above the floor the stand holds the robot (m): its wheels touch nothing.
STAND_HEIGHT_M = 0.05
#: The stand scene's own physics step (s), with the Euler integrator, whatever the match's
#: timestep.  A free wheel's servo settles in I / (kv r^2) = 1.3 ms, about one match
#: step; at that step ``implicitfast`` switches between two very different updates as the
#: motor enters and leaves its force limit (MuJoCo drops a clamped actuator's velocity
#: derivative), so the rollout jumps with the parameters (measured: the finite-difference
#: Jacobian of the armature changed 6x with the step).  At 1/7680 s Euler resolves the
#: servo (dt / tau = 0.1) and the rollout is smooth; the stand logs at 960 Hz
#: (``sysid/record.py``), 8 steps a sample.
STAND_TIMESTEP_S = 1.0 / 7680.0
#: ``ball_substeps`` for noisy ball data (``python -m sysid fit ball --ball-substeps 4``):
#: at the match's step one impact's restitution depends on where in the step the ball
#: arrives, which 60 Hz samples do not pin, so the fit trades it against the dampings; a
#: quarter step leaves a quarter of that spread (measured: docs/sysid.md, "Noisy bounces").
FINE_BALL_SUBSTEPS = 4


def checked_substeps(n: object, name: str = "ball_substeps") -> int:
    """``n`` if it is an integer >= 1, else a ValueError naming ``name``."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {n!r}")
    return n


def sysid_spec(overrides: Mapping[str, float] | None = None, stand: bool = False,
               ball_substeps: int = 1) -> mujoco.MjSpec:
    """The sysid scene: one robot per team and the ball, with parameter overrides.  With
    ``stand`` the measured robot is fixed :data:`STAND_HEIGHT_M` above its kickoff spot (its
    free joint removed), wheels spinning free.  ``ball_substeps`` > 1 divides the physics
    step by it (for the ball's experiments: :data:`FINE_BALL_SUBSTEPS`)."""
    if checked_substeps(ball_substeps) != 1 and stand:
        raise ValueError("ball_substeps is for the ball's experiments, not the stand")
    spec = build_spec(SceneConfig(n_ally=1, n_opponent=1, overrides=dict(overrides or {})))
    if ball_substeps != 1:
        spec.option.timestep = spec.option.timestep / ball_substeps
    if stand:
        root = spec.joint(f"{MEASURED_ROBOT}/root")
        body = root.parent
        spec.delete(root)
        body.pos = [body.pos[0], body.pos[1], body.pos[2] + STAND_HEIGHT_M]
        spec.option.timestep = STAND_TIMESTEP_S
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
        # Nothing touches anything on the stand: the parked robot and the ball stay where
        # they are without contacts or gravity (a wheel spinning about its own centre of
        # mass feels neither), and the rollout costs a third as much.
        spec.option.disableflags |= (mujoco.mjtDisableBit.mjDSBL_CONTACT
                                     | mujoco.mjtDisableBit.mjDSBL_GRAVITY)
    return spec


@dataclasses.dataclass(frozen=True)
class SceneIndex:
    """Addresses in a sysid scene's model of what the fit reads and sets."""

    #: name -> (qpos adr, dof adr) of the free joint, for the robots that have one (the
    #: measured robot on a stand has none)
    robots: dict[str, tuple[int, int]]
    ball_qpos: int
    ball_dof: int
    ctrl: tuple[int, int]  # measured robot's left, right actuator ids
    wheels: tuple[int, int]  # qpos adr of the measured robot's left, right wheel joints
    ball_radius: float

    @classmethod
    def of(cls, model: mujoco.MjModel) -> SceneIndex:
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


def yaw(quat: np.ndarray) -> np.ndarray:
    """Heading (rad) of quaternions (..., 4), w first."""
    w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def settled_state(model: mujoco.MjModel, robots: Mapping[str, Sequence[float]],
                  ball_xy: Sequence[float]) -> np.ndarray:
    """Full physics state (time 0) with the robots placed at rest, settled on their wheels
    for :data:`SETTLE_S`, and the ball at rest at ``ball_xy``."""
    idx = SceneIndex.of(model)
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
    """The full physics state of ``data``."""
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    return state


def _edited(model: mujoco.MjModel, state: np.ndarray,
            edit: Callable[[mujoco.MjData, SceneIndex], None]) -> np.ndarray:
    """``state`` after ``edit(data, index)`` changed it in place."""
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    edit(data, SceneIndex.of(model))
    return get_state(model, data)


def with_ball(model: mujoco.MjModel, state: np.ndarray, xy: Sequence[float],
              velocity: Sequence[float], spin: str) -> np.ndarray:
    """``state`` with the ball on the floor at ``xy`` moving at ``velocity``: rolling
    (spin z x v / r) or sliding (no spin)."""
    vx, vy = float(velocity[0]), float(velocity[1])

    def edit(data: mujoco.MjData, idx: SceneIndex) -> None:
        b, bv, r = idx.ball_qpos, idx.ball_dof, idx.ball_radius
        data.qpos[b:b + 7] = [xy[0], xy[1], r, 1.0, 0.0, 0.0, 0.0]
        w = (-vy / r, vx / r) if spin == "rolling" else (0.0, 0.0)
        data.qvel[bv:bv + 6] = [vx, vy, 0.0, w[0], w[1], 0.0]

    return _edited(model, state, edit)


def shifted_robot(model: mujoco.MjModel, state: np.ndarray, dx: float, dy: float,
                  dheading: float) -> np.ndarray:
    """``state`` with the measured robot moved by (dx, dy) and turned by ``dheading`` about
    the vertical (it is at rest, so only its pose changes)."""
    if dx == dy == dheading == 0.0:
        return state

    def edit(data: mujoco.MjData, idx: SceneIndex) -> None:
        qa = idx.robots[MEASURED_ROBOT][0]
        data.qpos[qa] += dx
        data.qpos[qa + 1] += dy
        turn = np.array([math.cos(dheading / 2), 0.0, 0.0, math.sin(dheading / 2)])
        q = np.empty(4)
        mujoco.mju_mulQuat(q, turn, data.qpos[qa + 3:qa + 7].copy())
        data.qpos[qa + 3:qa + 7] = q

    return _edited(model, state, edit)


def with_wheel_angles(model: mujoco.MjModel, state: np.ndarray,
                      angles: Sequence[float]) -> np.ndarray:
    """``state`` with the measured robot's wheel joints at ``angles`` (rad, left, right)."""

    def edit(data: mujoco.MjData, idx: SceneIndex) -> None:
        data.qpos[idx.wheels[0]], data.qpos[idx.wheels[1]] = float(angles[0]), float(angles[1])

    return _edited(model, state, edit)
