"""``python -m sysid record {wheels,ball} --out FILE``: run the targeted experiments on a
simulated robot whose parameters are the model's, overridden from ``--params FILE.json``,
and write a recording (format: :mod:`irss_mj.identification.recording`).

Experiments (60 Hz commands and samples; each starts still for ``PRE_ROLL_S``):

- wheels: small straight steps at several amplitudes (the servo gain and lag), spin steps
  at several amplitudes (the larger ones saturate the motors: turning inertia, so mass),
  a small straight chirp and a spin chirp (0.5 to 8 Hz); a hard straight step
  (``step_0.8``, on request) pitches the robot onto its casters; and steps on the *stand*
  (the robot clamped above the floor, wheels spinning free, encoders logged) at rim speeds
  from 0.1 to 2.5 m/s, the faster ones saturating the motors (gain, lag, gearbox damping
  and rotor inertia without the robot's mass);
- ball: coast-downs launched rolling at several speeds (rolling friction), launched
  sliding (sliding friction, until the ball rolls), straight wall shots at several angles
  (wall restitution) and shots at a parked robot's face (ball-robot restitution).

``--sensing ideal`` adds Gaussian noise of ``--noise`` metres to positions (heading noise
sqrt(2) sigma / 6.5 cm, as for two coils); ``--sensing physical`` measures the robot with
the magnetic pose sensor (:class:`irss_mj.sensing.MagneticPoseSensor`: coils, buried wires,
front end, EKF); the ball is always seen by the overhead camera (ideal plus ``--noise``).
Wheel encoders (stand runs always, floor runs with ``--encoders``) read the wheel joints'
angles plus Gaussian noise of ``--encoder-noise`` rad (default 1 mrad, 0 when ``--noise``
is 0).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from irss_mj import identification as ident
from irss_mj.identification import recording
from irss_mj.identification.recording import RecordingError

RATE_HZ = 60.0
PRE_ROLL_S = 0.15
PARKED = {"ally0": [-0.6, 0.5, 0.0], "opponent0": [0.6, -0.5, math.pi]}
BALL_PARKED = [0.6, 0.5]
#: Rim-speed steps on the stand (m/s; the left wheel's, the right one runs backwards at
#: half of it): the motors saturate above about 0.3 m/s.
STAND_SPEEDS = (0.1, 0.5, 1.5, 2.5)
#: Stand runs log the encoders (and hold the commands) at the physics rate: a free wheel's
#: servo settles in ~1.3 ms, its saturated spin-up lasts ~25 ms.
STAND_RATE_HZ = 960.0
#: A wheel on a stand starts still without settling: a short still lead-in suffices.
STAND_PRE_ROLL_S = 0.03
#: Encoder angle noise sigma (rad) when ``--noise`` is not 0 and none is given.
ENCODER_NOISE_RAD = 1e-3


# ---- experiment design ----------------------------------------------------------------------

def _hold(t_cmd: np.ndarray, left: np.ndarray, right: np.ndarray,
          rate_hz: float = RATE_HZ, pre_roll_s: float = PRE_ROLL_S) -> dict:
    n0 = int(round(pre_roll_s * rate_hz))
    t = np.arange(n0 + len(t_cmd)) / rate_hz
    ctrl = np.zeros((len(t), 2))
    ctrl[n0:, 0], ctrl[n0:, 1] = left, right
    return {"time": t, "control": ctrl}


def _step(v_left: float, v_right: float, on_s: float = 0.5, off_s: float = 0.3,
          rate_hz: float = RATE_HZ, pre_roll_s: float = PRE_ROLL_S) -> dict:
    t = np.arange(int(round((on_s + off_s) * rate_hz))) / rate_hz
    on = t < on_s
    return _hold(t, np.where(on, v_left, 0.0), np.where(on, v_right, 0.0), rate_hz,
                 pre_roll_s)


def wheel_experiments() -> list[dict]:
    """Steps, spins and chirps on the floor, steps on the stand; each dict has time,
    control, name, experiment, robots, ball and mount."""
    out = []
    start = {"ally0": [-0.55, 0.0, 0.0], "opponent0": PARKED["opponent0"]}

    for v in (0.03, 0.06, 0.1):
        out.append({**_step(v, v), "name": f"step_{v:g}", "experiment": "step"})
    for v in (0.1, 0.3, 0.6):
        out.append({**_step(-v, v), "name": f"spin_{v:g}", "experiment": "spin"})
    t = np.arange(int(round(1.5 * RATE_HZ))) / RATE_HZ
    f0, f1, T = 0.5, 8.0, 1.5
    sweep = np.sin(2 * np.pi * (f0 * t + (f1 - f0) * t**2 / (2 * T)))
    out.append({**_hold(t, 0.05 * sweep, 0.05 * sweep), "name": "chirp_0.05",
                "experiment": "chirp"})
    out.append({**_hold(t, -0.3 * sweep, 0.3 * sweep), "name": "spin_chirp_0.3",
                "experiment": "chirp"})
    # Hard straight steps pitch the robot onto a caster and back (its centre of mass sits
    # at axle height), which makes the cost ragged in kv and mass: recorded only on request.
    for v in (0.8,):
        out.append({**_step(v, v), "name": f"step_{v:g}", "experiment": "step",
                    "default": False})
    for v in STAND_SPEEDS:
        out.append({**_step(v, -v / 2, on_s=0.2, off_s=0.15, rate_hz=STAND_RATE_HZ,
                            pre_roll_s=STAND_PRE_ROLL_S),
                    "name": f"stand_{v:g}", "sample_rate_hz": STAND_RATE_HZ,
                    "experiment": "stand_step", "mount": "stand"})
    for seq in out:
        seq["robots"] = start
        seq["ball"] = BALL_PARKED
        seq.setdefault("mount", "floor")
    return out


def ball_experiments() -> list[dict]:
    """Coast-downs (rolling, sliding), wall shots and robot shots: launch state + length."""
    out = []
    parked = dict(PARKED)
    for v, dur in ((0.5, 1.5), (1.0, 1.2), (1.5, 0.8)):
        out.append({"name": f"coast_rolling_{v:g}", "experiment": "coast", "ball_spin":
                    "rolling", "launch": ([-0.6, 0.2], [v, 0.0]), "duration": dur,
                    "robots": parked})
    for v, dur in ((0.8, 1.2), (1.5, 0.8)):
        out.append({"name": f"coast_sliding_{v:g}", "experiment": "coast", "ball_spin":
                    "sliding", "launch": ([-0.6, -0.2], [v, 0.0]), "duration": dur,
                    "robots": parked})
    for deg in (90, 60, 45):  # angle to the left wall (y = 0.65)
        a = math.radians(deg)
        v = 0.8
        out.append({"name": f"wall_{deg}", "experiment": "wall", "ball_spin": "rolling",
                    "launch": ([-0.2, 0.35], [v * math.cos(a), v * math.sin(a)]),
                    "duration": 1.0, "robots": parked})
    target = {"ally0": [0.0, 0.0, 0.0], "opponent0": PARKED["opponent0"]}
    for deg in (0, 20):  # ball rolled at the robot's front face (x = +0.0375)
        a = math.radians(deg)
        v = 0.8
        out.append({"name": f"robot_{deg}", "experiment": "robot_shot", "ball_spin": "rolling",
                    "launch": ([0.3, 0.3 * math.tan(a)], [-v * math.cos(a), -v * math.sin(a)]),
                    "duration": 1.0, "robots": target})
    return out


# ---- simulation and sensing ----------------------------------------------------------------

def _noisy(kind: str, truth: np.ndarray, noise: float, rng: np.random.Generator) -> np.ndarray:
    if noise <= 0:
        return truth.copy()
    return truth + rng.standard_normal(truth.shape) * ident.sigmas(kind, noise)


def _magnetic(model, qpos: np.ndarray, dt: float, times: np.ndarray, seed: int) -> np.ndarray:
    """Robot poses of ``ally0`` as the magnetic sensor reports them at ``times``."""
    from irss_mj import sensing
    from irss_mj.sensing.synthetic import coil_positions

    fe = sensing.FrontEnd(n_robots=2)
    sensor = sensing.MagneticPoseSensor(fe, seed=seed)
    tq = np.arange(len(qpos)) * dt
    idx = ident.SceneIndex.of(model)
    truth = []
    for name in ("ally0", "opponent0"):
        qa = idx.robots[name][0]
        th = np.unwrap(ident.yaw(qpos[:, qa + 3:qa + 7]))
        truth.append(np.column_stack([qpos[:, qa], qpos[:, qa + 1], th]))

    def at(r: int, t: np.ndarray) -> np.ndarray:
        tr = truth[r]
        st = np.zeros((len(t), 5))
        for c in range(3):
            st[:, c] = np.interp(t, tq, tr[:, c])
        return st

    sensor.reset(np.stack([at(r, np.zeros(1))[0, :3] for r in range(2)]), 0.0)
    out = np.empty((len(times), 3))
    out[0] = at(0, times[:1])[0, :3]
    for k in range(1, len(times)):
        ts, ri, ci = sensor.slot_schedule(times[k - 1], times[k])
        st = np.zeros((len(ts), 5))
        for r in range(2):
            sel = ri == r
            st[sel] = at(r, ts[sel])
        xyz = coil_positions(st, fe.coil_offsets, ci)
        out[k] = sensor.step(ts, ri, ci, xyz, t_now=times[k])[0]
    out[:, 2] = ident.wrap(out[:, 2])
    return out


def record(kind: str, overrides: dict[str, float] | None = None, sensing: str = "ideal",
           noise: float = 1e-3, seed: int = 0, names: list[str] | None = None,
           encoders: bool = False, encoder_noise: float | None = None,
           ball_substeps: int = 1) -> recording.Recording:
    """Simulate the experiments of ``kind`` (all, or those named) on the overridden model.
    Stand runs log the wheel encoders; floor runs too with ``encoders``.  Ball experiments
    run at the match's physics step divided by ``ball_substeps``."""
    if kind not in recording.KINDS:
        raise RecordingError(f"kind must be one of {recording.KINDS}, got {kind!r}")
    if sensing not in ("ideal", "physical"):
        raise RecordingError(f"sensing must be 'ideal' or 'physical', got {sensing!r}")
    if not (noise >= 0 and math.isfinite(noise)):
        raise RecordingError(f"--noise must be >= 0, got {noise}")
    if kind == "ball" and (encoders or encoder_noise is not None):
        raise RecordingError("--encoders and --encoder-noise are for wheels recordings")
    if ident.checked_substeps(ball_substeps, "--ball-substeps") != 1 and kind != "ball":
        raise RecordingError("--ball-substeps is for ball recordings")
    if encoder_noise is None:
        encoder_noise = ENCODER_NOISE_RAD if noise > 0 else 0.0
    if not (encoder_noise >= 0 and math.isfinite(encoder_noise)):
        raise RecordingError(f"--encoder-noise must be >= 0, got {encoder_noise}")
    models = {"floor": ident.sysid_spec(overrides, ball_substeps=ball_substeps).compile()}
    dt = models["floor"].opt.timestep
    rng = np.random.default_rng(seed)
    design = wheel_experiments() if kind == "wheels" else ball_experiments()
    if names:
        unknown = set(names) - {d["name"] for d in design}
        if unknown:
            raise RecordingError(f"unknown experiments {sorted(unknown)}")
        design = [d for d in design if d["name"] in names]
    else:
        design = [d for d in design if d.get("default", True)]
    if any(d.get("mount") == "stand" for d in design):
        models["stand"] = ident.sysid_spec(overrides, stand=True).compile()
    seqs = []
    logged = False  # whether any sequence logs encoders
    for i, d in enumerate(design):
        model = models[d.get("mount", "floor")]
        if kind == "wheels":
            n = len(d["time"])
            on_stand = d["mount"] == "stand"
            seq = recording.RecordedSequence(
                d["name"], d["experiment"], d["time"], d["control"],
                np.zeros((n, 3)), np.zeros((n, 2)), d["robots"], tuple(d["ball"]), None,
                wheel_angle=np.zeros((n, 2)), mount=d["mount"])
            chans = ("wheels",) if on_stand else ("pose", "wheels")
            state0 = ident.settled_state(model, d["robots"], d["ball"])
        else:
            t = np.arange(int(round(d["duration"] * RATE_HZ)) + 1) / RATE_HZ
            seq = recording.RecordedSequence(
                d["name"], d["experiment"], t, np.zeros((len(t), 2)),
                np.zeros((len(t), 3)), np.zeros((len(t), 2)), d["robots"], (0.0, 0.0),
                d["ball_spin"])
            base = ident.settled_state(model, d["robots"], (0.0, 0.6))
            state0 = ident.with_ball(model, base, *d["launch"], d["ball_spin"])
        qpos, truth = ident.simulate(model, kind, seq, state0,
                                     chans if kind == "wheels" else None)
        row = {"time": seq.time, "control": seq.control, "name": d["name"],
               "experiment": d["experiment"], "robots": d["robots"]}
        if kind == "wheels":
            row["ball"] = d["ball"]
            row["mount"] = d["mount"]
            if "sample_rate_hz" in d:
                row["sample_rate_hz"] = d["sample_rate_hz"]
            angles, truth = truth[:, -2:], truth[:, :-2]
            if on_stand or encoders:
                logged = True
                row["wheel_angle"] = angles + (
                    rng.standard_normal(angles.shape) * encoder_noise if encoder_noise > 0
                    else 0.0)
            if on_stand:  # the robot does not move: no pose
                pass
            elif sensing == "physical":
                allq = np.vstack([state0[1:1 + model.nq][None], qpos])
                row["robot_pose"] = _magnetic(model, allq, dt, seq.time, seed * 1000 + i)
            else:
                row["robot_pose"] = _noisy(kind, truth, noise, rng)
        else:
            row["ball_spin"] = d["ball_spin"]
            row["ball_xy"] = _noisy(kind, truth, noise, rng)
        seqs.append(row)
    noise_m: float | None = noise
    if kind == "wheels" and sensing == "physical":
        noise_m = None  # the sensor's own noise: intervals use the fitted residual variance
    return recording.build(kind, seqs, sample_rate_hz=RATE_HZ, sensing=sensing,
                           noise_m=noise_m, params=overrides or {}, seed=seed,
                           encoder_noise_rad=encoder_noise if logged else None)


def read_params_json(path: str | None) -> dict[str, float]:
    """Overrides from a JSON object ``{name: value}`` or a fit's ``params.json``
    (``{name: {"value": ...}}``)."""
    if not path:
        return {}
    try:
        obj = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: cannot read parameters ({str(e).splitlines()[0]})") from None
    if isinstance(obj, dict) and "parameters" in obj:
        obj = obj["parameters"]
    if not isinstance(obj, dict):
        raise ValueError(f"{path}: parameters must be a JSON object")
    return {k: float(v["value"] if isinstance(v, dict) else v) for k, v in obj.items()}


def add_parser(sub) -> None:
    p = sub.add_parser("record", help="simulate the targeted experiments into a recording")
    p.add_argument("kind", choices=recording.KINDS)
    p.add_argument("--out", required=True, help="recording file to write (.npz)")
    p.add_argument("--params", help="JSON of parameter overrides for the simulated truth")
    p.add_argument("--sensing", choices=("ideal", "physical"), default="ideal")
    p.add_argument("--noise", type=float, default=1e-3,
                   help="position noise sigma in m (0: noise-free); default 1 mm")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--experiments", help="comma-separated subset of experiment names")
    p.add_argument("--encoders", action="store_true",
                   help="wheels: also log the wheel encoders on the floor runs "
                        "(stand runs always log them)")
    p.add_argument("--encoder-noise", type=float, default=None,
                   help="encoder angle noise sigma in rad (default 1 mrad; 0 with --noise 0)")
    p.add_argument("--ball-substeps", type=int, default=1,
                   help="ball: simulate at the match's physics step divided by this "
                        "(docs/sysid.md, 'Noisy bounces')")


def run(args) -> int:
    overrides = read_params_json(args.params)
    names = [s for s in args.experiments.split(",") if s] if args.experiments else None
    rec = record(args.kind, overrides, args.sensing, args.noise, args.seed, names,
                 encoders=args.encoders, encoder_noise=args.encoder_noise,
                 ball_substeps=args.ball_substeps)
    path = recording.save(rec, args.out)
    noise = "magnetic sensor" if rec.noise_m is None else f"noise {rec.noise_m:g} m"
    print(f"wrote {path}: {rec.n_sequences} sequences, {len(rec.time)} samples "
          f"({args.kind}, sensing {args.sensing}, {noise})")
    return 0
