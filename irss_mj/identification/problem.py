"""The ``mujoco.sysid`` problem over recordings of one kind.

Physical parameters enter the optimiser as scale factors of their nominal values (so every
decision variable is of order 1).  Every sequence carries nuisance parameters for its
start, because a real log never knows it exactly: ball sequences the offsets of the
ball's launch position and velocity (first guess: a line through the first samples),
wheel sequences the offsets of the robot's start pose (first guess: the mean of the still
samples before the first command) and of its encoders' zero.  They are fitted with the
physical parameters and count in the intervals.

Stand sequences run in a second scene (:func:`~irss_mj.identification.scenes.sysid_spec`
with ``stand``), so the problem holds one ``ModelSequences`` per mount in use.
"""

from __future__ import annotations

import contextlib
import copy
import io
import math
import os
from collections.abc import Callable, Iterator, Mapping, Sequence

import mujoco
import numpy as np
from absl import logging as absl_logging
from mujoco import sysid

from irss_mj import params as registry
from irss_mj.identification.forward import (
    CHANNEL_WIDTH,
    ball_start,
    channels,
    control_series,
    initial_state,
    measured_of,
    predicted_of,
    sigmas,
)
from irss_mj.identification.recording import MOUNTS, RecordedSequence, Recording
from irss_mj.identification.scenes import (
    shifted_robot,
    sysid_spec,
    with_ball,
    with_wheel_angles,
    wrap,
)

#: Fit range of each physical parameter: nominal / FIT_RANGE .. nominal * FIT_RANGE, inside
#: the registry's limits.
FIT_RANGE = 10.0
#: Finite-difference step on the scaled decision variables (contact solves are converged to
#: ~1e-10, so the default sqrt(eps) step would differentiate solver noise).
FD_STEP = 1e-3
#: A coarse finite-difference step (30 x :data:`FD_STEP`) that straddles the kinks of a
#: piecewise cost and so follows its envelope: used to cross them
#: (:func:`~irss_mj.identification.fitting.cross_kinks`) and to test whether an interval
#: describes the data or one piece of the cost
#: (:func:`~irss_mj.identification.diagnostics.flag_ragged`).
COARSE_FD_STEP = 3e-2
#: The toolbox's scipy backend (bounded trust-region Gauss-Newton) with its batched MuJoCo
#: finite-difference Jacobian and Jacobian column scaling.  Measured on the wheel problem:
#: it converged to round-off in 9 evaluations where the "mujoco" backend's
#: Levenberg-Marquardt stalled at 1% (its regulariser climbed and it stopped on
#: insufficient reduction).
OPTIMIZER = {"optimizer": "scipy_parallel_fd", "diff_step": FD_STEP, "x_scale": "jac"}
#: Samples kept clear of a ball's first contact in the launch fit (the first guess of the
#: launch, from which the contact time is predicted, is off by a sample or so).
FREE_ROLL_MARGIN = 2
#: Ball start nuisance: offsets in mm and cm/s, within these bounds.
NUISANCE_POS_MM = 30.0
NUISANCE_VEL_CMS = 30.0
NUISANCE_HEADING_MRAD = 100.0
NUISANCE_ENCODER_MRAD = 100.0
#: Single-point rollouts kept per sequence (:meth:`Problem._rollout`): the point the
#: optimiser stands at and the one it tries next.
RECENT_ROLLOUTS = 2


class Parameter(sysid.Parameter):
    """The toolbox's parameter with a faster deep copy: its arrays copied, its name, flag
    and modifier (a function, which ``copy.deepcopy`` shares anyway) kept.  The toolbox
    deep-copies the parameters once per candidate and sequence in every residual batch;
    measured on the wheels' default experiments (37 decision variables, 12 sequences),
    the generic ``copy.deepcopy`` was a third of a Jacobian's time."""

    def __deepcopy__(self, memo):
        new = object.__new__(type(self))
        new.__dict__.update({k: v.copy() if isinstance(v, np.ndarray) else v
                             for k, v in self.__dict__.items()})
        memo[id(self)] = new
        return new


class ParameterDict(sysid.ParameterDict):
    """The toolbox's parameter set with a faster deep copy (each :class:`Parameter`'s) and
    vector update (each free parameter's value set to its slice, as the toolbox's does,
    without a call per parameter): the toolbox copies and updates one set per candidate
    and sequence in every residual batch."""

    def __deepcopy__(self, memo):
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.parameters = {k: copy.deepcopy(p, memo) for k, p in self.parameters.items()}
        memo[id(self)] = new
        return new

    def update_from_vector(self, vector: np.ndarray) -> None:
        vector = np.atleast_1d(vector)
        free = [p for p in self.parameters.values() if not p.frozen]
        if vector.size != (n := sum(p.value.size for p in free)):
            raise ValueError(f"a vector of {vector.size} values for {n} free ones")
        start = 0
        for p in free:
            size = p.value.size
            p.value = vector[start:start + size].reshape(p.value.shape)
            start += size


class Problem:
    """A ``mujoco.sysid`` problem over some recordings of one kind.

    Args:
      recordings: recordings of one kind (``wheels`` or ``ball``).
      names: physical parameters to fit (default: the kind's group of
        :data:`irss_mj.params.SYSID_PARAMETERS`).
      nominal: overrides of the starting model (default: the models' own values).
      n_threads: rollout threads (default: every CPU).
      select: which sequences of the recordings to fit (default: all).
      ball_substeps: ball recordings: the sysid scene's physics step is the match's
        divided by this (:data:`~irss_mj.identification.scenes.FINE_BALL_SUBSTEPS`).
    """

    def __init__(self, recordings: Sequence[Recording], names: Sequence[str] | None = None,
                 nominal: Mapping[str, float] | None = None, n_threads: int | None = None,
                 select: Callable[[RecordedSequence], bool] | None = None,
                 ball_substeps: int = 1):
        kinds = {r.kind for r in recordings}
        if len(kinds) != 1:
            raise ValueError(f"recordings of one kind needed, got {sorted(kinds)}")
        self.kind = kinds.pop()
        self.names = list(names or registry.SYSID_PARAMETERS[self.kind])
        for n in self.names:
            registry.get_parameter(n)
        if ball_substeps != 1 and self.kind != "ball":
            raise ValueError("ball_substeps is for ball recordings, not "
                             f"{self.kind} ones")
        self.ball_substeps = ball_substeps
        self.spec = sysid_spec(nominal, ball_substeps=ball_substeps)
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
        self.params = ParameterDict()
        for n in self.names:
            self.params.add(self._physical(n))
        self.nuisance_names: list[tuple[str, ...]] = []
        self._ball0: list[tuple[np.ndarray, np.ndarray]] = []
        self.initial_states: list[np.ndarray] = []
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
                self.params.add(Parameter(c, 0.0, -bound, bound))
            self.nuisance_names.append(names_i)
            state = initial_state(model, self.kind, seq,
                                  self._ball0[i] if self._ball0 else None)
            meas = measured_of(self.kind, seq)
            ts = sysid.TimeSeries(
                seq.time[1:].copy(), meas[1:].copy(),
                {"measured": (sysid.SignalType.CustomObs, np.arange(meas.shape[1]))})
            self.initial_states.append(state)
            self._sensordata.append(ts)
            group = by_mount.setdefault(seq.mount, ([], [], [], []))
            for lst, v in zip(group, (seq.name, state, control_series(model, seq), ts),
                              strict=True):
                lst.append(v)
        self._seq_of = {id(st): i for i, st in enumerate(self.initial_states)}
        #: While True, residuals count only the free roll before each ball's first contact.
        self.free_roll_only = False
        self._free_roll: list[int] | None = None
        self._sigma = [sigmas(self.kind, nz, ch, en) for nz, ch, en in
                       zip(self.noise, self.channels, self.encoder_noise, strict=True)]
        self._models: dict[tuple, mujoco.MjModel] = {}
        self._applied: dict[int, tuple] = {}  # per spec, the values last applied to it
        #: Per sequence, the rollouts of the last :data:`RECENT_ROLLOUTS` single points
        #: evaluated, keyed by what determines them (the model's id, the sequence's
        #: nuisance offsets): ``key -> (model, trajectory)``.
        self._recent: list[dict[tuple, tuple]] = [{} for _ in self.sequences]
        with quiet():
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

        return Parameter(name, 1.0, lo / nom, hi / nom, modifier=modify)

    def physical_values(self, pd: sysid.ParameterDict) -> dict[str, float]:
        return {n: float(pd[n].value[0]) * self.nominal[n] for n in self.names}

    def build_model(self, pd: sysid.ParameterDict, spec: mujoco.MjSpec) -> mujoco.MjModel:
        """Compile the candidate (cached: nuisance-only changes reuse the model)."""
        key = (id(spec), *(float(pd[n].value[0]) for n in self.names))
        model = self._models.get(key)
        if model is None or self._applied.get(id(spec)) != key:
            # the spec holds the last model's values (the toolbox's save_results writes
            # it), re-applied only when they change: a Jacobian's columns that move
            # nuisance alone share the model
            for n in self.names:  # frozen ones too (validation holds them at given values)
                pd[n].apply_modifier(spec)
            self._applied[id(spec)] = key
        if model is None:
            if len(self._models) > 256:
                self._models.clear()
            model = self._models[key] = spec.compile()
        return model

    # -- rollouts and residuals --
    def start_state(self, model: mujoco.MjModel, i: int, pd: sysid.ParameterDict,
                    base: np.ndarray) -> np.ndarray:
        """Sequence ``i``'s start ``base`` moved by its nuisance offsets in ``pd``."""
        if not self.nuisance_names[i]:
            return base
        if self.kind == "wheels":
            seq = self.sequences[i]
            off = [1e-3 * float(pd[c].value[0]) for c in self.nuisance_names[i]]
            state = shifted_robot(model, base, *off[:3]) if seq.has_pose else base
            if seq.has_encoders and any(off[-2:]):
                state = with_wheel_angles(model, state, seq.wheel_angle[0] + np.array(off[-2:]))
            return state
        dx, dy, dvx, dvy = (float(pd[c].value[0]) for c in self.nuisance_names[i])
        xy, v = self._ball0[i]
        return with_ball(model, base, xy + 1e-3 * np.array([dx, dy]),
                         v + 1e-2 * np.array([dvx, dvy]), self.sequences[i].ball_spin)

    def _rollout(self, models, datas, control_signal, initial_states, param_dicts,
                 rollout_signal_mapping, rollout_state_mapping, ctrl_mapping):
        """The toolbox's rollout of sequence ``i`` for each candidate, each distinct one
        once: candidates that differ only in other sequences' nuisance offsets share it,
        and one already rolled out as a single point is reused.  The optimiser evaluates
        the point it steps to, then its Jacobian there, whose base point and unperturbed
        columns (every other sequence's offsets) are that point again: measured on the
        wheels' default experiments, a Jacobian cost 1.11 s and a point 0.20 s."""
        i = self._seq_of[id(initial_states[0])]
        keys, unique = [], {}
        for m, pd in zip(models, param_dicts, strict=True):
            # the model itself (not its values: a spec's history moves a recompiled model
            # by round-off), kept alive by the entries below so its id stays its own
            key = (id(m), tuple(float(pd[c].value[0]) for c in self.nuisance_names[i]))
            keys.append(key)
            if key not in unique:
                unique[key] = (m, pd)
        recent = self._recent[i]
        todo = [k for k in unique if k not in recent]
        new = {}
        if todo:
            ms = [unique[k][0] for k in todo]
            states = [self.start_state(m, i, pd, initial_states[0])
                      for m, pd in (unique[k] for k in todo)]
            trajs = sysid.sysid_rollout(
                ms, datas[:max(1, min(len(datas), len(ms)))], [control_signal[0]] * len(ms),
                states, rollout_signal_mapping, rollout_state_mapping, ctrl_mapping)
            new = {k: (m, t) for k, m, t in zip(todo, ms, trajs, strict=True)}
        if len(unique) == 1 and todo:
            if len(recent) >= RECENT_ROLLOUTS:
                recent.pop(next(iter(recent)))
            recent.update(new)
        return [(new[k] if k in new else recent[k])[1] for k in keys]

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
                mujoco.mj_setState(m, d, self.initial_states[i],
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
        with quiet():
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
def quiet() -> Iterator[None]:
    """Silence the toolbox's absl warnings (missing MjSensors: our observations are custom)
    and its optimiser's per-iteration printout."""
    old = absl_logging.get_verbosity()
    absl_logging.set_verbosity(absl_logging.ERROR)
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            yield
    finally:
        absl_logging.set_verbosity(old)
