"""`--report DIR`: gain plots with fits and residuals, pole map, cross-check, summary.md."""

from __future__ import annotations

from pathlib import Path

import control
import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.linalg import expm  # noqa: E402

from .config import INPUT_NAMES, STATE_NAMES  # noqa: E402
from .crosscheck import cross_check  # noqa: E402
from .fit import eval_f32  # noqa: E402
from .model import linearize_many  # noqa: E402

CONTROL_PERIOD_S = 0.001  # the controller runs at the 1 kHz simulation step


def crosscheck_l0_m(design) -> tuple[float, float, float]:
    """Leg lengths of the MuJoCo cross-check: the design range's ends and the standing pose, m."""
    return (design.config.l0_min_m, design.robot.constants.standing_l0_m, design.config.l0_max_m)


def gains_at(design, l0_m: float) -> np.ndarray:
    return eval_f32(design.fit.coeffs32, np.array([l0_m]))[0]


def _plot_gains(design, out: Path) -> None:
    sw, fit = design.sweep, design.fit
    fine = np.linspace(sw.l0_m[0], sw.l0_m[-1], 400)
    kf = eval_f32(fit.coeffs32, fine)
    kg = eval_f32(fit.coeffs32, sw.l0_m)
    fig, axes = plt.subplots(2, 6, figsize=(22, 7), sharex=True)
    for i in range(2):
        for j in range(6):
            ax = axes[i, j]
            ax.plot(sw.l0_m, sw.k[:, i, j], "o", ms=3, label="LQR")
            ax.plot(fine, kf[:, i, j], "-", label="cubic (f32)")
            ax.set_title(f"K[{INPUT_NAMES[i]}][{STATE_NAMES[j]}]  err {100 * fit.error_fraction[i, j]:.2f}%")
            res = ax.twinx()
            res.plot(sw.l0_m, kg[:, i, j] - sw.k[:, i, j], "r:", lw=1)
            res.tick_params(axis="y", colors="r", labelsize=7)
            if i == 1:
                ax.set_xlabel("L0 (m)")
    axes[0, 0].legend(loc="best", fontsize=8)
    fig.suptitle("Gains over leg length: LQR points, cubic fit, residual (red, right axis)")
    fig.tight_layout()
    fig.savefig(out / "gains.png", dpi=80)
    plt.close(fig)


def _plot_poles(design, out: Path) -> None:
    sw = design.sweep
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 5))
    for k in range(6):
        sc = ax1.scatter(sw.closed_poles[:, k].real, sw.closed_poles[:, k].imag, c=sw.l0_m, s=8, cmap="viridis")
    fig.colorbar(sc, ax=ax1, label="L0 (m)")
    ax1.set_xscale("symlog", linthresh=1.0)
    ax1.set_xlabel("Re (rad/s)")
    ax1.set_ylabel("Im (rad/s)")
    ax1.set_title("Closed-loop poles (LQR gains)")
    ax2.plot(sw.l0_m, -sw.closed_poles.real, ".", ms=3)
    ax2.plot(design.fit.check_l0_m, -design.fit.check_max_real, "k-", lw=1, label="slowest, fitted gains (500 pts)")
    ax2.set_yscale("log")
    ax2.set_xlabel("L0 (m)")
    ax2.set_ylabel("−Re (rad/s)")
    ax2.legend()
    fig.tight_layout()
    fig.savefig(out / "poles.png", dpi=80)
    plt.close(fig)


def _plot_crosscheck(checks, out: Path) -> None:
    fig, ax = plt.subplots(figsize=(6, 4))
    l0 = [c.l0_m for c in checks]
    ax.plot(l0, [c.mujoco_pole_rad_s for c in checks], "o", label="MuJoCo mjd_transitionFD")
    ax.plot(l0, [c.hand_pole_rad_s for c in checks], "x", ms=10, label="CasADi model, same hip PD")
    ax.plot(l0, [c.rigid_pole_rad_s for c in checks], "+", ms=10, label="CasADi model, leg welded")
    ax.set_xlabel("L0 (m)")
    ax.set_ylabel("unstable pitch pole (rad/s)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "crosscheck.png", dpi=80)
    plt.close(fig)


def _fmt_k(k: np.ndarray) -> str:
    head = "| | " + " | ".join(STATE_NAMES) + " |\n|---" * 1 + "|---" * 6 + "|\n"
    rows = [f"| {INPUT_NAMES[i]} | " + " | ".join(f"{v:.3f}" for v in k[i]) + " |" for i in range(2)]
    return head + "\n".join(rows)


def write_report(design, out_dir: Path) -> Path:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _plot_gains(design, out)
    _plot_poles(design, out)
    checks = cross_check(design.robot, crosscheck_l0_m(design))
    _plot_crosscheck(checks, out)

    sw, fit, cfg, c = design.sweep, design.fit, design.config, design.robot.constants
    l0_st = c.standing_l0_m
    k18 = gains_at(design, l0_st)
    i18 = int(np.argmin(np.abs(sw.l0_m - l0_st)))
    # Discrete LQR at the control period, for the continuous-vs-discrete choice.
    a, b = sw.a[i18], sw.b[i18]
    n = a.shape[0]
    m = expm(np.block([[a, b], [np.zeros((2, n + 2))]]) * CONTROL_PERIOD_S)
    kd, _, _ = control.dlqr(m[:n, :n], m[:n, n:], cfg.q * CONTROL_PERIOD_S, cfg.r * CONTROL_PERIOD_S)
    dk = np.abs(kd - sw.k[i18]).max() / np.abs(sw.k[i18]).max()
    dk_at = np.unravel_index(np.argmax(np.abs(kd - sw.k[i18])), kd.shape)
    # The continuous gains run by a 1 kHz zero-order-hold loop: largest |z| over the sweep.
    zmax = 0.0
    for ai, bi, ki in zip(sw.a, sw.b, eval_f32(fit.coeffs32, sw.l0_m)):
        mi = expm(np.block([[ai, bi], [np.zeros((2, n + 2))]]) * CONTROL_PERIOD_S)
        zmax = max(zmax, np.abs(np.linalg.eigvals(mi[:n, :n] - mi[:n, n:] @ ki)).max())
    # Robustness: the fitted schedule on the model with the hip rotors in.
    a2, b2 = linearize_many([design.robot.plant(l0, hip_rotor=True) for l0 in fit.check_l0_m])
    kc = eval_f32(fit.coeffs32, fit.check_l0_m)
    hip_max = max(np.linalg.eigvals(x - y @ kk).real.max() for x, y, kk in zip(a2, b2, kc))
    wi, wj = fit.worst_index
    lines = [
        "# LQR design report (`python -m lqr_design`)",
        "",
        f"- model: {design.robot.path.name}; body {c.body_mass_kg:.3f} kg, leg {c.leg_mass_kg:.3f} kg, "
        f"wheel {c.wheel_mass_kg:.3f} kg, total {c.total_mass_kg:.3f} kg",
        f"- sweep: {len(sw.l0_m)} leg lengths over [{cfg.l0_min_m}, {cfg.l0_max_m}] m "
        f"(reachable [{c.l0_reach_m[0]:.4f}, {c.l0_reach_m[1]:.4f}] m); continuous LQR; all controllable "
        f"(min PBH margin {sw.ctrb_margin.min():.2e})",
        f"- pipeline time: {design.seconds:.2f} s",
        f"- open-loop unstable pole: {sw.open_poles.real.max(axis=1).min():.2f} … {sw.open_poles.real.max(axis=1).max():.2f} rad/s",
        f"- closed-loop poles (LQR): real parts {sw.closed_poles.real.min():.1f} … {sw.closed_poles.real.max():.3f} rad/s",
        f"- fitted gains at {len(fit.check_l0_m)} leg lengths: slowest pole {fit.check_max_real.max():.3f} rad/s "
        f"(with hip rotor inertia in the model: {hip_max:.3f} rad/s)",
        f"- worst fit error: {100 * fit.worst_error_fraction:.3f}% of the range of K[{INPUT_NAMES[wi]}][{STATE_NAMES[wj]}] (limit 1%)",
        f"- dlqr at {1000 * CONTROL_PERIOD_S:.0f} ms vs continuous lqr at L0 = {sw.l0_m[i18]:.3f} m: "
        f"max gain difference {100 * dk:.2f}% of the largest gain (at K[{INPUT_NAMES[dk_at[0]]}][{STATE_NAMES[dk_at[1]]}])",
        f"- fitted continuous gains in a {1000 * CONTROL_PERIOD_S:.0f} ms zero-order-hold loop: largest |z| = {zmax:.4f} "
        f"over the sweep (stable when < 1)",
        "",
        f"## Gains at the standing L0 = {l0_st:.3f} m (fitted, f32), u = −K (x − x_ref)",
        "",
        _fmt_k(k18),
        "",
        f"Torque for a 0.1 rad error: θ → T {abs(k18[0, 0]) * 0.1:.2f} N·m, Tp {abs(k18[1, 0]) * 0.1:.2f} N·m; "
        f"φ → T {abs(k18[0, 4]) * 0.1:.2f} N·m, Tp {abs(k18[1, 4]) * 0.1:.2f} N·m "
        f"(wheel peak {c.wheel_peak_torque_nm:g} N·m; hip peak {c.hip_peak_torque_nm:g} N·m per motor).",
        "",
        "## Cross-check: unstable pitch pole, legs held by a hip PD, wheels free",
        "",
        "| L0 (m) | MuJoCo (rad/s) | CasADi, same PD (rad/s) | CasADi, welded (rad/s) | error | equilibrium max abs(qacc) |",
        "|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {x.l0_m:.3f} | {x.mujoco_pole_rad_s:.4f} | {x.hand_pole_rad_s:.4f} | {x.rigid_pole_rad_s:.4f} | "
        f"{100 * x.rel_error:.3f}% | {x.equilibrium_qacc:.1e} |"
        for x in checks
    ]
    lines += ["", "Plots: gains.png, poles.png, crosscheck.png", ""]
    (out / "summary.md").write_text("\n".join(lines))
    return out
