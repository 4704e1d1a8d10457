"""The soccer tasks: a ``Physics`` with named accessors and the game rules as ``Task``s.

Conventions (dm_control suite style): ally robots first in every per-robot array; poses
are (x, y, heading) in the field frame (metres, radians); wheel commands are rim speeds in
m/s, left then right, shape ``(n_robots, 2)``.
"""

from __future__ import annotations

import collections
import ctypes
import dataclasses
import functools
import logging
import math
import time

import dm_env
import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.rl import control
from dm_control.utils import containers
from dm_env import specs

from irss_mj.field import FIELD, TEAMS, FieldGeometry, Team, kickoff_positions, other_team
from irss_mj.scene import SceneConfig, build_model, robot_names
from irss_mj.tasks import _kernel
from irss_mj.tasks.observers import Observer, SensingConfig

CONTROL_HZ = 60  #: control steps per second, the camera rate of MiroSot systems
CONTROL_TIMESTEP_S = 1.0 / CONTROL_HZ


def control_steps(seconds: float) -> int:
    """Control steps in ``seconds``, rounded up: the game clock is an integer count of
    steps, so a game's end and its timers do not hang on float sums of the timestep."""
    return max(1, math.ceil(round(seconds * CONTROL_HZ, 6)))

log = logging.getLogger(__name__)

#: Kinds of physics incident the task detects and recovers from (see Soccer.check_faults).
INCIDENT_KINDS = ("physics_error", "non_finite", "left_field", "tipped")


@dataclasses.dataclass(frozen=True)
class RobotGeometry:
    """Drive geometry of the robots, read from the compiled model."""

    wheel_radius_m: float
    track_width_m: float  #: distance between the wheel contact points
    max_wheel_speed: float  #: rim speed limit (m/s), the actuators' ctrlrange
    half_size_m: float  #: half the side of the cube

    @classmethod
    def from_model(cls, model: mujoco.MjModel, prefix: str = "ally0/") -> RobotGeometry:
        left = model.body(prefix + "wheel_left").pos
        right = model.body(prefix + "wheel_right").pos
        return cls(
            wheel_radius_m=float(model.geom(prefix + "wheel_left").size[0]),
            track_width_m=float(abs(left[1] - right[1])),
            max_wheel_speed=float(model.actuator(prefix + "wheel_left").ctrlrange[1]),
            half_size_m=float(model.geom(prefix + "chassis").size[0]),
        )


@dataclasses.dataclass(frozen=True)
class _Layout:
    """Index arrays into qpos/qvel/ctrl, computed once per model."""

    names: tuple[str, ...]
    n_ally: int
    root_qpos: np.ndarray  # (n,) start of each robot's free joint in qpos
    root_qvel: np.ndarray  # (n,) start of each robot's free joint in qvel
    ctrl: np.ndarray  # (n, 2) actuator index of each wheel, left then right
    ball_qpos: int
    ball_qvel: int
    #: (n, k) qvel indices of every dof of each robot: its free joint and its wheels
    robot_dofs: np.ndarray
    #: (n, 2) act indices of each robot's wheel motors (their command filters)
    wheel_act: np.ndarray

    @functools.cached_property
    def pose_qpos(self) -> np.ndarray:
        """(n, 7) qpos indices of each free joint: x y z qw qx qy qz (one gather per call)."""
        return self.root_qpos[:, None] + np.arange(7)

    @functools.cached_property
    def planar_qpos(self) -> np.ndarray:
        """(n + 1, 2) qpos indices of x, y of every robot, then of the ball."""
        roots = np.append(self.root_qpos, self.ball_qpos)
        return roots[:, None] + np.arange(2)

    @functools.cached_property
    def height_qpos(self) -> np.ndarray:
        """(n + 1,) qpos indices of the height of every robot, then of the ball."""
        return np.append(self.root_qpos, self.ball_qpos) + 2

    @functools.cached_property
    def tilt_qpos(self) -> np.ndarray:
        """(n, 2) qpos indices of the qx, qy quaternion parts of every robot."""
        return self.root_qpos[:, None] + np.array([4, 5])

    @functools.cached_property
    def velocity_qvel(self) -> np.ndarray:
        """(n, 3) qvel indices of vx, vy and the body-frame turn rate."""
        return self.root_qvel[:, None] + np.array([0, 1, 5])

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> _Layout:
        names = []
        for i in range(model.nbody):
            name = model.body(i).name
            if name.endswith("/chassis"):
                names.append(name[: -len("/chassis")])
        n_ally = sum(n.startswith("ally") for n in names)
        joints = [model.joint(f"{n}/root") for n in names]
        ctrl = np.array([[model.actuator(f"{n}/wheel_{side}").id for side in ("left", "right")]
                         for n in names], dtype=int).reshape(-1, 2)
        ball = model.joint("ball")
        dofs = np.array([[d for j in range(model.njnt) if model.joint(j).name.startswith(f"{n}/")
                          for d in range(model.jnt_dofadr[j], model.jnt_dofadr[j]
                                         + _JOINT_DOFS[int(model.jnt_type[j])])]
                         for n in names], dtype=int)
        return cls(tuple(names), n_ally,
                   np.array([j.qposadr[0] for j in joints], dtype=int),
                   np.array([j.dofadr[0] for j in joints], dtype=int),
                   ctrl, int(ball.qposadr[0]), int(ball.dofadr[0]), dofs,
                   model.actuator_actadr[ctrl])


#: Degrees of freedom of each MuJoCo joint type (free, ball, slide, hinge).
_JOINT_DOFS = {int(mujoco.mjtJoint.mjJNT_FREE): 6, int(mujoco.mjtJoint.mjJNT_BALL): 3,
               int(mujoco.mjtJoint.mjJNT_SLIDE): 1, int(mujoco.mjtJoint.mjJNT_HINGE): 1}


_physics_seconds = 0.0


@functools.cache
def _mj_step_function():
    """MuJoCo's C ``mj_step(const mjModel*, mjData*)`` through ctypes from the shared
    library beside the ``mujoco`` package (the one it has loaded), or None."""
    import glob
    import os

    names = sorted(glob.glob(os.path.join(os.path.dirname(mujoco.__file__), "libmujoco.so*")))
    if not names:
        return None
    step = ctypes.CDLL(names[0]).mj_step
    step.argtypes, step.restype = [ctypes.c_void_p, ctypes.c_void_p], None
    return step


def physics_seconds() -> float:
    """Wall seconds this process has spent in MuJoCo's step inside :meth:`Physics.step`
    (the raw-physics share of a run: differences of two readings time a stretch)."""
    return _physics_seconds


class Physics(dm_mujoco.Physics):
    """Soccer physics with named accessors (no bare indices outside this class)."""

    def _reload_from_data(self, data) -> None:
        super()._reload_from_data(data)
        self._contact_geom = None  # a new MjData: its own arena and addresses
        for name in ("_native_step", "state_arrays", "_step_args", "_physics_step_args",
                     "_wheel_args"):
            self.__dict__.pop(name, None)
        #: The raw ``mujoco.MjModel``/``MjData`` behind dm_control's wrappers, for the
        #: per-step paths (each ``self.data.ptr`` costs two property calls).
        self._m, self._d = data.model.ptr, data.ptr

    @functools.cached_property
    def layout(self) -> _Layout:
        return _Layout.from_model(self.model.ptr)

    @functools.cached_property
    def field(self) -> FieldGeometry:
        return FieldGeometry.from_model(self.model.ptr)

    @functools.cached_property
    def robot_geometry(self) -> RobotGeometry:
        return RobotGeometry.from_model(self.model.ptr, self.layout.names[0] + "/")

    @property
    def n_robots(self) -> int:
        return len(self.layout.names)

    @property
    def n_ally(self) -> int:
        return self.layout.n_ally

    #: Beyond these the state is suspect (:meth:`Soccer.check_faults` names the fault):
    #: 5 cm past the walls (squeezed through or thrown out), 0.2 m up, a robot 0.1 m off
    #: the floor or tilted past uprightness 0.5 (qx^2 + qy^2 = (1 - uprightness) / 2).
    FAULT_MARGIN_M, FAULT_TOP_M, FAULT_ROBOT_Z_M, FAULT_TILT = 0.05, 0.2, 0.1, 0.25

    @functools.cached_property
    def _state_limits(self) -> np.ndarray:
        f, m = self.field, self.FAULT_MARGIN_M
        return np.array([f.half_length + f.goal_depth_m + m, f.half_goal_width + m,
                         f.half_width + m, f.half_length + m, self.FAULT_TOP_M,
                         self.FAULT_ROBOT_Z_M, self.FAULT_TILT, mujoco.mjMAXVAL])

    def snapshot(self, out: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                 ) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
        """``(status, pose, velocity, ball)`` in one compiled read of the state: robot
        poses and velocities as :meth:`robot_pose` and :meth:`robot_velocity`, the ball's
        (x, y, vx, vy) (4,), and the quick fault test (``_kernel.STATE_*``).

        ``out``: ``(pose, velocity, ball)`` arrays to fill instead of new ones (the step
        path's own buffers: three allocations less per read)."""
        lay = self.layout
        if out is None:
            n = len(lay.root_qpos)
            pose, velocity, ball = np.empty((n, 3)), np.empty((n, 3)), np.empty(4)
        else:
            pose, velocity, ball = out
        d = self._d
        status = _kernel.snapshot(d.qpos, d.qvel, lay.root_qpos, lay.root_qvel, lay.ball_qpos,
                                  lay.ball_qvel, self._state_limits, pose, velocity, ball)
        return status, pose, velocity, ball

    # ---- robots ------------------------------------------------------------------------
    def robot_pose(self) -> np.ndarray:
        """(n, 3): x, y (m) and heading (rad, yaw of body x) of every robot."""
        return self.snapshot()[1]

    def robot_velocity(self) -> np.ndarray:
        """(n, 3): vx, vy (m/s, field frame) and turn rate (rad/s) of every robot."""
        # A free joint's angular velocity is in the body frame; for an upright robot its
        # z component is the turn rate.
        return self._d.qvel[self.layout.velocity_qvel]

    def robot_height(self) -> np.ndarray:
        """(n,): height of each robot's body origin above the floor (m)."""
        return self.data.qpos[self.layout.root_qpos + 2].copy()

    def robot_uprightness(self) -> np.ndarray:
        """(n,): cosine of each robot's tilt (1 upright, 0 on its side)."""
        q = self.data.qpos
        a = self.layout.root_qpos
        x, y = q[a + 4], q[a + 5]
        return 1.0 - 2.0 * (x * x + y * y)

    def set_robot_poses(self, poses: np.ndarray) -> None:
        """Place every robot at (x, y, heading), at rest: every dof still (the free joint
        and the wheels: wheels left spinning move the placed robot, or throw it over
        again after a restart) and the wheel motors' command filters at zero."""
        poses = np.asarray(poses, dtype=float).reshape(self.n_robots, 3)
        self.step_end_status = None
        lay = self.layout
        a = lay.root_qpos
        q = self.data.qpos
        q[a], q[a + 1], q[a + 2] = poses[:, 0], poses[:, 1], 0.0
        q[a + 3], q[a + 4], q[a + 5] = np.cos(poses[:, 2] / 2), 0.0, 0.0
        q[a + 6] = np.sin(poses[:, 2] / 2)
        self.data.qvel[lay.robot_dofs] = 0.0
        if self.model.na:
            self.data.act[lay.wheel_act[lay.wheel_act >= 0]] = 0.0

    # ---- ball --------------------------------------------------------------------------
    def ball_position(self) -> np.ndarray:
        """(2,): x, y of the ball centre (m)."""
        b = self.layout.ball_qpos
        return self._d.qpos[b:b + 2].copy()

    def ball_height(self) -> float:
        return float(self.data.qpos[self.layout.ball_qpos + 2])

    def ball_velocity(self) -> np.ndarray:
        """(2,): vx, vy of the ball (m/s)."""
        b = self.layout.ball_qvel
        return self._d.qvel[b:b + 2].copy()

    def set_ball(self, xy: np.ndarray, velocity: np.ndarray | None = None,
                 rolling: bool = True) -> None:
        """Place the ball on the floor at ``xy`` with planar ``velocity`` (rolling by default)."""
        b, bv = self.layout.ball_qpos, self.layout.ball_qvel
        self.step_end_status = None
        r = self.field.ball_radius_m
        self.data.qpos[b:b + 7] = [xy[0], xy[1], r, 1.0, 0.0, 0.0, 0.0]
        vx, vy = (0.0, 0.0) if velocity is None else (float(velocity[0]), float(velocity[1]))
        spin = (-vy / r, vx / r) if rolling else (0.0, 0.0)  # omega = z x v / r for rolling
        self.data.qvel[bv:bv + 6] = [vx, vy, 0.0, spin[0], spin[1], 0.0]

    def goal_scored(self) -> Team | None:
        """The team that has just scored (ball wholly past a goal line, inside the mouth)."""
        return self.field.goal_scored(self.ball_position())

    # ---- actuation ---------------------------------------------------------------------
    # ---- faults ------------------------------------------------------------------------
    #: Set by :meth:`step` when MuJoCo flags an invalid state (bad qacc/qpos/qvel); the
    #: task reads and clears it after the control step.
    fault: str | None = None

    #: MuJoCo's plain ``mj_step``: after :meth:`step` the quantities derived from the
    #: state (``xpos``, contacts, ...) are those computed at the start of the last
    #: substep, as with dm_control's ``legacy_step = False``; :meth:`forward` refreshes
    #: them (the renderer does). dm_control's default (``True``: a trailing ``mj_step1``
    #: keeps them in sync) gives the same trajectory bit for bit and costs about 4 % more
    #: in a game, the substep's data going cold between the ``mj_step1`` and the next
    #: ``mj_step2`` while the task and controllers run.
    legacy_step = False

    #: The state at the start and at the end of the last :meth:`step`: ``(pose,
    #: velocity, ball)`` as :meth:`snapshot` fills them (overwritten by the next step; the
    #: task's ``after_step`` and the observer read them within the control step), and the
    #: time at the start.
    step_start: tuple[np.ndarray, np.ndarray, np.ndarray]
    step_end: tuple[np.ndarray, np.ndarray, np.ndarray]
    step_start_time: float = 0.0
    #: :meth:`snapshot`'s status of ``step_end``; None once the state may have changed
    #: since (a placement, :meth:`fresh_step_end`'s caller consumed it).
    step_end_status: int | None = None

    # ---- the ball's last touch -------------------------------------------------------
    #: Whether :meth:`step` reads the ball's contacts after every substep: always (True),
    #: never (False), or (None, as the task sets it) in the steps where some robot can
    #: touch the ball: the gate :func:`_kernel.touch_possible` with :attr:`touch_reach`,
    #: decided on the state at the step's start inside its compiled call.
    #: :attr:`watched` says what the last step did.
    watch_ball: bool | None = False
    #: The gate's ``(reach_m, top speed m/s, step s)`` (:func:`_kernel.touch_possible`),
    #: set by the task.
    touch_reach: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def watched(self) -> bool:
        """Whether the last :meth:`step` read the ball's contacts."""
        return bool(self.ball_touch[_kernel.TOUCH_WATCHED])

    @functools.cached_property
    def ball_touch_map(self) -> tuple[int, np.ndarray]:
        """The ball's geom id and (ngeom,) the robot index of every geom (-1: not a
        robot's: field, walls, the ball)."""
        m = self.model.ptr
        owner = np.full(m.ngeom, -1, dtype=np.int64)
        prefixes = [n + "/" for n in self.layout.names]
        for g in range(m.ngeom):
            name = m.body(int(m.body_rootid[m.geom_bodyid[g]])).name
            for i, p in enumerate(prefixes):
                if name.startswith(p):
                    owner[g] = i
        return int(m.geom("ball").id), owner

    @functools.cached_property
    def ball_touch(self) -> np.ndarray:
        """The ball's last-touch record (``_kernel.TOUCH_*``), updated from MuJoCo's
        contacts (``data.contact``) in the steps that read them (:attr:`watch_ball`)."""
        return np.array([-1, 0, -1, 0], dtype=np.int64)

    def _read_ball_contacts(self) -> None:
        d = self._d
        if d.ncon:
            ball_geom, owner = self.ball_touch_map
            _kernel.ball_touch(d.contact.geom, ball_geom, owner, self.ball_touch)
        else:
            self.ball_touch[_kernel.TOUCH_MASK] = 0

    #: A view of the geom pairs of MuJoCo's whole contact array, (max contacts, 2) int32
    #: (:meth:`contact_geom_view`); None until built for the current ``MjData``.
    _contact_geom: np.ndarray | None = None
    _contact_base = 0

    def contact_geom_view(self) -> np.ndarray | None:
        """The ``geom`` pairs of MuJoCo's contact array as one persistent view (its first
        ``data.ncon`` rows are ``data.contact.geom``), or None while there are no contacts
        to locate it by.

        MuJoCo keeps the contacts at the start of the data's arena, which is allocated
        once with the ``MjData``, so the view stays valid for every later step; building
        ``data.contact.geom`` instead costs a Python object per read, and the substep
        loop of :meth:`step` reads it up to 12 times a control step.
        :meth:`check_contact_view` confirms the place (each kickoff)."""
        if self._contact_geom is not None:
            return self._contact_geom
        d = self._d
        if not d.ncon:
            return None
        c = d.contact
        base = c.dist.__array_interface__["data"][0]  # the first field of an mjContact
        geom = c.geom
        size, offset = geom.strides[0], geom.__array_interface__["data"][0] - base
        arena = np.frombuffer((ctypes.c_byte * d.narena).from_address(base), np.uint8)
        self._contact_geom = np.ndarray((d.narena // size, 2), np.int32, arena,
                                        offset=offset, strides=(size, geom.strides[1]))
        self._contact_base = base
        return self._contact_geom

    def check_contact_view(self) -> None:
        """Raise if MuJoCo's contacts or their count are no longer where
        :meth:`contact_geom_view` and :attr:`_native_step` look."""
        d = self._d
        if self._contact_geom is not None and d.ncon and (
                d.contact.dist.__array_interface__["data"][0] != self._contact_base):
            raise RuntimeError("MuJoCo's contact array moved; the substep contact view "
                               "is stale")
        native = self.__dict__.get("_native_step")
        if native is not None and native[3][0] != d.ncon:
            raise RuntimeError("MuJoCo's contact count is not where the compiled substep "
                               "loop reads it")

    @functools.cached_property
    def _native_step(self) -> tuple | None:
        """``(mj_step, model, data, ncon)`` for :func:`_kernel.substeps_touch`: the address
        of MuJoCo's C ``mj_step`` (from the library the ``mujoco`` package loads; called
        through :func:`_kernel.call_mj_step`), the raw ``mjModel``/``mjData`` addresses,
        and a view of ``mjData.ncon``; None where the library is not found (the substep
        loop then stays in Python).

        ``ncon`` is the first field after ``mjData.timer`` (MuJoCo's ``mjdata.h``); it is
        located from the address of the ``timer`` array and confirmed against
        ``data.ncon`` here and at each kickoff (:meth:`check_contact_view`). A MuJoCo
        error inside this call (``mju_error``, which no state of this model has raised:
        an unstable state is a warning and a reset) ends the process instead of raising
        the Python exception the ``mujoco`` bindings would."""
        step = _mj_step_function()
        if step is None:
            return None
        d = self._d
        timer = d.timer.duration
        offset = (timer.__array_interface__["data"][0] + timer.strides[0] * timer.shape[0]
                  - d._address)
        ncon = np.frombuffer((ctypes.c_int32 * 1).from_address(d._address + offset),
                             np.int32)
        if ncon[0] != d.ncon:
            return None
        return (ctypes.cast(step, ctypes.c_void_p).value, self._m._address, d._address,
                ncon)

    @functools.cached_property
    def state_arrays(self) -> tuple:
        """``(qpos, qvel, robot qpos roots, robot qvel roots, ball qpos, ball qvel)``: the
        state and where the robots and the ball are in it, as the per-step kernels take
        them (the arrays are views of the ``MjData``, built once: each ``data.qpos`` is a
        Python property call)."""
        d, lay = self._d, self.layout
        return (d.qpos, d.qvel, lay.root_qpos, lay.root_qvel, lay.ball_qpos, lay.ball_qvel)

    @functools.cached_property
    def _step_args(self) -> tuple:
        """:func:`_kernel.step_state`'s arguments before the output buffers."""
        return (self._warnings, self._warnings_before, self._new_warnings,
                *self.state_arrays, self._state_limits)

    def step(self, nstep: int = 1) -> None:
        """dm_control's step, but a diverged simulation is flagged instead of raised, so
        the game can restart (MuJoCo has already reset the state when it warns).

        The same MuJoCo calls and warning check as ``dm_control.mujoco.Physics.step``,
        without its context manager and wrappers (they cost as much as a physics substep).
        One compiled call (:func:`_kernel.physics_step`) saves MuJoCo's warning counters
        and reads the state into :attr:`step_start`, runs the substeps (reading the ball's
        contacts after each while :attr:`watch_ball`), then compares the counters and
        reads the state into :attr:`step_end`; :meth:`_step_from_python` makes the same
        calls one by one where that call cannot run (legacy step, no contacts seen yet,
        MuJoCo's library not found). The time spent is added to :func:`physics_seconds`.
        """
        global _physics_seconds
        start = time.perf_counter()
        m, d = self._m, self._d
        self.step_start_time = t_start = d.time
        try:
            buffers = self._step_buffers
        except AttributeError:
            n = len(self.layout.root_qpos)
            buffers = self._step_buffers = tuple(
                (np.empty((n, 3)), np.empty((n, 3)), np.empty(4)) for _ in range(2))
            self.step_start, self.step_end = buffers
        compiled = self._physics_step_args
        if compiled is None:
            compiled = self._compiled_step_args(buffers)
        if compiled and not self.legacy_step:  # the whole step in one compiled call
            watch = self.watch_ball
            status = _kernel.physics_step(
                nstep, _kernel.WATCH_GATED if watch is None else int(watch),
                *self.touch_reach, *compiled)
        else:
            status = self._step_from_python(nstep, self._step_args, buffers)
        _physics_seconds += time.perf_counter() - start
        self.step_end_status = None
        if status == _kernel.STATE_WARNED:
            names = ", ".join(np.compress(self._new_warnings,
                                          list(mujoco.mjtWarning.__members__)))
            message = f"Physics state is invalid. Warning(s) raised: {names}"
            if not self._warnings_cause_exception:  # inside suppress_physics_errors()
                log.warning(message)
            else:
                self.fault = message
                d.time = t_start + nstep * m.opt.timestep  # MuJoCo's reset zeroed the clock
                return
            status = self.snapshot(buffers[1])[0]
        # MuJoCo resets an unstable state itself; the warning counters only show it when
        # they grow, which a second reset (counters restart at zero) can hide. The clock
        # running backwards gives every reset away.
        if d.time < t_start:
            self.fault = "MuJoCo reset an unstable simulation"
            d.time = t_start + nstep * m.opt.timestep
            return
        self.step_end_status = status

    #: :func:`_kernel.physics_step`'s arguments after ``nstep`` and ``watch`` (arrays of
    #: this ``MjData`` and the step's buffers: the same objects every step), ``()`` where
    #: the step runs from Python (also whenever :attr:`legacy_step` is set), None until
    #: decided.
    _physics_step_args: tuple | None = None

    def _compiled_step_args(self, buffers: tuple) -> tuple:
        """Decide :attr:`_physics_step_args`: the arguments once the compiled call can run
        (MuJoCo's library found, the contacts located), ``()`` where it cannot; returns
        ``()`` for this step and leaves the decision to the next while there are no
        contacts to locate the contact array by."""
        native = self._native_step
        if native is None:
            self._physics_step_args = ()
            return ()
        view = self.contact_geom_view()
        if view is None:
            return ()
        ball_geom, owner = self.ball_touch_map
        self._physics_step_args = (*native, view, ball_geom, owner, self.ball_touch,
                                   *self._step_args, *buffers[0], *buffers[1])
        return self._physics_step_args

    def _step_from_python(self, nstep: int, args: tuple, buffers: tuple) -> int:
        """:meth:`step`'s MuJoCo calls one by one from Python (dm_control's legacy step,
        or before the compiled loop can locate the contacts): the state read before,
        the substeps (with their ball contacts while :attr:`watch_ball`), the state read
        and warning check after; returns :func:`_kernel.step_state`'s status."""
        m, d = self._m, self._d
        _kernel.step_state(0, *args, *buffers[0])
        watch = self.watch_ball
        if watch is None:
            watch = _kernel.touch_possible(*self.state_arrays, *self.touch_reach)
        self.ball_touch[_kernel.TOUCH_WATCHED] = 1 if watch or self.legacy_step else 0
        if not self.legacy_step:
            if watch:  # the contacts of every substep (as at its start)
                view = self.contact_geom_view()
                ball_geom, owner = self.ball_touch_map
                touch = self.ball_touch
                for _ in range(nstep):
                    mujoco.mj_step(m, d, 1)
                    if view is None:
                        self._read_ball_contacts()
                        view = self.contact_geom_view()
                    else:
                        _kernel.substep_touch(view, d.ncon, ball_geom, owner, touch)
            else:
                self.ball_touch[_kernel.TOUCH_MASK] = 0
                mujoco.mj_step(m, d, nstep)
        else:
            if m.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4:
                mujoco.mj_step2(m, d)  # mj_step1 of this state ran at the end of the last step
                if nstep > 1:
                    mujoco.mj_step(m, d, nstep - 1)
            else:
                mujoco.mj_step(m, d, nstep)
            mujoco.mj_step1(m, d)
            self._read_ball_contacts()  # the contacts of the state reached only
        return _kernel.step_state(1, *args, *buffers[1])

    def fresh_step_end(self) -> tuple[int, np.ndarray, np.ndarray, np.ndarray] | None:
        """``(status, pose, velocity, ball)`` of :attr:`step_end` if nothing has changed
        the state since the last step (and nobody took it yet), else None; taking it
        marks it used."""
        status = self.step_end_status
        if status is None:
            return None
        self.step_end_status = None
        return (status, *self.step_end)

    def inject_fault(self, kind: str, robot: int = 0) -> None:
        """Break the state on purpose (for tests and soak runs): ``non_finite``,
        ``left_field``, ``tipped`` or ``physics_error``."""
        a = self.layout.root_qpos[robot]
        d = self.layout.root_qvel[robot]
        self.step_end_status = None
        if kind == "non_finite":
            self.data.ptr.qvel[d] = np.nan
        elif kind == "physics_error":
            self.data.ptr.qvel[d:d + 3] = 1e12  # MuJoCo reports and resets a blown-up state
        elif kind == "left_field":
            self.data.ptr.qpos[a:a + 3] = [3.0, 0.0, 0.5]
        elif kind == "tipped":
            self.data.ptr.qpos[a + 2] = 0.04
            self.data.ptr.qpos[a + 3:a + 7] = [np.cos(np.pi / 4), np.sin(np.pi / 4), 0.0, 0.0]
        else:
            raise ValueError(f"unknown fault {kind!r}; known: {', '.join(INCIDENT_KINDS)}")

    def set_wheel_commands(self, commands: np.ndarray) -> None:
        """Rim-speed commands (n, 2) in m/s, clipped to the actuator range."""
        c = commands
        if type(c) is not np.ndarray or c.dtype != np.float64 or c.ndim != 2:
            c = np.asarray(commands, dtype=float)
        ctrl, index, vmax = self._wheel_args
        if c.shape != index.shape:
            c = c.reshape(index.shape)
        _kernel.set_wheels(ctrl, index, c, vmax)

    @functools.cached_property
    def _wheel_args(self) -> tuple[np.ndarray, np.ndarray, float]:
        """``data.ctrl``, each wheel's actuator index (n, 2) and the rim-speed limit."""
        return self._d.ctrl, self.layout.ctrl, self.robot_geometry.max_wheel_speed


@dataclasses.dataclass
class GameStats:
    """Per-game statistics, accumulated by the task at each control step."""

    goals: dict[str, int] = dataclasses.field(default_factory=lambda: {"ally": 0, "opponent": 0})
    free_balls: int = 0
    #: Physics incidents detected and recovered from, by kind (INCIDENT_KINDS).
    incidents: dict[str, int] = dataclasses.field(
        default_factory=lambda: dict.fromkeys(INCIDENT_KINDS, 0))
    incident_log: list[tuple[float, str, str]] = dataclasses.field(default_factory=list)
    goal_times: list[tuple[float, str]] = dataclasses.field(default_factory=list)
    #: Per goal (as goal_times): the robot last in contact with the ball (MuJoCo's
    #: contacts) since the last kickoff, or "none".
    goal_last_touch: list[str] = dataclasses.field(default_factory=list)
    #: What the task's per-step rules count (``_kernel.TALLY``, one record, updated in
    #: place by ``_kernel.play_rules``); read through :attr:`ball_time`,
    #: :attr:`possession`, :attr:`shots` and :attr:`passes`.
    tally: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(1, _kernel.TALLY),
                                          repr=False)

    @property
    def ball_time(self) -> dict[str, float]:
        """Seconds of play with the ball in each half."""
        t = self.tally[0]
        return {"ally_half": float(t["ally_half_s"]),
                "opponent_half": float(t["opponent_half_s"])}

    @property
    def possession(self) -> dict[str, float]:
        """Seconds of play in each team's possession, and in nobody's."""
        t = self.tally[0]
        return {"ally": float(t["possession_ally_s"]),
                "opponent": float(t["possession_opponent_s"]),
                "none": float(t["possession_none_s"])}

    @property
    def shots(self) -> dict[str, int]:
        t = self.tally[0]
        return {"ally": int(t["shots_ally"]), "opponent": int(t["shots_opponent"])}

    @property
    def passes(self) -> dict[str, int]:
        t = self.tally[0]
        return {"ally": int(t["passes_ally"]), "opponent": int(t["passes_opponent"])}

    def as_dict(self) -> dict:
        return {"goals": dict(self.goals), "ball_time": self.ball_time,
                "possession": self.possession, "shots": self.shots, "passes": self.passes,
                "free_balls": self.free_balls, "incidents": dict(self.incidents),
                "incident_log": [list(i) for i in self.incident_log],
                "goal_times": [list(g) for g in self.goal_times],
                "goal_last_touch": list(self.goal_last_touch)}


class Soccer(control.Task):
    """n vs m MiroSot soccer: kickoff, goals, free balls, statistics, team reward.

    Args:
      n_ally, n_opponent: robots per team (1 to 3).
      game_seconds: length of a game: it ends after ``control_steps(game_seconds)``
        control steps (7200 for 2 minutes at 60 Hz, whatever the physics timestep).
      free_ball_seconds: a ball that moves less than ``stuck_distance_m`` in this long
        (counted in control steps) is stuck, and play restarts with a free ball.
      possession_radius_m: a team possesses the ball while its nearest robot's centre is
        within this distance of the ball's and nearer than any opponent.
      kickoff_jitter_m: random offset of every robot at kickoff (from the task's seed).
      sensing: ``"physical"`` (default: robot poses from the magnetic pose system, the ball
        from an overhead camera; see :mod:`irss_mj.tasks.observers`) or ``"ideal"`` (the
        true state), or a full :class:`SensingConfig`.
      random: seed or ``np.random.RandomState``.
    """

    def __init__(self, n_ally: int = 3, n_opponent: int = 3, game_seconds: float = 120.0,
                 free_ball_seconds: float = 10.0, stuck_distance_m: float = 0.05,
                 possession_radius_m: float = 0.09, kickoff_jitter_m: float = 0.01,
                 sensing: str | SensingConfig = "physical", random=None) -> None:
        if not (np.isfinite(game_seconds) and game_seconds > 0):
            raise ValueError(f"game_seconds must be positive, got {game_seconds!r}")
        if not (np.isfinite(free_ball_seconds) and free_ball_seconds > 0):
            raise ValueError(f"free_ball_seconds must be positive, got {free_ball_seconds!r}")
        if not isinstance(random, np.random.RandomState):  # as dm_control.suite.base.Task
            random = np.random.RandomState(random)
        self._random = random
        self.scene = SceneConfig(n_ally=n_ally, n_opponent=n_opponent)
        self.game_seconds = float(game_seconds)
        self.game_steps = control_steps(game_seconds)
        self.free_ball_seconds = float(free_ball_seconds)
        self.free_ball_steps = control_steps(free_ball_seconds)
        #: Control steps played in this game (the game clock; set by before_step).
        self.control_step = 0
        self.stuck_distance_m = float(stuck_distance_m)
        self.possession_radius_m = float(possession_radius_m)
        self.kickoff_jitter_m = float(kickoff_jitter_m)
        self.names = robot_names(n_ally, n_opponent)
        self.sensing = sensing if isinstance(sensing, SensingConfig) else SensingConfig(sensing)
        self.observer: Observer | None = None
        self.stats = GameStats()
        self._reward = 0.0

    @property
    def random(self) -> np.random.RandomState:
        """The task's random state (kickoff jitter, the sensors' seed)."""
        return self._random

    @property
    def n_robots(self) -> int:
        return len(self.names)

    @property
    def game_time_s(self) -> float:
        """The game clock in seconds: control steps played / 60 Hz (exact, not a sum)."""
        return self.control_step / CONTROL_HZ

    @property
    def game_over(self) -> bool:
        """The game's last control step has been played."""
        return self.control_step >= self.game_steps

    def restart_stuck_clock(self, anchor: tuple[float, float]) -> None:
        """The ball at ``anchor`` starts the free-ball timer afresh (a restart of play)."""
        s = self._play[0]
        s["stuck_x_m"], s["stuck_y_m"] = float(anchor[0]), float(anchor[1])
        s["stuck_since"] = self.control_step

    # ---- game rules --------------------------------------------------------------------
    def kickoff(self, physics: Physics, kicking_team: Team) -> None:
        """Place the robots in formation and the ball on the centre spot, all at rest."""
        poses = kickoff_positions(3, kicking_team, physics.field)
        placed = np.vstack([poses["ally"][: self.scene.n_ally],
                            poses["opponent"][: self.scene.n_opponent]])
        placed[:, :2] += self.random.uniform(-1, 1, size=(self.n_robots, 2)) * self.kickoff_jitter_m
        physics.set_robot_poses(placed)
        physics.set_ball(np.zeros(2))
        touch = physics.ball_touch  # a kickoff clears the last touch (not this step's)
        touch[_kernel.TOUCH_LAST], touch[_kernel.TOUCH_MASK] = -1, 0
        self._play[0]["last_touch"] = -1
        physics.data.ctrl[:] = 0.0
        physics.forward()
        physics.check_contact_view()
        self._pose_at = None
        self.observer.reset(physics)
        self.restart_stuck_clock((0.0, 0.0))

    def free_ball(self, physics: Physics) -> None:
        """Restart a stuck ball at the free-ball spot of its quarter; clear robots off it."""
        spot = physics.field.free_ball_spot(physics.ball_position())
        poses = physics.robot_pose()
        offset = poses[:, :2] - spot
        dist = np.linalg.norm(offset, axis=1)
        clear = 0.15
        near = dist < clear
        if near.any():
            direction = np.where(dist[near, None] > 1e-9, offset[near] / np.maximum(
                dist[near, None], 1e-9), np.array([[1.0, 0.0]]))
            poses[near, :2] = spot + direction * clear
            physics.set_robot_poses(poses)
        physics.set_ball(spot)
        physics.forward()
        self._pose_at = None
        self.observer.reset(physics)
        self.stats.free_balls += 1
        self.restart_stuck_clock(spot)

    # ---- dm_control Task API -----------------------------------------------------------
    def initialize_episode(self, physics: Physics) -> None:
        self.stats = GameStats()
        self._reward = 0.0
        #: what the rules carry between steps (_kernel.PLAY): no touch yet, so no shot due
        self._play = np.zeros(1, _kernel.PLAY)
        self._play[0]["last_touch"], self._play[0]["shot_counted"] = -1, True
        f = physics.field
        self._rules = np.array([(self.scene.n_ally, self.possession_radius_m,
                                 self.stuck_distance_m, self.free_ball_steps, f.half_length,
                                 f.half_goal_width, f.ball_radius_m, CONTROL_TIMESTEP_S)],
                               _kernel.RULES)
        #: play_rules' arguments: the three records as float views (_kernel.rule_records)
        self._rule_records = _kernel.rule_records(self.stats.tally, self._play, self._rules)
        self.control_step = 0
        g = physics.robot_geometry
        # :func:`_kernel.touch_possible`'s reach: the ball's radius plus the chassis' half
        # diagonal (the farthest centre distance of a contact), the wheels' rim-speed
        # limit, the control step; each step reads the ball's contacts where that gate
        # opens (in its compiled call)
        physics.touch_reach = (physics.field.ball_radius_m + g.half_size_m * math.sqrt(2.0),
                               g.max_wheel_speed, CONTROL_TIMESTEP_S)
        physics.watch_ball = None
        #: the state after_step reads, into the same arrays every step (get_observation
        #: copies what it hands out)
        self._end_buffers = (np.empty((self.n_robots, 3)), np.empty((self.n_robots, 3)),
                             np.empty(4))
        if self.observer is None:  # built once: the sensor's calibration is a power-up step
            self.observer = Observer(physics, self.sensing, seed=int(self.random.randint(2**31)))
        self.kickoff(physics, TEAMS[int(self.random.randint(2))])

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        vmax = physics.robot_geometry.max_wheel_speed
        return specs.BoundedArray((self.n_robots, 2), np.float64, -vmax, vmax,
                                  name="wheel_speed")

    def before_step(self, action, physics: Physics) -> None:
        self.control_step += 1  # the step about to be played
        physics.set_wheel_commands(action)
        physics.ball_touch[_kernel.TOUCH_STEP] = -1
        self.observer.begin_step(physics)

    def check_faults(self, physics: Physics, status: int | None = None
                     ) -> tuple[str, str] | None:
        """``(kind, detail)`` of what is wrong with the state, or None.

        One cheap test of the whole state per control step (``status`` from
        :meth:`Physics.snapshot`, where the caller has it); the precise, named diagnosis
        runs only when it fails.
        """
        if physics.fault is not None:
            return "physics_error", physics.fault
        if status is None:
            status = physics.snapshot()[0]
        if status == _kernel.STATE_OK:
            return None
        if status == _kernel.STATE_BAD:
            # What MuJoCo's own check at the start of the next step would flag (and what
            # dm_control's legacy step, checking after the step, reported as a physics
            # error): a state that diverged in the control step's last substep.
            return "physics_error", (f"qpos or qvel non-finite or beyond {mujoco.mjMAXVAL:g} "
                                     "after the step")
        d, f, margin = physics.data.ptr, physics.field, physics.FAULT_MARGIN_M
        lay = physics.layout
        q = d.qpos[lay.pose_qpos]  # (n, 7): x y z qw qx qy qz
        b = d.qpos[lay.ball_qpos:lay.ball_qpos + 3]
        pose = physics.robot_pose()
        outside = ~f.inside(pose[:, :2], margin_m=-margin) | (
            np.abs(q[:, 2]) > physics.FAULT_ROBOT_Z_M)
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            return "left_field", f"{self.names[i]} at {np.round(q[i, :3], 3).tolist()}"
        if not f.inside(b[:2], margin_m=-margin) or b[2] > physics.FAULT_TOP_M:
            return "left_field", f"ball at {np.round(b, 3).tolist()}"
        tipped = physics.robot_uprightness() < 1.0 - 2.0 * physics.FAULT_TILT
        if tipped.any():
            return "tipped", f"{self.names[int(np.flatnonzero(tipped)[0])]} on its side"
        return None

    def recover(self, physics: Physics, kind: str, detail: str) -> None:
        """Count and log an incident, then restart play at a kickoff."""
        t = self.game_time_s
        self.stats.incidents[kind] += 1
        self.stats.incident_log.append((t, kind, detail))
        log.warning("physics incident at t=%.3f s: %s (%s); restarting at kickoff", t, kind,
                    detail)
        physics.fault = None
        if physics.snapshot()[0] == _kernel.STATE_BAD:  # non-finite or beyond mjMAXVAL
            physics.data.ptr.qpos[:] = physics.model.ptr.qpos0
            physics.data.ptr.qvel[:] = 0.0
        physics.data.ptr.qacc_warmstart[:] = 0.0
        self.kickoff(physics, TEAMS[int(self.random.randint(2))])

    def after_step(self, physics: Physics) -> None:
        """The rules on the state after the step: a fault restarts play; the rest is one
        compiled call (``_kernel.play_rules``: goal, ball half, possession, passes, shots,
        free-ball clock), and Python handles the goal or free ball it reports."""
        self._reward = 0.0
        end = physics.fresh_step_end()  # read with the step's warning check
        status, pose, velocity, ball_state = (physics.snapshot(self._end_buffers)
                                              if end is None else end)
        if status != _kernel.STATE_OK or physics.fault is not None:
            fault = self.check_faults(physics, status)
            if fault is not None:
                self.recover(physics, *fault)
                return
        event = _kernel.play_rules(self.control_step, pose, ball_state, physics.ball_touch,
                                   *self._rule_records)
        if event == _kernel.RULE_GOAL_ALLY or event == _kernel.RULE_GOAL_OPPONENT:
            scorer: Team = "ally" if event == _kernel.RULE_GOAL_ALLY else "opponent"
            self.stats.goals[scorer] += 1
            self.stats.goal_times.append((self.game_time_s, scorer))
            last = int(physics.ball_touch[_kernel.TOUCH_LAST])
            self.stats.goal_last_touch.append(self.names[last] if last >= 0 else "none")
            self._reward = 1.0 if scorer == "ally" else -1.0
            self.kickoff(physics, other_team(scorer))
            return
        self._pose_at = (self.control_step, pose, velocity, ball_state)  # for get_observation
        self.observer.end_step(physics, pose, velocity, ball_state)
        if event == _kernel.RULE_FREE_BALL:
            self.free_ball(physics)

    def get_observation(self, physics: Physics) -> collections.OrderedDict:
        """The observation of the step just played: the robots' and the ball's state as
        sensed (physical) or as :meth:`after_step` read it (ideal), the score, the time
        left and the step's ball contact, written by one compiled call
        (:func:`_kernel.fill_observation`) into one new array whose parts the entries
        are, so an observation keeps its values after later steps."""
        o = self.observer
        if o is not None and not o.ideal:
            pose, velocity = o.robot_pose, o.robot_velocity
            ball_position, ball_velocity = o.ball_position, o.ball_velocity
        else:
            # the state as after_step read it (the same numbers as the accessors give),
            # unless play restarted since
            cached = getattr(self, "_pose_at", None)
            if cached is None or cached[0] != self.control_step:
                _, pose, velocity, ball = physics.snapshot()
            else:
                _, pose, velocity, ball = cached
            ball_position, ball_velocity = ball[:2], ball[2:]
        goals = self.stats.goals
        n = len(pose)
        out = np.empty(6 * n + 8)
        ally, opponent = goals["ally"], goals["opponent"]
        time_left_s = max(self.game_steps - self.control_step, 0) / CONTROL_HZ
        touch = physics.ball_touch
        _kernel.fill_observation(out, pose, velocity, ball_position, ball_velocity,
                                 float(ally), float(opponent), time_left_s, touch)
        k = 6 * n
        obs = Observation()
        obs.numbers = (ally, opponent, time_left_s, int(touch[_kernel.TOUCH_STEP]))
        obs["robot_pose"] = out[:3 * n].reshape(n, 3)
        obs["robot_velocity"] = out[3 * n:k].reshape(n, 3)
        obs["ball_position"] = out[k:k + 2]
        obs["ball_velocity"] = out[k + 2:k + 4]
        obs["score"] = out[k + 4:k + 6]
        obs["time_left"] = out[k + 6:k + 7]
        #: the last robot in contact with the ball during the step (-1: none), for the
        #: teams' goal logs (an instrument, not a sensor: decisions do not read it)
        obs["ball_contact"] = out[k + 7:k + 8]
        return obs

    def get_reward(self, physics: Physics) -> float:
        """+1 when the ally team scores, -1 when it concedes, 0 otherwise."""
        return self._reward

    def get_termination(self, physics: Physics):
        return None  # a game ends on its last control step (SoccerEnvironment)


class Observation(collections.OrderedDict):
    """The task's observation (an ordered dict of arrays, as dm_control's tasks give)
    with its scalar entries also as Python numbers: :attr:`numbers` is ``(score of the
    ally team, score of the opponent team, time left (s), the step's ball contact)``,
    the values of ``score``, ``time_left`` and ``ball_contact`` when the task built it
    (the game loop reads them from there instead of from one-element arrays)."""

    numbers: tuple[int, int, float, int]


class SoccerEnvironment(control.Environment):
    """dm_control's ``Environment`` with the game's end counted in control steps.

    dm_control's own step limit is ``time_limit / (timestep * n_sub_steps)`` in floats:
    120 s at 1/480 s x 8 gives 7200.000000000001 and a 7201st step. Here the episode ends
    (``LAST``, discount 1) on the task's ``game_over``: after ``task.game_steps`` steps.
    """

    def __init__(self, physics: Physics, task: Soccer, n_sub_steps: int, **kwargs) -> None:
        super().__init__(physics, task, time_limit=float("inf"), n_sub_steps=n_sub_steps,
                         **kwargs)

    def step(self, action) -> dm_env.TimeStep:
        """``control.Environment.step`` with the task's integer clock as the time limit."""
        if self._reset_next_step:
            return self.reset()
        task, physics = self._task, self._physics
        task.before_step(action, physics)
        physics.step(self._n_sub_steps)
        task.after_step(physics)
        reward = task.get_reward(physics)
        observation = task.get_observation(physics)
        if self._flat_observation:
            observation = control.flatten_observation(observation)
        self._step_count += 1
        discount = 1.0 if task.game_over else task.get_termination(physics)
        if discount is not None:
            self._reset_next_step = True
            return dm_env.TimeStep(dm_env.StepType.LAST, reward, discount, observation)
        return dm_env.TimeStep(dm_env.StepType.MID, reward, 1.0, observation)


def make_environment(task: Soccer, overrides: dict | None = None,
                     environment_kwargs: dict | None = None,
                     physics_timestep_s: float | None = None) -> SoccerEnvironment:
    """Compile the task's scene and wrap it in a dm_control ``Environment``.

    ``physics_timestep_s`` replaces the model file's timestep (it must divide the 60 Hz
    control step into a whole number of substeps).
    """
    scene = dataclasses.replace(task.scene, overrides=dict(overrides or {}),
                                timestep_s=physics_timestep_s)
    physics = Physics.from_model(dm_mujoco.wrapper.MjModel(build_model(scene)))
    n_sub_steps = CONTROL_TIMESTEP_S / physics.timestep()
    if abs(n_sub_steps - round(n_sub_steps)) > 1e-6:
        raise ValueError(f"timestep {physics.timestep()} s does not divide the 60 Hz control step")
    kwargs = {"legacy_step": Physics.legacy_step, **(environment_kwargs or {})}
    return SoccerEnvironment(physics, task, n_sub_steps=int(round(n_sub_steps)), **kwargs)


#: The factories of this module's tasks (:func:`irss_mj.tasks.load`).
SUITE = containers.TaggedTasks()


@SUITE.add("game")
def match(game_seconds: float = 120.0, random=None, overrides: dict | None = None,
          n_ally: int = 3, n_opponent: int = 3, environment_kwargs: dict | None = None,
          physics_timestep_s: float | None = None, **task_kwargs) -> SoccerEnvironment:
    """The 3 vs 3 match (2-minute games by default)."""
    task = Soccer(n_ally=n_ally, n_opponent=n_opponent, game_seconds=game_seconds,
                  random=random, **task_kwargs)
    return make_environment(task, overrides, environment_kwargs, physics_timestep_s)


@SUITE.add("game")
def match_2v2(game_seconds: float = 120.0, random=None, overrides: dict | None = None,
              environment_kwargs: dict | None = None, physics_timestep_s: float | None = None,
              **task_kwargs) -> SoccerEnvironment:
    """A 2 vs 2 match on the same field (the situations of the paper's section 4.1)."""
    return match(game_seconds, random, overrides, 2, 2, environment_kwargs,
                 physics_timestep_s, **task_kwargs)


__all__ = ["FIELD", "Physics", "RobotGeometry", "Soccer", "SoccerEnvironment", "GameStats",
           "Observation",
           "match", "match_2v2", "make_environment", "control_steps", "CONTROL_HZ",
           "CONTROL_TIMESTEP_S"]
