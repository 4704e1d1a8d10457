"""The sysid recording format: what a robot (simulated or real) measured during experiments.

A recording is one ``.npz`` file holding a flat table (one row per measurement sample) and
a JSON metadata string.  Any logger can write it; :func:`save` and :func:`load` are the
reference implementation, and :func:`load` validates everything it reads.

Schema, ``FORMAT = "irss-mj-sysid-recording"``, ``VERSION = 2`` (version 1 files, which
have no ``wheel_angle`` and no ``mount``, still load):

=================  ==========  ===========================================================
key                shape       meaning
=================  ==========  ===========================================================
``metadata``       ()          JSON string, see below
``time``           (N,)        seconds since the start of the row's sequence (first row 0,
                               strictly increasing inside a sequence)
``sequence``       (N,)        integer index of the experiment the row belongs to, 0..S-1,
                               in contiguous blocks
``control``        (N, 2)      wheel rim-speed commands (m/s, left then right) of the
                               measured robot, held from this row's time to the next's
``robot_pose``     (N, 3)      measured x, y (m) and heading (rad) of the measured robot,
                               field frame; NaN where not measured (``ball`` recordings)
``ball_xy``        (N, 2)      measured ball centre x, y (m); NaN where not measured
                               (``wheels`` recordings)
``wheel_angle``    (N, 2)      wheel encoder angles (rad, left then right, positive when
                               the rim moves forward) of the measured robot; NaN where
                               not measured (optional in version 2; absent in version 1)
=================  ==========  ===========================================================

Metadata keys: ``format``, ``version``, ``kind`` (``"wheels"`` or ``"ball"``),
``sample_rate_hz``, ``sensing`` (``"ideal"``, ``"physical"`` or a free description for real
logs), ``noise_m`` (position noise sigma the recorder added, 0 for none, null if unknown),
``params`` (parameter overrides of the simulated truth; ``{}`` for a real robot), ``seed``,
``source`` (``"simulation"`` or ``"robot"``) and ``sequences``: one object per sequence with
``name``, ``experiment`` (free text: ``"step"``, ``"chirp"``, ``"coast"``, ``"wall"``,
``"robot_shot"`` ...), ``robots`` (``{"ally0": [x, y, heading], "opponent0": [...]}``: where
every robot stands at the start; the measured robot is ``ally0``), ``ball`` ([x, y], start of
the ball for ``wheels`` sequences, where it rests), optionally ``sample_rate_hz`` (when
the sequence was sampled at another rate than the recording's) and for ``ball`` sequences
``ball_spin``
(``"rolling"``: launched rolling, e.g. off a ramp; ``"sliding"``: launched without spin,
e.g. kicked).  ``wheels`` sequences must start with the robot at rest and the commands at
zero for at least one sample.

Version 2 adds wheel encoders and the *stand*.  A ``wheels`` sequence's metadata may give
``mount``: ``"floor"`` (default: the robot drives on the field and ``robot_pose`` is
measured) or ``"stand"`` (the robot is clamped above the floor with its wheels spinning
free, as on a test stand: ``robot_pose`` is NaN and ``wheel_angle`` is measured).  A
sequence's ``wheel_angle`` is either measured on every sample or on none.  Top-level
``encoder_noise_rad`` is the encoders' angle noise sigma (0 for none, null or absent if
unknown).  Encoder angles need only be consistent within a sequence: their zero is fitted.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from irss_mj.io import write_atomic

FORMAT = "irss-mj-sysid-recording"
VERSION = 2
READABLE_VERSIONS = (1, 2)
KINDS = ("wheels", "ball")
BALL_SPINS = ("rolling", "sliding")
MOUNTS = ("floor", "stand")
ARRAYS = ("time", "sequence", "control", "robot_pose", "ball_xy", "wheel_angle")
MEASURED_ROBOT = "ally0"


class RecordingError(ValueError):
    """A recording that cannot be used: unreadable, truncated, malformed or a wrong version."""


@dataclasses.dataclass(frozen=True)
class RecordedSequence:
    """One experiment of a recording (rows of one ``sequence`` index)."""

    name: str
    experiment: str
    time: np.ndarray  # (T,)
    control: np.ndarray  # (T, 2)
    robot_pose: np.ndarray  # (T, 3)
    ball_xy: np.ndarray  # (T, 2)
    robots: dict[str, tuple[float, float, float]]
    ball: tuple[float, float]
    ball_spin: str | None
    wheel_angle: np.ndarray | None = None  # (T, 2) encoder angles, None if not measured
    mount: str = "floor"

    @property
    def duration_s(self) -> float:
        return float(self.time[-1])

    @property
    def on_stand(self) -> bool:
        return self.mount == "stand"

    @property
    def has_pose(self) -> bool:
        """Whether the robot's pose is measured (wheels sequences on the floor)."""
        return not self.on_stand

    @property
    def has_encoders(self) -> bool:
        return self.wheel_angle is not None


@dataclasses.dataclass(frozen=True)
class Recording:
    """A loaded, validated recording."""

    kind: str
    metadata: dict[str, Any]
    time: np.ndarray
    sequence: np.ndarray
    control: np.ndarray
    robot_pose: np.ndarray
    ball_xy: np.ndarray
    wheel_angle: np.ndarray

    @property
    def n_sequences(self) -> int:
        return len(self.metadata["sequences"])

    @property
    def params(self) -> dict[str, float]:
        return dict(self.metadata.get("params") or {})

    @property
    def noise_m(self) -> float | None:
        v = self.metadata.get("noise_m")
        return None if v is None else float(v)

    @property
    def encoder_noise_rad(self) -> float | None:
        v = self.metadata.get("encoder_noise_rad")
        return None if v is None else float(v)

    def sequences(self) -> list[RecordedSequence]:
        out = []
        for i, meta in enumerate(self.metadata["sequences"]):
            rows = self.sequence == i
            angles = self.wheel_angle[rows]
            out.append(RecordedSequence(
                name=str(meta.get("name", f"seq{i}")),
                experiment=str(meta.get("experiment", "")),
                time=self.time[rows], control=self.control[rows],
                robot_pose=self.robot_pose[rows], ball_xy=self.ball_xy[rows],
                robots={k: tuple(float(x) for x in v) for k, v in meta["robots"].items()},
                ball=tuple(float(x) for x in meta.get("ball", (0.0, 0.0))),
                ball_spin=meta.get("ball_spin"),
                wheel_angle=angles if np.all(np.isfinite(angles)) else None,
                mount=str(meta.get("mount", "floor"))))
        return out


def build(kind: str, sequences: Sequence[Mapping[str, Any]], *, sample_rate_hz: float,
          sensing: str, noise_m: float | None, params: Mapping[str, float] | None = None,
          seed: int | None = None, source: str = "simulation",
          encoder_noise_rad: float | None = None) -> Recording:
    """Assemble a recording from per-sequence dicts with keys ``time``, ``control``,
    ``robot_pose``, ``ball_xy`` and/or ``wheel_angle`` (arrays) plus the metadata keys
    listed in the module docstring (``name``, ``experiment``, ``robots``, ``ball``,
    ``ball_spin``, ``mount``)."""
    arrays: dict[str, list[np.ndarray]] = {k: [] for k in ARRAYS}
    metas = []
    for i, seq in enumerate(sequences):
        t = np.asarray(seq["time"], float)
        n = len(t)
        arrays["time"].append(t)
        arrays["sequence"].append(np.full(n, i, dtype=np.int64))
        arrays["control"].append(np.asarray(seq.get("control", np.zeros((n, 2))), float))
        arrays["robot_pose"].append(np.asarray(seq.get("robot_pose", np.full((n, 3), np.nan)),
                                               float))
        arrays["ball_xy"].append(np.asarray(seq.get("ball_xy", np.full((n, 2), np.nan)), float))
        arrays["wheel_angle"].append(np.asarray(seq.get("wheel_angle",
                                                        np.full((n, 2), np.nan)), float))
        meta = {k: seq[k] for k in ("name", "experiment", "robots", "ball", "ball_spin",
                                    "mount", "sample_rate_hz") if k in seq}
        meta["robots"] = {k: [float(x) for x in v] for k, v in meta["robots"].items()}
        if "ball" in meta:
            meta["ball"] = [float(x) for x in meta["ball"]]
        metas.append(meta)
    metadata = {"format": FORMAT, "version": VERSION, "kind": kind,
                "sample_rate_hz": float(sample_rate_hz), "sensing": sensing,
                "noise_m": None if noise_m is None else float(noise_m),
                "params": {k: float(v) for k, v in (params or {}).items()},
                "seed": seed, "source": source,
                "encoder_noise_rad": None if encoder_noise_rad is None
                else float(encoder_noise_rad),
                "sequences": metas}
    rec = Recording(kind, metadata, *(np.concatenate(arrays[k]) for k in ARRAYS))
    validate(rec)
    return rec


def save(recording: Recording, path: str | os.PathLike) -> Path:
    """Write ``recording`` to ``path`` (``.npz``) atomically."""
    validate(recording)
    buf = io.BytesIO()
    np.savez_compressed(buf, metadata=np.array(json.dumps(recording.metadata)),
                        time=recording.time, sequence=recording.sequence,
                        control=recording.control, robot_pose=recording.robot_pose,
                        ball_xy=recording.ball_xy, wheel_angle=recording.wheel_angle)
    return write_atomic(path, buf.getvalue())


def load(path: str | os.PathLike) -> Recording:
    """Read and validate a recording; :class:`RecordingError` (one line) if it is unusable."""
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"{path}: no such recording")
    try:
        with np.load(path, allow_pickle=False) as npz:
            keys = set(npz.files)
            if "metadata" not in keys:
                raise RecordingError(f"{path}: not a sysid recording (no 'metadata' entry)")
            metadata = json.loads(str(npz["metadata"]))
            _check_header(metadata, path)
            needed = set(ARRAYS) - {"wheel_angle"}  # optional: no encoders
            missing = needed - keys
            if missing:
                raise RecordingError(f"{path}: missing entries {sorted(missing)}")
            arrays = {k: npz[k] for k in set(ARRAYS) & keys}
    except RecordingError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as e:
        reason = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise RecordingError(f"{path}: unreadable or truncated recording ({reason})") from None
    if "wheel_angle" not in arrays:  # version 1, or no encoders
        arrays["wheel_angle"] = np.full((len(arrays["time"]), 2), np.nan)
    try:
        rec = Recording(metadata["kind"], metadata,
                        *(arrays[k].astype(np.int64 if k == "sequence" else float)
                          for k in ARRAYS))
        validate(rec)
    except RecordingError as e:
        raise RecordingError(f"{path}: {e}") from None
    except (ValueError, TypeError) as e:  # e.g. a table of strings
        raise RecordingError(f"{path}: malformed table ({str(e).splitlines()[0]})") from None
    return rec


def _check_header(metadata: Any, where: Any = "recording") -> None:
    if not isinstance(metadata, dict):
        raise RecordingError(f"{where}: metadata is not a JSON object")
    if metadata.get("format") != FORMAT:
        raise RecordingError(f"{where}: format {metadata.get('format')!r} is not {FORMAT!r}")
    version = metadata.get("version")
    if not (type(version) is int and version in READABLE_VERSIONS):
        raise RecordingError(f"{where}: format version {metadata.get('version')!r} is not "
                             f"supported (this reader reads versions "
                             f"{', '.join(map(str, READABLE_VERSIONS))})")
    if metadata.get("kind") not in KINDS:
        raise RecordingError(f"{where}: kind {metadata.get('kind')!r} is not one of {KINDS}")


def validate(rec: Recording) -> None:
    """Check the schema; raise :class:`RecordingError` with the first problem found."""
    md = rec.metadata
    _check_header(md)
    n = len(rec.time)
    shapes = {"time": (n,), "sequence": (n,), "control": (n, 2), "robot_pose": (n, 3),
              "ball_xy": (n, 2), "wheel_angle": (n, 2)}
    for key, shape in shapes.items():
        if getattr(rec, key).shape != shape:
            raise RecordingError(f"'{key}' has shape {getattr(rec, key).shape}, expected {shape}")
    if n == 0:
        raise RecordingError("the recording has no samples")
    seqs = md.get("sequences")
    if not isinstance(seqs, list) or not seqs:
        raise RecordingError("metadata has no 'sequences' list")
    rate = md.get("sample_rate_hz")
    if not isinstance(rate, int | float) or not rate > 0:
        raise RecordingError(f"sample_rate_hz must be positive, got {rate!r}")
    if not np.all(np.isfinite(rec.time)) or not np.all(np.isfinite(rec.control)):
        raise RecordingError("'time' and 'control' must be finite")
    if np.any(np.diff(rec.sequence) < 0) or rec.sequence[0] != 0 \
            or np.any(np.diff(rec.sequence) > 1):
        raise RecordingError("'sequence' must count 0, 1, ... in contiguous blocks")
    if rec.sequence[-1] != len(seqs) - 1:
        raise RecordingError(f"{rec.sequence[-1] + 1} sequences in the table but "
                             f"{len(seqs)} in the metadata (truncated?)")
    noise = md.get("encoder_noise_rad")
    if noise is not None and not (isinstance(noise, int | float) and noise >= 0):
        raise RecordingError(f"encoder_noise_rad must be >= 0 or null, got {noise!r}")
    for i, meta in enumerate(seqs):
        rows = rec.sequence == i
        t = rec.time[rows]
        if len(t) < 3:
            raise RecordingError(f"sequence {i} has {len(t)} samples (at least 3 needed)")
        if t[0] != 0.0 or np.any(np.diff(t) <= 0):
            raise RecordingError(f"sequence {i}: time must start at 0 and strictly increase")
        if not isinstance(meta, dict) or not isinstance(meta.get("robots"), dict) \
                or MEASURED_ROBOT not in meta["robots"]:
            raise RecordingError(f"sequence {i}: metadata needs 'robots' with {MEASURED_ROBOT!r}")
        ball = meta.get("ball", (0.0, 0.0))
        if not (isinstance(ball, list | tuple) and len(ball) == 2
                and all(isinstance(v, int | float) and not isinstance(v, bool) for v in ball)):
            raise RecordingError(f"sequence {i}: 'ball' must be [x, y], got {ball!r}")
        rate = meta.get("sample_rate_hz", md["sample_rate_hz"])
        if not (isinstance(rate, int | float) and rate > 0):
            raise RecordingError(f"sequence {i}: sample_rate_hz must be positive, got {rate!r}")
        mount = meta.get("mount", "floor")
        if mount not in MOUNTS or (mount == "stand" and rec.kind != "wheels"):
            raise RecordingError(f"sequence {i}: mount must be one of {MOUNTS} "
                                 "('stand' only for wheels recordings)")
        angles = np.isfinite(rec.wheel_angle[rows])
        if angles.any() and not angles.all():
            raise RecordingError(f"sequence {i}: 'wheel_angle' must be measured on every "
                                 "sample of a sequence or on none")
        if rec.kind == "ball":
            what, measured = "ball_xy", rec.ball_xy
        elif mount == "floor":
            what, measured = "robot_pose", rec.robot_pose
        else:
            what, measured = "wheel_angle", rec.wheel_angle
        if not np.all(np.isfinite(measured[rows])):
            raise RecordingError(f"sequence {i}: '{what}' has non-finite values"
                                 + (" (a stand sequence measures the wheel encoders)"
                                    if what == "wheel_angle" else ""))
        for name, pose in meta["robots"].items():
            if not (isinstance(pose, list) and len(pose) == 3):
                raise RecordingError(f"sequence {i}: robot {name!r} pose must be [x, y, heading]")
        if rec.kind == "ball" and meta.get("ball_spin") not in BALL_SPINS:
            raise RecordingError(f"sequence {i}: ball_spin must be one of {BALL_SPINS}")
        if rec.kind == "wheels" and np.any(rec.control[rows][0] != 0.0):
            raise RecordingError(f"sequence {i}: a wheels sequence must start at rest "
                                 "(zero command on its first sample)")
