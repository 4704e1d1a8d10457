"""Magnetic pose sensing: MFG coils, buried wire loops, front end, fixes and tracking.

numpy, scipy and compiled kernels (no MuJoCo): the tasks feed it true coil positions at each
slot's time and read back estimated robot poses.  See docs/sensing.md.
"""

from .frontend import Calibration, FrontEnd, wire_signals
from .reconstruct import LocateResult, crlb, locate, locate_batch, pose_from_coils
from .sensor import MagneticPoseSensor
from .tracking import BatchTracker, TrackerConfig, nees
from .wires import MU0, WireGrid, wire_flux

__all__ = [
    "MU0",
    "BatchTracker",
    "MagneticPoseSensor",
    "TrackerConfig",
    "nees",
    "Calibration",
    "FrontEnd",
    "LocateResult",
    "WireGrid",
    "crlb",
    "locate",
    "locate_batch",
    "pose_from_coils",
    "wire_flux",
    "wire_signals",
]
