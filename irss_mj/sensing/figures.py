"""Figures of the magnetic pose system, written as PNGs (generated outputs, not committed).

    python -m irss_mj.sensing.figures [OUTDIR]     # default outputs/sensing

* ``profile.png``: one vertical coil's demodulated voltage across the x-wires (exact loop
  model, infinite-wire law, one noisy reading);
* ``error_map.png``: the Cramer-Rao bound of one coil fix over the field and the measured
  RMS error of the estimator at a grid of positions (ratio shown in the title).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .frontend import FrontEnd
from .reconstruct import crlb, locate_batch
from .wires import MU0


def profile_figure(path: Path, fe: FrontEnd) -> None:
    import matplotlib.pyplot as plt

    x0, y0 = 0.3071, 0.1
    pos = np.array([x0, y0, fe.coil_height_m])
    sx, _ = fe.ideal(pos)
    meas, _ = fe.measure(pos, np.random.default_rng(0))
    xi = fe.grid.x_positions
    fine = np.linspace(x0 - 0.25, x0 + 0.25, 1001)
    h = fe.coil_wire_height_m
    k = fe.gain_V_per_V * fe.omega * MU0 * fe.coil_moment_Am2 / (2 * np.pi)
    inf = k * (fine - x0) / ((fine - x0) ** 2 + h**2)
    sel = np.abs(xi - x0) < 0.25
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(fine * 1e3, inf, "-", color="0.6", label="infinite wire, return at infinity")
    ax.plot(xi[sel] * 1e3, sx[sel], "o", color="C0", label="exact loops (leads, return)")
    ax.plot(xi[sel] * 1e3, meas[sel], "x", color="C3",
            label=f"one slot through the front end (sigma {fe.noise_sigma_V * 1e3:.0f} mV)")
    ax.axvline(x0 * 1e3, color="k", lw=0.8, ls=":")
    ax.set_xlabel("x-wire position x_i (mm)")
    ax.set_ylabel("demodulated voltage (V)")
    ax.set_title(f"vertical coil at x0 = {x0 * 1e3:.1f} mm, h = {h * 1e3:.0f} mm, "
                 f"pitch {fe.grid.pitch_m * 1e3:.0f} mm")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def error_map_figure(path: Path, fe: FrontEnd, n_draws: int = 20) -> None:
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(1)
    gx = np.linspace(-0.745, 0.745, 61)
    gy = np.linspace(-0.645, 0.645, 53)
    xx, yy = np.meshgrid(gx, gy)
    pos = np.c_[xx.ravel(), yy.ravel(), np.full(xx.size, fe.coil_height_m)]
    cov = crlb(pos, fe)
    bound = np.sqrt(cov[:, 0, 0] + cov[:, 1, 1]).reshape(xx.shape)  # radial std
    cal = fe.calibrate(rng)
    sq = np.zeros(len(pos))
    for _ in range(n_draws):
        cx, cy = cal.correct(*fe.measure(pos, rng))
        res = locate_batch(cx, cy, frontend=fe, mask_x=cal.ok_x, mask_y=cal.ok_y)
        sq += np.sum((res.xy - pos[:, :2]) ** 2, axis=1)
    rms = np.sqrt(sq / n_draws).reshape(xx.shape)
    ratio = np.sqrt(np.mean(rms**2) / np.mean(bound**2))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8), sharey=True)
    vmax = max(bound.max(), np.percentile(rms, 99)) * 1e3
    vmin = 0.8 * bound.min() * 1e3
    for ax, data, title in (
        (axes[0], bound, "Cramer-Rao bound, radial std (mm)"),
        (axes[1], rms, f"measured RMS error, {n_draws} draws (mm)"),
    ):
        im = ax.pcolormesh(gx * 1e3, gy * 1e3, data * 1e3, vmin=vmin, vmax=vmax, shading="auto")
        ax.set_aspect("equal")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("x (mm)")
        fig.colorbar(im, ax=ax, shrink=0.85)
    axes[0].set_ylabel("y (mm)")
    fig.suptitle(
        f"one coil fix over the playing area (bound {bound.min() * 1e3:.3f}-"
        f"{bound.max() * 1e3:.3f} mm): RMS / CRLB = {ratio:.3f}", fontsize=11,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0] if args else "outputs/sensing")
    out.mkdir(parents=True, exist_ok=True)
    fe = FrontEnd()
    profile_figure(out / "profile.png", fe)
    error_map_figure(out / "error_map.png", fe)
    print(f"wrote {out / 'profile.png'} and {out / 'error_map.png'}")


if __name__ == "__main__":
    main()
