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

from irss_mj.identification import recording
from irss_mj.identification.diagnostics import ParameterResult
from irss_mj.identification.fitting import FitResult, fit, gentle
from irss_mj.identification.forward import (
    CHANNEL_WIDTH,
    channels,
    initial_state,
    measured_of,
    predicted_of,
    sigmas,
    simulate,
)
from irss_mj.identification.problem import Problem, quiet
from irss_mj.identification.recording import (
    MEASURED_ROBOT,
    RecordedSequence,
    Recording,
    RecordingError,
)
from irss_mj.identification.scenes import (
    SceneIndex,
    settled_state,
    sysid_spec,
    with_ball,
    wrap,
    yaw,
)
from irss_mj.identification.validation import fit_nuisance, predictions, rmse

__all__ = [
    "CHANNEL_WIDTH", "MEASURED_ROBOT", "FitResult", "ParameterResult", "Problem",
    "RecordedSequence", "Recording", "RecordingError", "SceneIndex", "channels", "fit",
    "fit_nuisance", "gentle", "initial_state", "measured_of", "predicted_of", "predictions",
    "quiet", "recording", "rmse", "settled_state", "sigmas", "simulate", "sysid_spec",
    "with_ball", "wrap", "yaw",
]
