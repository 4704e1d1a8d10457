"""Coil drive, wire pre-amplifiers, lock-in demodulation and the ADC, in one place.

The host switches on exactly one MFG coil at a time over the radio (time-division
multiplexing); every wire loop feeds a pre-amplifier and a lock-in
demodulator whose output is sampled once per slot: ``V_i = G_i omega Lambda_i + o_i + n``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .wires import MU0, WireGrid, _as_points, wire_flux

__all__ = ["FrontEnd", "Calibration", "wire_signals"]


@dataclass(frozen=True)
class FrontEnd:
    """Hardware defaults of the magnetic pose system; every number has its reason.

    Signal level: peak EMF of a vertical coil is ``omega mu0 m / (4 pi h)`` = 2.09 mV for
    m = 0.005 A m^2, f = 20 kHz, h = 30 mm; x 500 gain = 1.05 V at the ADC, 2.4x below its
    +-2.5 V rail.  With 20 mV noise the peak SNR is about 52 and the CRLB of one coil fix at
    the field centre is about 0.26 mm, the regime of a 0.243 mm probe bound and of real
    coil-array trackers (sub-mm).
    """

    grid: WireGrid = field(default_factory=WireGrid.default)
    # Coil: 100 turns x 0.16 A x 3.1 cm^2 (20 mm dia.) = 0.005 A m^2; fits in the 75 mm cube,
    # and the robots have a continuous power supply (paper section 2).
    coil_moment_Am2: float = 0.005
    # 20 kHz: well above motor PWM harmonics that matter after lock-in, 20 periods per 1 ms slot
    # so the lock-in settles inside a slot; low enough that the wire loops are purely inductive.
    frequency_hz: float = 20e3
    # Coil centres 20 mm above the surface (inside the 75 mm cube, below the chassis plate);
    # with 10 mm wire depth the coil-wire height is h = 30 mm.
    coil_height_m: float = 0.020
    # Left and right coil 6.5 cm apart on the body y axis.
    coil_spacing_m: float = 0.065
    # Vertical coil axis: odd profile with a sharp zero crossing under the coil.
    coil_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    # Pre-amp + lock-in voltage gain (54 dB): maps the 2.09 mV peak to ~1.05 V.
    gain_V_per_V: float = 500.0
    # Per-channel gain tolerance (1 % resistors, 2 stages, coil/loop tolerances): 3 % rms.
    gain_error_rms: float = 0.03
    # Per-channel demodulator offset after the lock-in: 10 mV rms.
    offset_rms_V: float = 0.010
    # White noise per demodulated sample in the 1 kHz lock-in bandwidth: 40 uV input-referred
    # (1.3 uV/sqrt(Hz)), i.e. interference-dominated (motor PWM, drive electronics of the other
    # robots, mains) rather than preamp-thermal -> 20 mV at the ADC.  An assumption; it sets
    # every accuracy bound (peak SNR ~52).
    noise_sigma_V: float = 0.020
    # 12-bit ADC over +-2.5 V: LSB 1.22 mV, quantisation 0.35 mV rms << noise.
    adc_bits: int = 12
    adc_range_V: float = 2.5
    # One coil per 1 ms slot: 12 coils in 3 vs 3 -> 12 ms cycle -> 83.3 Hz per coil, a fix of
    # every robot every 6 ms (166.7 fixes/s, 83.3 full poses/s per robot).
    slot_s: float = 1e-3
    n_robots: int = 6
    # Faults (all off by default): probability that a slot's radio command is lost (the coil
    # stays off), channels that read no signal (open wire) and channels stuck at the rail.
    drop_prob: float = 0.0
    dead_channels: tuple[int, ...] = ()
    saturated_channels: tuple[int, ...] = ()
    # A stuck coil: (robot, coil) pairs (coil 0 left, 1 right) whose MFG never switches on
    # (a failed driver or relay); every slot of such a coil yields no fix.
    stuck_coils: tuple[tuple[int, int], ...] = ()
    # Seed of the per-channel gain and offset errors (one physical board).
    seed: int = 0

    def __post_init__(self) -> None:
        positive = (
            "coil_moment_Am2", "frequency_hz", "coil_spacing_m", "gain_V_per_V",
            "noise_sigma_V", "adc_range_V", "slot_s",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not self.coil_height_m > 0:
            raise ValueError(f"coil_height_m must be > 0 (above the surface), got "
                             f"{self.coil_height_m}")
        if self.gain_error_rms < 0 or self.offset_rms_V < 0:
            raise ValueError("gain_error_rms and offset_rms_V must be >= 0")
        if not (1 <= self.adc_bits <= 32):
            raise ValueError(f"adc_bits must be in 1..32, got {self.adc_bits}")
        if not (0.0 <= self.drop_prob < 1.0):
            raise ValueError(f"drop_prob must be in [0, 1), got {self.drop_prob}")
        if self.n_robots < 1:
            raise ValueError(f"n_robots must be >= 1, got {self.n_robots}")
        for r, c in self.stuck_coils:
            if not (0 <= r < self.n_robots and c in (0, 1)):
                raise ValueError(f"stuck coil {(r, c)} outside robots 0..{self.n_robots - 1}, "
                                 "coils 0 (left) or 1 (right)")
        for ch in self.dead_channels + self.saturated_channels:
            if not 0 <= ch < self.grid.n_channels:
                raise ValueError(f"channel {ch} outside 0..{self.grid.n_channels - 1}")
        if np.linalg.norm(self.coil_axis) == 0:
            raise ValueError("coil_axis must be non-zero")

    # ---- derived constants -------------------------------------------------------------
    @property
    def omega(self) -> float:
        """Angular drive frequency (rad/s)."""
        return 2.0 * np.pi * self.frequency_hz

    @property
    def moment_vector(self) -> np.ndarray:
        """Coil moment m n (A m^2) for the configured axis."""
        n = np.asarray(self.coil_axis, float)
        return self.coil_moment_Am2 * n / np.linalg.norm(n)

    @property
    def lsb_V(self) -> float:
        return 2.0 * self.adc_range_V / 2**self.adc_bits

    @property
    def sigma_V(self) -> float:
        """Effective noise per sample: Gaussian noise and quantisation (LSB^2/12)."""
        return float(np.hypot(self.noise_sigma_V, self.lsb_V / np.sqrt(12.0)))

    @property
    def coil_wire_height_m(self) -> float:
        return self.coil_height_m + self.grid.depth_m

    @property
    def peak_V(self) -> float:
        """Nominal extreme of a vertical coil's profile: G omega mu0 m / (4 pi h)."""
        return self.gain_V_per_V * self.omega * MU0 * self.coil_moment_Am2 / (
            4 * np.pi * self.coil_wire_height_m
        )

    @property
    def coil_offsets(self) -> np.ndarray:
        """Body-frame coil centres (2, 3): row 0 ``coil_left`` (+y), row 1 ``coil_right``."""
        b = 0.5 * self.coil_spacing_m
        return np.array([[0.0, b, self.coil_height_m], [0.0, -b, self.coil_height_m]])

    @property
    def n_coils(self) -> int:
        return 2 * self.n_robots

    @property
    def cycle_s(self) -> float:
        """Time for every coil to be on once."""
        return self.n_coils * self.slot_s

    @property
    def fix_rate_hz(self) -> float:
        """Coil fixes per second per robot (two coils per cycle)."""
        return 2.0 / self.cycle_s

    def channel_gains(self) -> np.ndarray:
        """True (unknown to the host) gain factor of each channel, x-wires then y-wires."""
        return self._channel_errors[0].copy()

    def channel_offsets(self) -> np.ndarray:
        """True offset (V) of each channel."""
        return self._channel_errors[1].copy()

    @cached_property
    def _channel_errors(self) -> tuple[np.ndarray, np.ndarray]:
        n = self.grid.n_channels
        gains = 1.0 + self.gain_error_rms * np.random.default_rng([self.seed, 1]).standard_normal(n)
        offsets = self.offset_rms_V * np.random.default_rng([self.seed, 2]).standard_normal(n)
        return gains, offsets

    # ---- time division ----------------------------------------------------------------
    def slot_schedule(self, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Slots whose centre time lies in [t0, t1): ``(times, robot_index, coil_index)``.

        Slot k covers [k slot_s, (k+1) slot_s) and is measured at its centre (the lock-in
        averages over the slot).  Order in a cycle: left coils of robots 0..n-1, then their
        right coils, so each robot gets a fix every half cycle (6 ms in 3 vs 3).
        """
        k0 = int(np.ceil(t0 / self.slot_s - 0.5 - 1e-9))
        k1 = int(np.ceil(t1 / self.slot_s - 0.5 - 1e-9))
        k = np.arange(max(k0, 0), max(k1, 0))
        j = k % self.n_coils
        return (k + 0.5) * self.slot_s, j % self.n_robots, j // self.n_robots

    # ---- measurement --------------------------------------------------------------------
    def ideal(self, coil_pos: np.ndarray, coil_axis=None) -> tuple[np.ndarray, np.ndarray]:
        """Noise-free demodulated volts of an ideal front end (no gain error or offset)."""
        axis = self.coil_axis if coil_axis is None else coil_axis
        return wire_signals(
            coil_pos, axis, self.grid, moment=self.coil_moment_Am2, omega=self.omega,
            gain=self.gain_V_per_V,
        )

    def measure(
        self,
        coil_pos: np.ndarray,
        rng: np.random.Generator,
        coil_axis=None,
        dropped: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Raw ADC readings (V) of every channel for the active coil at ``coil_pos``.

        Applies, in order: per-channel gain and offset, Gaussian noise, faults (a dropped
        slot has the coil off; dead channels carry no signal; saturated channels sit at the
        rail), then clipping to the ADC range and quantisation.  ``coil_pos`` (3,) or (N, 3);
        ``dropped`` optionally forces which slots are lost (else drawn with ``drop_prob``).
        """
        p = _as_points(coil_pos)
        single = p.ndim == 1
        p = np.atleast_2d(p)
        sx, sy = self.ideal(p, coil_axis)
        v = np.concatenate([sx, sy], axis=1)
        n = len(p)
        if dropped is None:
            dropped = rng.random(n) < self.drop_prob if self.drop_prob > 0 else np.zeros(n, bool)
        v = np.where(np.asarray(dropped, bool)[:, None], 0.0, v)
        if self.dead_channels:
            v[:, list(self.dead_channels)] = 0.0
        gains, offsets = self._channel_errors
        v = v * gains + offsets
        v = v + self.noise_sigma_V * rng.standard_normal(v.shape)
        if self.saturated_channels:
            v[:, list(self.saturated_channels)] = self.adc_range_V
        v = self.quantise(v)
        nx = self.grid.nx
        if single:
            return v[0, :nx], v[0, nx:]
        return v[:, :nx], v[:, nx:]

    def quantise(self, v: np.ndarray) -> np.ndarray:
        """Mid-tread ADC: round to the LSB, clip to [-range, range - LSB]."""
        lsb = self.lsb_V
        half = 2 ** (self.adc_bits - 1)
        codes = np.clip(np.round(v / lsb), -half, half - 1)
        return codes * lsb

    # ---- calibration --------------------------------------------------------------------
    def calibration_positions(self) -> np.ndarray:
        """Known jig positions (coil centres) used by :meth:`calibrate`.

        Both diagonals of the playing area at 1 cm steps, so every wire sees the coil pass
        over it (and every channel sees a wide range of signal levels).
        """
        t = np.linspace(-1.0, 1.0, 149)
        hx, hy = 0.74, 0.64
        d1 = np.stack([hx * t, hy * t], axis=1)
        d2 = np.stack([hx * t, -hy * t], axis=1)
        xy = np.concatenate([d1, d2])
        return np.concatenate([xy, np.full((len(xy), 1), self.coil_height_m)], axis=1)

    def calibrate(
        self, rng: np.random.Generator, n_avg: int = 50, positions: np.ndarray | None = None
    ) -> Calibration:
        """Estimate each channel's gain and offset from a coil placed at known positions.

        For every channel, ``V_meas = g V_ideal + o`` is fitted by least squares over the
        positions (each reading an average of ``n_avg`` slots).  Channels whose gain is not
        within 0.5..1.5 (dead, stuck at a rail) are marked unusable.
        """
        pos = self.calibration_positions() if positions is None else _as_points(positions)
        ideal = np.concatenate(self.ideal(pos), axis=1)  # (P, C)
        meas = np.zeros_like(ideal)
        for _ in range(n_avg):  # n_avg readings per position, no radio loss on the jig
            meas += np.concatenate(self.measure(pos, rng, dropped=np.zeros(len(pos), bool)), 1)
        meas /= n_avg
        xm, ym = ideal.mean(0), meas.mean(0)
        cov = ((ideal - xm) * (meas - ym)).sum(0)
        var = ((ideal - xm) ** 2).sum(0)
        gain = cov / var
        offset = ym - gain * xm
        resid = meas - (gain * ideal + offset)
        rms = np.sqrt((resid**2).mean(0))
        ok = (gain > 0.5) & (gain < 1.5) & (rms < 5 * self.sigma_V / np.sqrt(n_avg) + 1e-6)
        gain = np.where(ok, gain, 1.0)
        nx = self.grid.nx
        return Calibration(gain[:nx], gain[nx:], offset[:nx], offset[nx:], ok[:nx], ok[nx:])


@dataclass(frozen=True)
class Calibration:
    """Per-channel gain and offset estimates and which channels are usable."""

    gain_x: np.ndarray
    gain_y: np.ndarray
    offset_x: np.ndarray
    offset_y: np.ndarray
    ok_x: np.ndarray
    ok_y: np.ndarray

    @classmethod
    def identity(cls, grid: WireGrid) -> Calibration:
        """No correction, every channel usable."""
        ox, oy = np.zeros(grid.nx), np.zeros(grid.ny)
        return cls(ox + 1, oy + 1, ox, oy, np.ones(grid.nx, bool), np.ones(grid.ny, bool))

    def correct(self, sx: np.ndarray, sy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Remove offset and gain; unusable channels read 0 (and must be masked)."""
        cx = np.where(self.ok_x, (np.asarray(sx) - self.offset_x) / self.gain_x, 0.0)
        cy = np.where(self.ok_y, (np.asarray(sy) - self.offset_y) / self.gain_y, 0.0)
        return cx, cy


def wire_signals(
    coil_pos: np.ndarray,
    coil_axis=(0.0, 0.0, 1.0),
    grid: WireGrid | None = None,
    moment: float = FrontEnd.coil_moment_Am2,
    omega: float = 2 * np.pi * FrontEnd.frequency_hz,
    gain: float = FrontEnd.gain_V_per_V,
) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free demodulated volts ``gain * omega * Lambda`` of every x- and y-wire.

    ``coil_pos`` (3,) or (N, 3) in the field frame (z above the surface) ->
    ``(sx, sy)`` of shapes (nx,), (ny,) or (N, nx), (N, ny).  Lambda is the exact loop flux
    (sum of the finite-segment formula, :func:`irss_mj.sensing.wires.wire_flux`).
    """
    p = _as_points(coil_pos)
    if np.any(p[..., 2] <= 0):
        raise ValueError("coil must be above the playing surface (z > 0)")
    n = np.asarray(coil_axis, float)
    if n.shape != (3,) or np.linalg.norm(n) == 0:
        raise ValueError(f"coil_axis must be a non-zero 3-vector, got {coil_axis!r}")
    fx, fy = wire_flux(p, moment * n / np.linalg.norm(n), grid or WireGrid.default())
    k = gain * omega
    return k * fx, k * fy
