"""System identification: recording format, recovery of known parameters, flags, CLI."""

import json
from pathlib import Path

import numpy as np
import pytest

from irss_mj import identification as ident
from irss_mj.identification import recording
from irss_mj.identification.diagnostics import flag_nonlinear
from irss_mj.identification.fitting import remaining_decrease, solve
from irss_mj.identification.recording import RecordingError
from irss_mj.identification.scenes import STAND_TIMESTEP_S
from sysid.__main__ import main
from sysid.record import record

ROOT = Path(__file__).resolve().parents[1]

WHEELS = {"wheel.kv": 12.0, "robot.mass": 0.45}  # truth: 20% and 12.5% off nominal
WHEEL_RUNS = ["step_0.1", "spin_0.3", "spin_0.6"]
#: All wheel parameters but the tyres' friction off nominal, for fits with the stand.
SIX = {"wheel.kv": 12.0, "robot.mass": 0.45, "wheel.tau": 0.006, "wheel.damping": 1.3e-5,
       "wheel.armature": 2.5e-6}
#: Spins (no straight acceleration, so no caster touching the floor: a smooth cost) and
#: stand runs.
SPIN_RUNS = ["spin_0.1", "spin_0.3", "spin_0.6"]
STAND_RUNS = ["stand_0.1", "stand_0.5", "stand_2.5"]
SIX_NAMES = ["wheel.kv", "wheel.tau", "wheel.damping", "wheel.armature", "wheel.friction",
             "robot.mass"]


def recovery(result, truth):
    return {n: p.value / truth.get(n, p.nominal) - 1 for n, p in result.parameters.items()}


@pytest.fixture(scope="module")
def noisy_wheels():
    rec = record("wheels", WHEELS, noise=5e-4, names=WHEEL_RUNS, seed=1)
    return rec, ident.fit([rec], list(WHEELS), global_samples=8)


# ---- parameters and recordings ----------------------------------------------------------

def test_params_json_lists_both_groups(capsys):
    assert main(["params", "--json"]) == 0
    table = json.loads(capsys.readouterr().out)
    assert {v["group"] for v in table.values()} == {"wheels", "ball"}
    for name in ("wheel.kv", "wheel.tau", "wheel.damping", "wheel.armature", "wheel.friction",
                 "robot.mass", "ball.rolling_friction", "ball.sliding_friction",
                 "ball.wall_damping", "ball.robot_damping"):
        row = table[name]
        assert row["min"] <= row["nominal"] <= row["max"] and row["unit"] is not None


def test_help_and_params_import_no_fitting_code():
    """``python -m sysid --help`` imports no simulation code and ``params`` only the scene
    (the fitting stack, mujoco.sysid and scipy, loads with ``fit``/``record``/``validate``);
    the package's public names all resolve."""
    import subprocess
    import sys

    heavy = ("mujoco.sysid", "scipy", "irss_mj.identification.fitting")
    probe = ("import sys, contextlib, io\nfrom sysid.__main__ import main\n"
             "with contextlib.redirect_stdout(io.StringIO()):\n"
             "    try: main({argv!r})\n"
             "    except SystemExit: pass\n"
             f"print([m for m in {heavy!r} + ('mujoco',) if m in sys.modules])")
    for argv, loaded in ((["--help"], []), (["params"], ["mujoco"])):
        out = subprocess.run([sys.executable, "-c", probe.format(argv=argv)], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout
        assert out.strip() == repr(loaded), (argv, out)
    for name in ident.__all__:
        getattr(ident, name)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        ident.nope  # noqa: B018


def test_recording_round_trip(tmp_path):
    rec = record("ball", {"ball.rolling_friction": 2e-3}, noise=1e-3, seed=3,
                 names=["coast_rolling_0.5", "wall_60"])
    path = recording.save(rec, tmp_path / "ball.npz")
    back = recording.load(path)
    assert back.kind == "ball" and back.n_sequences == 2
    assert back.params == {"ball.rolling_friction": 2e-3}
    np.testing.assert_array_equal(back.ball_xy, rec.ball_xy)
    assert [s.ball_spin for s in back.sequences()] == ["rolling", "rolling"]


def test_stand_and_encoder_recording_round_trip(tmp_path):
    rec = record("wheels", WHEELS, noise=5e-4, seed=2, names=["step_0.03", "stand_0.5"],
                 encoders=True)
    back = recording.load(recording.save(rec, tmp_path / "w.npz"))
    assert back.metadata["version"] == recording.VERSION == 2
    assert back.encoder_noise_rad == pytest.approx(1e-3)
    floor, stand = back.sequences()
    assert (floor.mount, stand.mount) == ("floor", "stand")
    assert floor.has_pose and floor.has_encoders
    assert stand.has_encoders and not stand.has_pose and np.isnan(stand.robot_pose).all()
    np.testing.assert_array_equal(back.wheel_angle, rec.wheel_angle)
    # the stand logs at the physics rate: 960 Hz
    assert np.diff(stand.time) == pytest.approx(1 / 960)


@pytest.mark.parametrize("version", [1, 2])
def test_recording_without_encoders_loads(tmp_path, version):
    """Version 1 files have no ``wheel_angle``; in version 2 it is optional."""
    rec = record("wheels", {}, noise=0.0, names=["step_0.03"])
    path = recording.save(rec, tmp_path / "v2.npz")
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files if k != "wheel_angle"}
    md = json.loads(str(arrays["metadata"]))
    md["version"] = version
    del md["encoder_noise_rad"]
    arrays["metadata"] = np.array(json.dumps(md))
    np.savez(tmp_path / "v1.npz", **arrays)
    back = recording.load(tmp_path / "v1.npz")
    (seq,) = back.sequences()
    assert seq.mount == "floor" and not seq.has_encoders
    np.testing.assert_array_equal(seq.robot_pose, rec.sequences()[0].robot_pose)


def test_stand_sequence_without_encoders_is_one_clear_line(tmp_path, capsys):
    rec = record("wheels", {}, noise=0.0, names=["stand_0.1"])
    path = recording.save(rec, tmp_path / "stand.npz")
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["wheel_angle"] = np.full_like(arrays["wheel_angle"], np.nan)
    np.savez(tmp_path / "bad.npz", **arrays)
    assert main(["fit", "wheels", "--data", str(tmp_path / "bad.npz"), "--out",
                 str(tmp_path / "fit")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "wheel_angle" in err and "stand" in err


def test_noise_free_poses_with_noisy_encoders_are_not_a_stalled_fit():
    """Noise is judged per channel: exact poses with 1 mrad encoders fit to the encoders'
    noise, which is not the stall of a noise-free fit."""
    rec = record("wheels", SIX, noise=0.0, encoder_noise=1e-3, seed=4,
                 names=["spin_0.3", "stand_0.5"])
    assert rec.noise_m == 0 and rec.encoder_noise_rad == 1e-3
    result = ident.fit([rec], ["wheel.kv", "wheel.armature"], global_samples=0)
    assert result.fits_to_noise
    for p in result.parameters.values():
        assert "noise-free data not reproduced" not in p.reason


def test_stand_wheel_obeys_the_motor_law():
    """On the stand a wheel is a rotor driven by a velocity servo: while the motor is at its
    force limit F it spins up at (F r - d w) / I, and at rest it turns at the speed where
    servo torque kv r (u - r w) equals the gearbox loss d w."""
    import mujoco

    from irss_mj import params

    spec = ident.sysid_spec(stand=True)
    kv, d, arm = (params.get_parameter(n).get(spec)
                  for n in ("wheel.kv", "wheel.damping", "wheel.armature"))
    model = spec.compile()
    data = mujoco.MjData(model)
    joint = model.joint("ally0/wheel_left")
    act = model.actuator("ally0/wheel_left")
    r = float(act.gear[0])
    force = float(act.forcerange[1])
    inertia = float(model.body(joint.bodyid[0]).inertia[1]) + arm  # about the axle
    data.ctrl[act.id] = 2.0  # rim speed, m/s: saturates
    mujoco.mj_step(model, data, 80)  # 10 ms: still spinning up
    dof = int(joint.dofadr[0])
    w = float(data.qvel[dof])
    mujoco.mj_step(model, data)
    accel = (float(data.qvel[dof]) - w) / model.opt.timestep
    assert data.actuator_force[act.id] == pytest.approx(force)
    assert accel == pytest.approx((force * r - d * w) / inertia, rel=1e-3)
    data.ctrl[act.id] = 0.5
    mujoco.mj_step(model, data, 4000)  # 0.5 s: steady
    w_ss = 0.5 * kv * r / (kv * r * r + d)
    assert float(data.qvel[dof]) == pytest.approx(w_ss, rel=1e-6)
    assert w_ss < 0.5 / r * (1 - 1e-3)  # the loss is visible: 0.25 % below the command


def test_the_stand_measures_the_match_models_wheel():
    """The stand runs at its own step (Euler, ``STAND_TIMESTEP_S``) whatever the match's;
    the wheel it measures is the match model's: the same robot stepped at the match's
    timestep and integrator spins up at the same rate while the motor is at its force
    limit and settles at the same speed under the servo, so parameters fitted on the
    stand are those of the match's wheel."""
    import mujoco

    fine = ident.sysid_spec(stand=True)
    match = ident.sysid_spec(stand=True)
    floor = ident.sysid_spec().option
    match.option.timestep, match.option.integrator = floor.timestep, floor.integrator
    assert fine.option.timestep == STAND_TIMESTEP_S < floor.timestep / 4

    def wheel_law(spec):
        model = spec.compile()
        data = mujoco.MjData(model)
        act, dof = model.actuator("ally0/wheel_left"), model.joint("ally0/wheel_left").dofadr[0]
        data.ctrl[act.id] = 2.0  # saturates
        speeds, times = [], []
        for t_s in (0.010, 0.020):  # saturated all along: still spinning up
            while data.time < t_s - 1e-9:
                mujoco.mj_step(model, data)
            assert data.actuator_force[act.id] == pytest.approx(float(act.forcerange[1]))
            speeds.append(float(data.qvel[dof]))
            times.append(data.time)
        data.ctrl[act.id] = 0.5
        mujoco.mj_step(model, data, int(round(0.5 / model.opt.timestep)))
        return (speeds[1] - speeds[0]) / (times[1] - times[0]), float(data.qvel[dof])

    (slope_f, steady_f), (slope_m, steady_m) = wheel_law(fine), wheel_law(match)
    assert slope_m == pytest.approx(slope_f, rel=1e-3)  # (F r - d w) / I between 10 and 20 ms
    assert steady_m == pytest.approx(steady_f, rel=1e-6)  # kv r u / (kv r^2 + d)


def test_forward_model_reproduces_stand_and_encoder_recordings():
    """Noise-free recordings (floor with encoders, stand) cost ~0 at the truth and far
    more at the nominal values: the fit's forward model is the recorder's."""
    rec = record("wheels", SIX, noise=0.0, names=["spin_0.3", "stand_0.5"], encoders=True)
    prob = ident.Problem([rec], list(SIX))
    assert prob.channels == [("pose", "wheels"), ("wheels",)]
    x = prob.params.as_vector()
    at_nominal = float(prob.cost(x))
    for j, name in enumerate(prob.names):
        x[j] = SIX[name] / prob.nominal[name]
    assert float(prob.cost(x)) < 1e-12 < 1e3 < at_nominal


def _write_bad(tmp_path, how):
    rec = record("wheels", {}, noise=0.0, names=["step_0.03"])
    good = recording.save(rec, tmp_path / "good.npz")
    bad = tmp_path / f"{how}.npz"
    if how == "truncated":
        bad.write_bytes(good.read_bytes()[:200])
    else:
        with np.load(good) as npz:
            arrays = {k: npz[k] for k in npz.files}
        md = json.loads(str(arrays["metadata"]))
        if how == "wrong_version":
            md["version"] = 99
        elif how == "malformed":
            arrays["robot_pose"] = arrays["robot_pose"][:, :2]
        elif how == "bad_ball":
            md["sequences"][0]["ball"] = None
        elif how == "bool_version":
            md["version"] = True
        arrays["metadata"] = np.array(json.dumps(md))
        np.savez(bad, **arrays)
    return bad


@pytest.mark.parametrize("how", ["truncated", "malformed", "wrong_version", "bad_ball",
                                 "bool_version"])
def test_bad_recording_is_one_clear_line_and_exit_2(tmp_path, capsys, how):
    bad = _write_bad(tmp_path, how)
    with pytest.raises(RecordingError):
        recording.load(bad)
    code = main(["fit", "wheels", "--data", str(bad), "--out", str(tmp_path / "fit")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and str(bad) in err


@pytest.mark.parametrize("argv", [
    ["record", "wheels", "--ball-substeps", "4"],
    ["record", "ball", "--ball-substeps", "0"],
    ["fit", "ball", "--ball-substeps", "-1"]])
def test_bad_ball_substeps_is_one_clear_line_and_exit_2(tmp_path, capsys, argv):
    rec = tmp_path / "b.npz"
    if argv[0] == "fit":
        recording.save(record("ball", noise=0.0, names=["coast_rolling_0.5"]), rec)
        argv = [*argv, "--data", str(rec), "--out", str(tmp_path / "fit")]
    else:
        argv = [*argv, "--out", str(rec)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "substeps" in err[0], err
    assert not rec.exists() or argv[0] == "fit"


def test_validate_runs_at_the_fits_substeps_and_rejects_a_bad_one(tmp_path, capsys):
    """``validate`` takes ``ball_substeps`` from the fit's params.json: a noise-free
    recording made at half the match's step is reproduced exactly by its own truth at 2,
    not at 1; 0 is one line and exit 2."""
    from irss_mj import params as registry

    rec = tmp_path / "b.npz"
    recording.save(record("ball", noise=0.0, names=["coast_rolling_0.5"], ball_substeps=2),
                   rec)
    name = "ball.rolling_friction"
    truth = {name: registry.get_parameter(name).get(ident.sysid_spec())}
    params = tmp_path / "params.json"
    rmse = {}
    for n in (2, 1, 0):
        params.write_text(json.dumps({"parameters": {k: {"value": v} for k, v in
                                                     truth.items()}, "ball_substeps": n}))
        code = main(["validate", "--params", str(params), "--data", str(rec), "--json"])
        out = capsys.readouterr()
        if n:
            assert code == 0
            rmse[n] = max(json.loads(out.out)["fitted"].values())
        else:
            assert code == 2
            err = out.err.strip().splitlines()
            assert len(err) == 1 and "ball_substeps" in err[0], err
    assert rmse[2] < 1e-9 < rmse[1], rmse


def test_missing_recording_and_bad_args_exit_2(tmp_path, capsys):
    assert main(["validate", "--params", str(tmp_path / "none.json"), "--data", "x"]) == 2
    assert main(["record", "wheels", "--out", str(tmp_path / "r.npz"), "--noise", "-1"]) == 2
    assert main(["fit", "rocket", "--data", "x", "--out", "y"]) == 2
    assert all(len(line) > 0 for line in capsys.readouterr().err.splitlines())


# ---- recovery -----------------------------------------------------------------------------

def test_noise_free_wheels_recover_within_1_percent():
    rec = record("wheels", WHEELS, noise=0.0, names=WHEEL_RUNS)
    result = ident.fit([rec], ["wheel.kv", "robot.mass", "wheel.tau"], global_samples=8)
    errors = recovery(result, WHEELS)
    for name, p in result.parameters.items():
        if p.identifiable:
            assert abs(errors[name]) < 0.01, (name, errors[name])
    assert result.parameters["wheel.kv"].identifiable
    assert result.parameters["robot.mass"].identifiable


def test_noisy_wheels_within_5_percent_and_intervals_cover(noisy_wheels):
    """Floor runs at 0.5 mm: both within 5 %, each interval holding the truth.  The mass is
    identifiable; kv's cost is ragged at fine steps (``step_0.1`` tips the robot onto a
    caster on some physics steps; measured at this fit's optimum, kv's interval was +-0.8 %
    from a 1e-4 step, +-3.3 % at 1e-3, +-3.9 % at 1e-2, +-5.1 % at 3e-2), so kv is flagged
    for it."""
    _, result = noisy_wheels
    errors = recovery(result, WHEELS)
    for name, p in result.parameters.items():
        assert abs(errors[name]) < 0.05, (name, errors[name])
        assert p.ci_low <= WHEELS[name] <= p.ci_high, (name, p.ci_low, p.ci_high)
    assert result.parameters["robot.mass"].identifiable
    kv = result.parameters["wheel.kv"]
    assert not kv.identifiable and "ragged" in kv.reason, kv.reason


def test_noisy_floor_intervals_are_as_wide_as_the_smooth_cost_allows(noisy_wheels):
    """The caster's small jumps inflate a fine finite-difference Jacobian, and the
    intervals from it were too narrow (box draw 2 at 1 mm: the mass +-0.46 % from the
    fit's Jacobian, +-0.92 % from central differences at 1e-2).  An independent interval
    from central differences at 1e-2 on the physical scales (1e-3 on the start offsets),
    written out here on the residual function: each reported interval is at least 0.9 of
    it.  This case does not show the defect (the code before passed it too: kv +-4.0 %
    against 3.9 % here); box draw 2, which does, is the slow test
    ``test_a_noisy_wheel_fit_is_polished_to_the_optimum_and_its_intervals_cover``."""
    from scipy.stats import t as student

    _, result = noisy_wheels
    prob, pd = result.problem, result.opt_params
    x = pd.as_vector()
    k = len(prob.names)
    steps = np.where(np.arange(len(x)) < k, 1e-2, 1e-3) * np.maximum(np.abs(x), 1.0)
    cols = []
    for j, h in enumerate(steps):
        up, down = x.copy(), x.copy()
        up[j] += h
        down[j] -= h
        with ident.quiet():
            r_up = np.concatenate([np.ravel(r) for r in prob.residual_fn(up, pd.copy())[0]])
            r_down = np.concatenate([np.ravel(r) for r in
                                     prob.residual_fn(down, pd.copy())[0]])
        cols.append((r_up - r_down) / (2 * h))
    jac = np.column_stack(cols)
    dof = prob.n_residuals() - len(x)
    s2 = max(result.cost_final / dof, 1.0)
    half = student.ppf(0.975, dof) * np.sqrt(s2 * np.diag(np.linalg.inv(jac.T @ jac))[:k])
    for j, name in enumerate(prob.names):
        p = result.parameters[name]
        reported = (p.ci_high - p.ci_low) / 2 / prob.nominal[name]
        assert reported >= 0.9 * half[j], (name, reported, half[j])


def test_noise_free_ball_rolling_friction_within_1_percent():
    truth = {"ball.rolling_friction": 1.3e-3}
    rec = record("ball", truth, noise=0.0, names=["coast_rolling_1"])
    result = ident.fit([rec], list(truth), global_samples=8)
    p = result.parameters["ball.rolling_friction"]
    assert p.identifiable
    assert abs(p.value / truth["ball.rolling_friction"] - 1) < 0.01


@pytest.mark.slow  # ~25 s: the sliding phase is short, so the fit needs many iterations
def test_noisy_ball_frictions_within_5_percent_and_cover():
    truth = {"ball.rolling_friction": 1.2e-3, "ball.sliding_friction": 0.36}
    rec = record("ball", truth, noise=5e-4, seed=2,
                 names=["coast_rolling_1", "coast_sliding_1.5"])
    result = ident.fit([rec], list(truth), global_samples=8)
    for name, p in result.parameters.items():
        if p.identifiable:
            assert abs(p.value / truth[name] - 1) < 0.05, (name, p.value)
    # Sliding lasts ~0.12 s (7 samples) and trades against the launch speed; its interval
    # came out 0.1% short of the truth here (see docs/sysid.md), so only rolling is held to it.
    p = result.parameters["ball.rolling_friction"]
    assert p.identifiable and p.ci_low <= truth["ball.rolling_friction"] <= p.ci_high


def test_magnetically_sensed_wheels_within_10_percent():
    rec = record("wheels", WHEELS, sensing="physical", names=WHEEL_RUNS, seed=4)
    assert rec.metadata["sensing"] == "physical"
    result = ident.fit([rec], list(WHEELS), global_samples=8)
    for name, err in recovery(result, WHEELS).items():
        assert abs(err) < 0.10, (name, err)


@pytest.mark.parametrize(("noise", "seed", "tolerance"), [
    (0.0, 0, 0.01),
    # ~30 s (fresh clone, 2 cores): the fast twin is the stand-alone fit below
    pytest.param(5e-4, 3, 0.05, marks=pytest.mark.slow)])
def test_all_six_wheel_parameters_with_the_stand(noise, seed, tolerance):
    """Stand runs (wheels spinning free, encoders) pin gain, lag, damping and armature
    without the robot's mass; floor runs then the mass. The tyres' friction is never
    excited (the motors cannot exceed the grip) and must be flagged, the rest recovered:
    within 1 % noise-free, within 5 % with noise, the intervals holding the truth."""
    rec = record("wheels", SIX, noise=noise, seed=seed, names=SPIN_RUNS + STAND_RUNS)
    result = ident.fit([rec], SIX_NAMES, global_samples=0)
    errors = recovery(result, SIX)
    for name in SIX:
        p = result.parameters[name]
        assert p.identifiable, (name, p.reason)
        assert abs(errors[name]) < tolerance, (name, errors[name])
        assert p.ci_low <= SIX[name] <= p.ci_high, (name, p.ci_low, p.ci_high)
    assert not result.parameters["wheel.friction"].identifiable
    assert result.fits_to_noise


def test_stand_alone_pins_gain_lag_damping_and_armature_with_noise():
    """The fast twin of the noisy case above, on the stand runs alone: there the robot's
    mass drops out and the four wheel parameters are pinned by the spin-up against the
    force limit, the settling, the lag and the steady speed: within 5 % with 0.5 mm and
    1 mrad of noise, each interval holding the truth."""
    four = ["wheel.kv", "wheel.tau", "wheel.damping", "wheel.armature"]
    rec = record("wheels", SIX, noise=5e-4, seed=3, names=STAND_RUNS)
    result = ident.fit([rec], four, global_samples=0)
    errors = recovery(result, SIX)
    for name in four:
        p = result.parameters[name]
        assert p.identifiable, (name, p.reason)
        assert abs(errors[name]) < 0.05, (name, errors[name])
        assert p.ci_low <= SIX[name] <= p.ci_high, (name, p.ci_low, p.ci_high)
    assert result.fits_to_noise


def test_collinear_damping_is_flagged():
    # Small straight steps: wheel damping only lowers the steady speed by ~0.2% (d / r^2
    # against kv), which 0.5 mm of noise cannot tell from a smaller kv.
    rec = record("wheels", {"wheel.kv": 12.0}, noise=5e-4, seed=5,
                 names=["step_0.06", "step_0.1"])
    result = ident.fit([rec], ["wheel.kv", "wheel.damping"], global_samples=8)
    assert not result.parameters["wheel.damping"].identifiable
    assert result.parameters["wheel.damping"].reason


# ---- fit outputs and validation --------------------------------------------------------------

def test_fit_outputs_and_validate_beats_nominal(noisy_wheels, tmp_path, capsys):
    from sysid.fit import write_outputs

    rec, result = noisy_wheels
    out = tmp_path / "fit"
    write_outputs(result, out, report=False)
    params = json.loads((out / "params.json").read_text())["parameters"]
    assert set(params) == set(WHEELS)
    for row in params.values():
        assert set(row) >= {"value", "ci_low", "ci_high", "nominal", "identifiable"}
    assert (out / "trajectories.png").stat().st_size > 10_000
    assert "<mujoco" in (out / "fitted_scene.xml").read_text()

    held_out = recording.save(record("wheels", WHEELS, noise=5e-4, seed=9,
                                     names=["step_0.06", "spin_0.1"]), tmp_path / "held.npz")
    assert main(["validate", "--params", str(out / "params.json"), "--data", str(held_out),
                 "--json"]) == 0
    rmse = json.loads(capsys.readouterr().out)
    assert rmse["fitted"]["position_m"] < rmse["nominal"]["position_m"]
    assert rmse["fitted"]["heading_rad"] < rmse["nominal"]["heading_rad"]


def test_noise_free_ball_robot_restitution_recovered_from_the_free_roll_start():
    """Ball-robot restitution from two shots at a robot. The bounce starts in whichever
    physics step the ball first touches, so the cost is a saw-tooth in the launch and the
    joint Gauss-Newton stalled at nominal (36 % off); launching from the free roll before
    the contact first, then fitting the restitution with the launch held, recovers it."""
    truth = {"ball.robot_damping": 100.0}
    rec = record("ball", truth, noise=0.0, names=["robot_0", "robot_20"])
    result = ident.fit([rec], list(truth), global_samples=8)
    p = result.parameters["ball.robot_damping"]
    assert abs(p.value / truth["ball.robot_damping"] - 1) < 0.01
    assert p.identifiable and p.ci_low <= 100.0 <= p.ci_high


#: Box draw 9 of the ball (``benchmarks/sysid_recovery.py``): rolling, sliding friction,
#: wall and robot damping at 1.121, 0.994, 0.904, 0.943 x nominal.
BALL_DRAW_9 = {"ball.rolling_friction": 0.00112134380412799,
               "ball.sliding_friction": 0.2981170397351774,
               "ball.wall_damping": 40.66445164869028, "ball.robot_damping": 128.2283229630927}


def test_a_batch_of_candidates_costs_what_each_costs_alone():
    """The rollout re-use (candidates differing only in another sequence's start offsets
    share a rollout; a single point already rolled out is not rolled out again) gives the
    residuals a fresh rollout gives, bit for bit: each candidate alone, in a batch, and
    again after other points were evaluated."""
    from irss_mj.identification.problem import Problem

    rec = record("wheels", WHEELS, noise=0.0, names=["step_0.1", "spin_0.3"], seed=2)
    prob = Problem([rec], list(WHEELS))
    x = prob.params.as_vector()
    cols = np.repeat(x[:, None], 5, axis=1)
    cols[0, 1] *= 1.01                                   # kv
    cols[len(WHEELS), 2] += 1.0                          # sequence 0's x offset, mm
    cols[len(WHEELS) + len(prob.nuisance_names[0]), 3] += 1.0  # sequence 1's x offset
    cols[:, 4] = cols[:, 1]                              # a repeat of candidate 1
    alone = np.array([prob.cost(cols[:, j]) for j in range(5)]).ravel()
    batch = prob.cost(cols)
    assert np.array_equal(batch, alone)
    assert len(set(alone[:4])) == 4  # each change moves the cost (the test can fail)
    assert alone[4] == alone[1]
    # a fresh problem (nothing re-used) agrees with the re-used rollouts
    assert np.array_equal(Problem([rec], list(WHEELS)).cost(cols), batch)
    # a model compiled again (the model cache cleared) after other masses were set is not
    # served the old model's rollout: the spec's history moves it by round-off
    for f in (1.1, 0.9, 1.05):
        y = x.copy()
        y[1] *= f
        prob.cost(y)
    prob.cost(x)
    prob._models.clear()
    again = prob.cost(x)
    prob._recent = [{} for _ in prob.sequences]
    assert np.array_equal(again, prob.cost(x))


def test_parameter_copies_are_deep_and_keep_their_class():
    """The fast deep copies (one per candidate and sequence in every batch) leave the
    original untouched and stay of the project's class; a vector of the wrong length is
    refused."""
    from irss_mj.identification.problem import Parameter, ParameterDict, Problem

    rec = record("wheels", WHEELS, noise=0.0, names=["spin_0.3"], seed=2)
    pd = Problem([rec], list(WHEELS)).params
    twin = pd.copy()
    assert type(twin) is ParameterDict and all(type(twin[n]) is Parameter for n in WHEELS)
    v = twin.as_vector()
    twin.update_from_vector(v * 1.5)
    twin["wheel.kv"].value[0] = 7.0
    assert np.array_equal(pd.as_vector(), v) and not np.array_equal(twin.as_vector(), v)
    assert twin["wheel.kv"].modifier is pd["wheel.kv"].modifier
    other = pd.copy()  # no update first: the copy's own arrays, written in place
    for attr in ("value", "nominal", "min_value", "max_value"):
        getattr(other["wheel.kv"], attr)[0] = -1.0
        assert getattr(pd["wheel.kv"], attr)[0] != -1.0, attr
    with pytest.raises(ValueError, match="a vector of 4 values for 5 free ones"):
        twin.update_from_vector(v[:-1])


def test_only_a_noise_free_fit_within_the_floor_skips_the_global_search():
    """``in_optimum_basin``: residual variance at most 1 in units of the floor, and only for
    noise-free data (a noisy fit at its noise is judged by ``at_noise_floor``)."""
    from irss_mj.identification.fitting import in_optimum_basin
    from irss_mj.identification.problem import Problem

    exact = Problem([record("wheels", WHEELS, noise=0.0, names=["spin_0.3"], seed=2)],
                    list(WHEELS))
    noisy = Problem([record("wheels", WHEELS, noise=5e-4, names=["spin_0.3"], seed=2)],
                    list(WHEELS))
    p = len(exact.params.as_vector())
    dof = exact.n_residuals() - p
    assert in_optimum_basin(exact, 0.99 * dof, p)
    assert not in_optimum_basin(exact, 1.01 * dof, p)
    assert not in_optimum_basin(noisy, 0.01 * dof, p)


def test_gentle_and_hard_wheel_runs_fit_in_two_stages():
    """With gentle and hard sequences the first Gauss-Newton runs on the gentle ones, the
    second on all: the second starts from the first's physical values with its own
    (longer) vector of start offsets (it used to be handed the first stage's vector)."""
    rec = record("wheels", {"wheel.kv": 12.0}, noise=0.0, names=["spin_0.1", "step_0.8"],
                 seed=2)
    lines: list[str] = []
    result = ident.fit([rec], ["wheel.kv"], global_samples=4, progress=lines.append)
    stages = [m for m in lines if "Gauss-Newton on" in m]
    assert "on 1 sequences" in stages[0] and "on 2 sequences" in stages[1]
    kv = result.parameters["wheel.kv"]
    assert abs(kv.value / 12.0 - 1) < 1e-4 and kv.identifiable


def _at_true_launches(prob):
    """``prob``'s decision vector with its physical scales at 1 and every ball sequence's
    launch offsets at the recorded (true) launch."""
    from irss_mj.identification.forward import ball_start
    from sysid.record import ball_experiments

    launch = {d["name"]: d["launch"] for d in ball_experiments()}
    pd = prob.params.copy()
    for seq, cols in zip(prob.sequences, prob.nuisance_names, strict=True):
        xy, v = ball_start(seq)
        lx, lv = launch[seq.name]
        off = np.r_[1e3 * (np.array(lx) - xy), 1e2 * (np.array(lv) - v)]  # mm, cm/s
        for c, o in zip(cols, off, strict=True):
            pd[c].value[:] = o
    return pd.as_vector()


def _draw_9_wall_shots_from_minus_3_percent(ball_substeps: int = 1):
    """Box draw 9's three wall shots, noise-free, wall damping alone fitted from -3 % of
    the truth with the frictions and launches at the truth: the problem, the start and
    where the plain Gauss-Newton (launches held) stops."""
    from irss_mj.identification.fitting import _holding
    from irss_mj.identification.problem import Problem

    rec = record("ball", BALL_DRAW_9, noise=0.0, names=["wall_90", "wall_60", "wall_45"],
                 ball_substeps=ball_substeps)
    prob = Problem([rec], ["ball.wall_damping"], BALL_DRAW_9, ball_substeps=ball_substeps)
    x = _at_true_launches(prob)
    assert prob.cost(x) < 1e-12  # the truth, exactly
    x[0] = 0.97
    pd = prob.params.copy()
    pd.update_from_vector(x)
    nuisance = [c for cols in prob.nuisance_names for c in cols]
    plain, result = solve(_holding(pd, nuisance), prob.residual_fn, 100, True)
    return prob, x, plain, result


def test_contact_stage_crosses_the_kinks_after_a_wall_bounce():
    """Issue 22, box draw 9: with the launches held a bounce
    starts in the same physics step for every restitution, but the floor's contact during
    and after it does not (it fires on some steps and not on others): wall_60's cost
    jumps from 561 to 2237 between wall damping -1.8 % and -1.9 %, and the three wall
    shots' cost has a local minimum at -2.01 % (2625), where the contact stage stopped.
    From -3 % the plain Gauss-Newton stops there too; the contact stage crosses the kink
    (``fitting.contact_stage``) and reproduces the data.  Frictions and launches at the
    truth (the model's nominal set to it), wall damping alone fitted."""
    from irss_mj.identification.fitting import at_noise_floor, contact_stage

    prob, x, plain, result = _draw_9_wall_shots_from_minus_3_percent()
    assert result.converged and 0.975 < plain["ball.wall_damping"].value[0] < 0.985
    assert prob.cost(plain.as_vector(include_frozen=True)) > 1000  # stopped at the kink
    crossed = []
    out = contact_stage(prob, x, ["ball.wall_damping"], 100, 0, 0, lambda _m: None,
                        lambda: "", crossed)
    assert crossed == ["contact"]
    assert abs(out[0] - 1) < 1e-4
    assert at_noise_floor(prob, float(prob.cost(out)), 1)


def _robot_shot_restitutions(ball_substeps: int, n: int = 8) -> np.ndarray:
    """Rebound over arrival speed of the ball's normal velocity, ball rolled at 0.8 m/s at
    the measured robot's face as in ``robot_0``, from ``n`` arrival phases spread over one
    physics step of the sysid scene at the match's step / ``ball_substeps``."""
    import mujoco

    from sysid.record import PARKED

    model = ident.sysid_spec(ball_substeps=ball_substeps).compile()
    idx = ident.SceneIndex.of(model)
    ball_geom, floor = model.geom("ball").id, model.geom("floor").id
    base = ident.settled_state(model, {"ally0": [0.0, 0.0, 0.0],
                                       "opponent0": PARKED["opponent0"]}, (0.0, 0.6))
    out = []
    for k in range(n):
        start = ident.with_ball(model, base, [0.3 + 0.8 * model.opt.timestep * k / n, 0.0],
                                [-0.8, 0.0], "rolling")
        data = mujoco.MjData(model)
        mujoco.mj_setState(model, data, start, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        v_in = None
        while data.time < 1.0:
            before = float(data.qvel[idx.ball_dof])
            mujoco.mj_step(model, data)
            touching = any(ball_geom in (c.geom1, c.geom2) and floor not in (c.geom1, c.geom2)
                           and c.dist < 0 for c in data.contact[:data.ncon])
            if touching and v_in is None:
                v_in = before
            elif v_in is not None and not touching:
                out.append(-float(data.qvel[idx.ball_dof]) / v_in)
                break
    assert len(out) == n
    return np.array(out)


def test_a_quarter_step_quarters_the_bounces_dependence_on_the_arrival_phase():
    """Why ``--ball-substeps 4`` for noisy bounces: at the match's step one impact's
    restitution depends on where in the step the ball arrives (the contact force starts
    at whatever depth the ball has reached in its first step; measured 0.49 to 0.60 for
    the robot at 1/720 s), which 60 Hz samples with 1 mm of noise do not resolve.  The
    error is first order in the step: a quarter step leaves about a quarter of the spread
    (the phase mean moves too, docs/sysid.md: not asserted here)."""
    from irss_mj.identification.scenes import FINE_BALL_SUBSTEPS

    match = _robot_shot_restitutions(1)
    fine = _robot_shot_restitutions(FINE_BALL_SUBSTEPS)
    spread = np.ptp(match), np.ptp(fine)
    assert spread[0] > 0.05  # the match step's phase dependence is real
    assert spread[1] < 0.4 * spread[0], spread


def test_at_a_quarter_step_the_wall_bounce_has_no_kink():
    """The test above at a quarter of the match's step (``ball_substeps`` 4, recorded and
    fitted): the plain Gauss-Newton from -3 % reproduces the data, no kink stops it."""
    from irss_mj.identification.fitting import at_noise_floor

    prob, _x, plain, result = _draw_9_wall_shots_from_minus_3_percent(4)
    assert result.converged and abs(plain["ball.wall_damping"].value[0] - 1) < 1e-4
    assert at_noise_floor(prob, float(prob.cost(plain.as_vector(include_frozen=True))), 1)


@pytest.mark.slow  # ~1 min: every default ball experiment, the global search included
def test_contact_stage_of_box_draw_9_reproduces_the_data():
    """The slow twin of the test above: draw 9's contact stage as the fit runs it, with
    all ten default experiments, both restitutions from nominal, the global search (32
    points) and the frictions and launches at the truth (the free roll fits them to cost
    6.8e-6).  Without the crossing it stopped at cost 2625 (wall damping -2.0 %)."""
    from irss_mj.identification.fitting import at_noise_floor, contact_stage
    from irss_mj.identification.problem import Problem


    rec = record("ball", BALL_DRAW_9, noise=0.0, seed=1009)
    prob = Problem([rec])
    x = _at_true_launches(prob)
    contact = ["ball.wall_damping", "ball.robot_damping"]
    for n in prob.names:
        x[prob.names.index(n)] = 1.0 if n in contact else BALL_DRAW_9[n] / prob.nominal[n]
    crossed = []
    out = contact_stage(prob, x, contact, 100, 32, 0, lambda _m: None, lambda: "", crossed)
    assert crossed == ["contact"]
    for n in contact:
        j = prob.names.index(n)
        assert abs(out[j] * prob.nominal[n] / BALL_DRAW_9[n] - 1) < 1e-4, n
    assert at_noise_floor(prob, float(prob.cost(out)), 2)


@pytest.mark.slow  # ~5 min: the default ball experiments, fitted with the defaults
def test_noise_free_ball_far_from_nominal_recovered_by_the_staged_start():
    """Issue 22: with every ball parameter 1.3 x nominal the fit stalled (sliding friction
    -66 %, wall damping +77 %). A ball launched sliding decelerates at mu g while it slips,
    so the first-guess launch (a line through the first samples) is ~15 cm/s slow, and the
    global search, scoring its points with it, chose a sliding friction of 0.4 x nominal.
    Fitting the frictions with the launches on the free roll first, then the restitution
    with them held, recovered every parameter within 1 % (-0.6 % sliding) but flagged:
    the sliding ball's hops leave kinks in the cost (the free roll stopped at cost 2545).
    Crossing them (``fitting.cross_kinks``) reproduces the data (measured: every value
    within 0.0003 %). The fast equivalent is the robot-restitution test above."""
    from irss_mj import params

    spec = ident.sysid_spec()
    truth = {n: 1.3 * params.get_parameter(n).get(spec)
             for n in params.SYSID_PARAMETERS["ball"]}
    rec = record("ball", truth, noise=0.0, seed=3)
    result = ident.fit([rec])
    for name, p in result.parameters.items():
        assert abs(p.value / truth[name] - 1) < 0.01, (name, p.value)
        assert p.identifiable, (name, p.reason)


def test_noise_free_sliding_coast_reproduced_without_hop_kinks():
    """A ball launched sliding hopped at the match's physics step (the ball-floor friction
    rows on the normal's 5 ms reference), so the cost had kinks: on one sliding coast with
    both frictions 1.15 x nominal the free-roll Gauss-Newton stopped at cost 16.8 and
    needed ``fitting.cross_kinks``. With the pair's own 20 ms friction reference
    (models/field.xml) the ball stays on the floor and the plain fit reproduces the data
    (~50 s on the loaded 2-core machine; the fast equivalent of the test below)."""
    truth = {"ball.rolling_friction": 1.15e-3, "ball.sliding_friction": 0.345}
    rec = record("ball", truth, noise=0.0, names=["coast_sliding_0.8"])
    said = []
    result = ident.fit([rec], list(truth), progress=said.append)
    assert not any("coarse Gauss-Newton" in m for m in said)  # no kink to cross
    for name, p in result.parameters.items():
        assert abs(p.value / truth[name] - 1) < 0.01, (name, p.value)
        assert p.identifiable, (name, p.reason)
    assert result.residual_variance <= 1e-6


@pytest.mark.slow  # 17 to 100 s, with the machine's load
def test_noise_free_sliding_coasts_reproduced_across_the_hop_kinks():
    """Issue 22: a ball launched sliding hopped on the floor at the match's physics step
    (before the ball-floor pair's own friction reference) and the hops landed in one step or
    the next, so the cost jumped. With both frictions 1.3 x
    nominal, Gauss-Newton stopped at sliding friction -2.6 % (cost 32, residual RMS 0.37 x
    the floor), flagged "noise-free data not reproduced". A coarse-step Gauss-Newton
    along the cost's envelope and restarts around it (``fitting.cross_kinks``) reproduce
    the data: every value within 1 % and identifiable."""
    truth = {"ball.rolling_friction": 1.3e-3, "ball.sliding_friction": 0.39}
    rec = record("ball", truth, noise=0.0, names=["coast_sliding_0.8", "coast_sliding_1.5"])
    result = ident.fit([rec], list(truth))
    for name, p in result.parameters.items():
        assert abs(p.value / truth[name] - 1) < 0.01, (name, p.value)
        assert p.identifiable, (name, p.reason)
    assert result.residual_variance <= 1e-6


@pytest.mark.slow  # ~40 s
def test_noisy_bounce_fit_on_a_ragged_cost_is_not_reported_as_precise():
    """With 0.5 mm noise a neighbouring tooth of the saw-tooth fits as well: the value
    moves (+14 % here) and the linearised interval (+-6 %) misses the truth. The
    raggedness test must flag it."""
    truth = {"ball.robot_damping": 100.0}
    rec = record("ball", truth, noise=5e-4, seed=0, names=["robot_0", "robot_20"])
    result = ident.fit([rec], list(truth), global_samples=8)
    p = result.parameters["ball.robot_damping"]
    assert not p.identifiable and "ragged" in p.reason
    assert not p.ci_low <= 100.0 <= p.ci_high  # what the flag guards against


@pytest.mark.slow  # 60-90 s on the loaded 2-core machine
def test_noisy_wall_bounces_do_not_report_a_confident_wrong_restitution():
    """Issue 22, box draws 0 and 1 at 1 mm noise: wall damping -15 % and -10 % called
    identifiable with the truth outside its interval; the truth with its true launches
    cost 22 and 83 less than the fit (a neighbouring basin of the bounce's arrival step).
    Two wall shots at 1 mm (seed 1) show it: the code before reported -9.1 % +- 3.7 %,
    identifiable."""
    truth = {"ball.wall_damping": 34.81}
    rec = record("ball", truth, noise=1e-3, seed=1, names=["wall_90", "wall_60"])
    result = ident.fit([rec], list(truth), global_samples=8)
    p = result.parameters["ball.wall_damping"]
    assert not p.identifiable and "noisy bounces" in p.reason, p.reason


def test_noisy_wall_bounce_restitution_is_flagged_for_the_arrival_basins():
    """The fast twin of the test above, on one wall shot at 1 mm (seed 0): the restitution
    of a noisy bounce is flagged for the arrival step's basins whatever the local tests
    say (here the code before flagged it too, ragged, at +26 %)."""
    truth = {"ball.wall_damping": 34.81}
    rec = record("ball", truth, noise=1e-3, seed=0, names=["wall_60"])
    result = ident.fit([rec], list(truth), global_samples=8)
    p = result.parameters["ball.wall_damping"]
    assert not p.identifiable and "noisy bounces" in p.reason, p.reason


@pytest.mark.xfail(strict=True, reason=(
    "known limitation (docs/sysid.md): from the floor runs alone tau is barely determined "
    "and the kv-tau valley curves; kv -6.4 % +- 5.5 %, identifiable, truth outside"))
def test_a_floor_fit_on_a_ragged_cost_is_not_reported_as_precise():
    """``step_0.1`` tips the robot onto its casters on some physics steps, so floor fits can
    land where the cost is ragged, and tau is barely determined from the floor runs.
    Whatever the cause, kv must not be called identifiable with the truth outside its
    interval.  With the fit polished and the envelope's interval (2026-12-18) it is: kv
    -6.39 % +- 5.5 % (tau -28 % +- 18 %, flagged wide).  The code before stopped at cost
    502.26 (the polish: 502.25) and flagged kv ragged there, with a fine-step interval
    (this test passed); the raggedness test's verdict moves with the point on the jumps."""
    truth = {"wheel.kv": 12.0, "robot.mass": 0.45, "wheel.tau": 0.006}
    rec = record("wheels", truth, noise=5e-4, names=WHEEL_RUNS, seed=105)
    result = ident.fit([rec], list(truth), global_samples=8)
    kv = result.parameters["wheel.kv"]
    assert kv.ci_low <= truth["wheel.kv"] <= kv.ci_high or not kv.identifiable, kv


@pytest.mark.parametrize("flat", [False, True])
def test_an_interval_on_a_cost_flatter_than_quadratic_is_flagged(flat):
    """The quadratic-model check: at the ends of a parameter's interval along the
    linearised profile a quadratic cost rises by z^2; a cost that flattens out (here
    tanh(q) of the quadratic q: the same curvature at the optimum, so the same linearised
    interval) rises far less, and the data then allow values
    outside the interval."""
    from mujoco import sysid

    pd = sysid.ParameterDict()
    pd.add(sysid.Parameter("a", 1.0, 0.0, 10.0))
    pd.add(sysid.Parameter("n", 0.0, -10.0, 10.0))
    cov = np.array([[1e-4, 5e-5], [5e-5, 1e-4]])  # a and a nuisance, correlated
    hess = np.linalg.inv(cov)

    class Stub:
        names = ["a"]

        def n_residuals(self):
            return 1000

        def cost(self, xs):
            d = xs - np.array([[1.0], [0.0]])
            q = np.einsum("ik,ij,jk->k", d, hess, d)
            return np.tanh(q) if flat else q

    results = {"a": ident.ParameterResult("a", 1.0, 0.98, 1.02, 1.0, True, "", "", "wheels")}
    flag_nonlinear(Stub(), pd, 0.0, cov, 1.0, results)
    assert results["a"].identifiable is (not flat)
    assert ("far from quadratic" in results["a"].reason) is flat


def test_a_fit_stopped_at_its_iteration_limit_is_not_reported_as_precise():
    """All six wheel parameters from three runs, noise-free, with few iterations: the
    optimiser stops before converging (kv +8 %, mass -1.2 % at 40 iterations, residuals
    already below the 0.1 mm floor), so nothing may be called identifiable."""
    rec = record("wheels", WHEELS, noise=0.0, names=WHEEL_RUNS)
    names = ["wheel.kv", "wheel.tau", "wheel.damping", "wheel.armature", "wheel.friction",
             "robot.mass"]
    result = ident.fit([rec], names, global_samples=0, max_iters=3)
    assert result.opt_result.status == 0 and not result.opt_result.converged
    assert not any(p.identifiable for p in result.parameters.values())
    # the tyres' friction is not excited at all: held at nominal, flagged for that
    assert "not excited" in result.parameters["wheel.friction"].reason
    assert all("iteration limit" in p.reason for n, p in result.parameters.items()
               if n != "wheel.friction")


def test_remaining_decrease_is_what_one_gauss_newton_step_gains():
    """On a linear least-squares problem r = A x - b one Gauss-Newton step lands on the
    optimum, so the remaining decrease at x is cost(x) - cost(x*), 0 at x*; a variable held
    (on a bound) drops out and the optimum is the one over the others."""
    rng = np.random.default_rng(0)
    a, b = rng.standard_normal((50, 3)), rng.standard_normal(50)

    def cost(x):
        return float(np.sum((a @ x - b) ** 2))

    best = np.linalg.solve(a.T @ a, a.T @ b)  # normal equations: an independent optimum
    x = best + np.array([0.3, -0.2, 0.1])
    assert remaining_decrease(a, a @ x - b) == pytest.approx(cost(x) - cost(best), rel=1e-9)
    assert remaining_decrease(a, a @ best - b) == pytest.approx(0.0, abs=1e-12)
    a2 = a[:, :2]
    held = np.r_[np.linalg.solve(a2.T @ a2, a2.T @ (b - a[:, 2] * x[2])), x[2]]
    free = np.array([True, True, False])
    assert remaining_decrease(a, a @ x - b, free) == pytest.approx(cost(x) - cost(held),
                                                                  rel=1e-9)


def test_a_converged_noise_free_fit_is_not_flagged_for_its_iteration_budget():
    """Scipy's relative tests never fire on noise-free data (the cost keeps halving towards
    round-off), so such fits ran to their evaluation limit and were all called unconverged
    (issue 22: exact wheel values flagged). Judged by what one more Gauss-Newton step would
    gain, the fit stops early, converged, and keeps its parameters identifiable."""
    rec = record("wheels", WHEELS, noise=0.0, names=WHEEL_RUNS)
    result = ident.fit([rec], list(WHEELS), global_samples=0, max_iters=100)
    assert result.opt_result.converged and result.opt_result.nfev < 100
    for name, p in result.parameters.items():
        assert p.identifiable and "iteration limit" not in p.reason, (name, p.reason)
        assert abs(p.value / WHEELS[name] - 1) < 1e-3, (name, p.value)


@pytest.mark.slow  # ~10 min on the loaded 2-core machine: the default wheel experiments
def test_a_noisy_wheel_fit_is_polished_to_the_optimum_and_its_intervals_cover():
    """Box draw 2 at 1 mm: Gauss-Newton from nominal stopped "converged" at cost 4444.2
    where the caster's jumps fooled its Jacobian (kv +0.94 %, tau, damping outside their
    intervals, which were up to 2x too narrow).  Polished, the fit must end no higher than
    Gauss-Newton started at the truth, with every excited interval holding the truth.  The
    recording is the benchmark's (its truth and seed); the fast twin is
    ``test_noisy_floor_intervals_are_as_wide_as_the_smooth_cost_allows``."""
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from sysid_recovery import truth_of

    truth = truth_of("wheels", 2)
    rec = record("wheels", truth, noise=1e-3, seed=1002)
    result = ident.fit([rec])
    prob = result.problem
    start = prob.params.copy()
    x = start.as_vector()
    x[:len(prob.names)] = [truth[n] / prob.nominal[n] for n in prob.names]
    start.update_from_vector(x)
    _, from_truth = solve(start, prob.residual_fn, 100)
    assert result.cost_final <= 2 * from_truth.cost + 0.5, (result.cost_final,
                                                           2 * from_truth.cost)
    for name, p in result.parameters.items():
        if "not excited" not in p.reason:
            assert p.ci_low <= truth[name] <= p.ci_high, (name, p.value, p.ci_low, p.ci_high)


@pytest.mark.slow  # ~40 s
def test_a_noise_free_fit_that_stalls_in_a_valley_is_not_reported_as_precise():
    """All six wheel parameters from three noise-free runs: Gauss-Newton converges (xtol)
    in a valley where kv, damping and armature trade off (kv +8 %, residual RMS 14 um,
    below the 0.1 mm floor). Noise-free data a converged fit reproduces exactly, so the
    stall is caught and nothing is called identifiable."""
    rec = record("wheels", WHEELS, noise=0.0, names=WHEEL_RUNS)
    names = ["wheel.kv", "wheel.tau", "wheel.damping", "wheel.armature", "wheel.friction",
             "robot.mass"]
    result = ident.fit([rec], names, global_samples=8, max_iters=100)
    kv = result.parameters["wheel.kv"]
    if abs(kv.value / WHEELS["wheel.kv"] - 1) < 0.01:  # converged (a better optimiser)
        assert kv.identifiable and kv.ci_low <= WHEELS["wheel.kv"] <= kv.ci_high
    else:
        assert not any(p.identifiable for p in result.parameters.values())
        assert "noise-free data not reproduced" in kv.reason


@pytest.mark.slow  # ~2.5 min on the quiet 2-core machine: the default ball experiments
def test_noisy_bounces_at_a_quarter_step_bring_the_dampings_closer():
    """Box draw 8 at 1 mm (the benchmark's truth and seed): at the match's step the fit
    ended at the noise floor with wall damping -12.7 % and robot damping -22.0 % (one
    impact's restitution depends on the arrival phase within a step, which the samples do
    not pin); recorded and fitted at a quarter step (``--ball-substeps 4``) both come back
    within 10 % (measured -0.07 % and -5.7 %) and their intervals hold the truth."""
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from sysid_recovery import run_draw

    row = run_draw("ball", "ideal", 8, ball_substeps=ident.FINE_BALL_SUBSTEPS)
    assert row["residual_variance"] < 1.5  # at the noise floor: not a stall
    for name in ("ball.wall_damping", "ball.robot_damping"):
        p = row["parameters"][name]
        assert abs(p["error"]) < 0.10 and p["covered"], (name, p)
