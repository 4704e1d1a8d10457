"""System identification of wheel and ball parameters, built on ``mujoco.sysid``.

One module per concept:

- :mod:`~irss_mj.identification.recording`: the recording format (what a robot measured);
- :mod:`~irss_mj.identification.scenes`: the sysid scene (one robot per team, the ball;
  optionally the measured robot on a stand) and edits of its physics state;
- :mod:`~irss_mj.identification.forward`: the forward model of one sequence (start,
  commands, measured quantities and their residual scale);
- :mod:`~irss_mj.identification.problem`: the ``mujoco.sysid`` problem over recordings;
- :mod:`~irss_mj.identification.fitting`: global search, Gauss-Newton and the result;
- :mod:`~irss_mj.identification.diagnostics`: intervals and identifiability flags;
- :mod:`~irss_mj.identification.validation`: predictions and RMSE on held-out data.

The command line is the top-level ``sysid`` package (``python -m sysid``); docs/sysid.md
describes both.
"""

#: Public name -> the module that defines it; imported on first use (PEP 562), so that
#: ``python -m sysid params`` does not pay for mujoco.sysid and scipy.
_WHERE = {
    "CHANNEL_WIDTH": "forward",
    "FINE_BALL_SUBSTEPS": "scenes",
    "FitResult": "fitting",
    "MEASURED_ROBOT": "recording",
    "ParameterResult": "diagnostics",
    "Problem": "problem",
    "RecordedSequence": "recording",
    "Recording": "recording",
    "RecordingError": "recording",
    "SceneIndex": "scenes",
    "channels": "forward",
    "checked_substeps": "scenes",
    "fit": "fitting",
    "fit_nuisance": "validation",
    "gentle": "fitting",
    "initial_state": "forward",
    "measured_of": "forward",
    "predicted_of": "forward",
    "predictions": "validation",
    "quiet": "problem",
    "rmse": "validation",
    "settled_state": "scenes",
    "sigmas": "forward",
    "simulate": "forward",
    "sysid_spec": "scenes",
    "with_ball": "scenes",
    "wrap": "scenes",
    "yaw": "scenes",
}
_MODULES = ("recording", "scenes", "forward", "problem", "fitting", "diagnostics",
            "validation")


def __getattr__(name: str):
    import importlib

    if name in _MODULES:
        return importlib.import_module(f"irss_mj.identification.{name}")
    if name in _WHERE:
        value = getattr(importlib.import_module(f"irss_mj.identification.{_WHERE[name]}"),
                        name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'irss_mj.identification' has no attribute {name!r}")


__all__ = [
    "CHANNEL_WIDTH", "FINE_BALL_SUBSTEPS", "MEASURED_ROBOT", "FitResult", "ParameterResult",
    "Problem", "RecordedSequence", "Recording", "RecordingError", "SceneIndex", "channels",
    "checked_substeps", "fit", "fit_nuisance", "gentle", "initial_state", "measured_of",
    "predicted_of", "predictions", "quiet", "recording", "rmse", "settled_state", "sigmas",
    "simulate", "sysid_spec", "with_ball", "wrap", "yaw",
]
