"""`--report DIR`: gain plots with fits and residuals, pole map, cross-check, summary.md."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .config import INPUT_NAMES, STATE_NAMES  # noqa: E402
from .crosscheck import cross_check, delayed_cross_check  # noqa: E402
from .delay import closed_loop_radius, latency_check  # noqa: E402
from .fit import eval_f32  # noqa: E402
from .model import linearize_many  # noqa: E402
from .sweep import continuous_gains  # noqa: E402


def crosscheck_l0_m(design) -> tuple[float, float, float]:
    """Leg lengths of the MuJoCo cross-check: the design range's ends and the standing pose, m."""
    return (design.config.l0_min_m, design.robot.constants.standing_l0_m, design.config.l0_max_m)


def gains_at(design, l0_m: float) -> np.ndarray:
    return eval_f32(design.fit.coeffs32, np.array([l0_m]))[0]


def column_names(history: int) -> tuple[str, ...]:
    """The gain columns: the state, then the past inputs (u1_t = u_{k−1}[T], …)."""
    return STATE_NAMES + tuple(f"u{a}_{n}" for a in range(1, history + 1) for n in INPUT_NAMES)


def _plot_gains(design, out: Path) -> None:
    sw, fit = design.sweep, design.fit
    names = column_names(sw.history)
    fine = np.linspace(sw.l0_m[0], sw.l0_m[-1], 400)
    kf = eval_f32(fit.coeffs32, fine)
    kg = eval_f32(fit.coeffs32, sw.l0_m)
    cols = len(names)
    fig, axes = plt.subplots(2, cols, figsize=(3.7 * cols, 7), sharex=True)
    for i in range(2):
        for j in range(cols):
            ax = axes[i, j]
            ax.plot(sw.l0_m, sw.k[:, i, j], "o", ms=3, label="LQR")
            ax.plot(fine, kf[:, i, j], "-", label="cubic (f32)")
            ax.set_title(f"K[{INPUT_NAMES[i]}][{names[j]}]  err {100 * fit.error_fraction[i, j]:.2f}%")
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


def _plot_latency(design, cont, out: Path) -> None:
    lat = design.latency
    fig, ax = plt.subplots(figsize=(7, 4))
    extra_ms = 1e3 * (lat.latency_s[:, 1] - design.config.delay.hip_frame_s)
    ax.plot(extra_ms[1:], lat.worst_radius[1:], "o-", ms=3, label="delay-aware dlqr (shipped)")
    ax.plot(extra_ms[1:], cont.worst_radius[1:], "x-", ms=4, label="continuous lqr, no delay (before)")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xlabel("command latency_s (ms), CAN frames on top")
    ax.set_ylabel("worst spectral radius over L0")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "latency.png", dpi=80)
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
    rate = np.log(design.fit.check_radius) / design.config.delay.control_period_s
    ax2.plot(design.fit.check_l0_m, -rate, "k-", lw=1, label="slowest, fitted gains (500 pts)")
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


def _fmt_k(k: np.ndarray, names: tuple[str, ...]) -> str:
    head = "| | " + " | ".join(names) + " |\n" + "|---" * (len(names) + 1) + "|\n"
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
    dl, names = cfg.delay, column_names(sw.history)
    l0_st = c.standing_l0_m
    k18 = gains_at(design, l0_st)
    # The design of before (continuous, no delay) through the same latency sweep.
    cont = latency_check(sw.l0_m, sw.a, sw.b, continuous_gains(sw.a, sw.b, cfg.q, cfg.r), dl.control_period_s, dl.check_latencies_s)
    _plot_latency(design, cont, out)
    unstable = dl.check_latencies_s[cont.worst_radius >= 1.0]
    first_bad = f"{1e3 * (unstable[0, 1] - dl.hip_frame_s):.2f} ms" if len(unstable) else "never in the range"
    r_worst, l0_worst, tau_worst = design.latency.worst
    # Robustness: the fitted schedule on the model with the hip rotors in.
    a2, b2 = linearize_many([design.robot.plant(l0, hip_rotor=True) for l0 in fit.check_l0_m])
    kc = eval_f32(fit.coeffs32, fit.check_l0_m)
    hip_max = max(closed_loop_radius(x, y, kk, dl.control_period_s, dl.design_latency_s) for x, y, kk in zip(a2, b2, kc))
    delayed = delayed_cross_check(design, crosscheck_l0_m(design))
    wi, wj = fit.worst_index
    lines = [
        "# LQR design report (`python -m lqr_design`)",
        "",
        f"- model: {design.robot.path.name}; body {c.body_mass_kg:.3f} kg, leg {c.leg_mass_kg:.3f} kg, "
        f"wheel {c.wheel_mass_kg:.3f} kg, total {c.total_mass_kg:.3f} kg",
        f"- sweep: {len(sw.l0_m)} leg lengths over [{cfg.l0_min_m}, {cfg.l0_max_m}] m "
        f"(reachable [{c.l0_reach_m[0]:.4f}, {c.l0_reach_m[1]:.4f}] m); all controllable "
        f"(min PBH margin {sw.ctrb_margin.min():.2e})",
        f"- the loop as it runs: sampled at {1e3 * dl.control_period_s:g} ms, design latency "
        f"{1e3 * dl.design_latency_s[0]:.3f} ms (wheel) / {1e3 * dl.design_latency_s[1]:.3f} ms (hips); "
        f"{sw.history} past input(s) in the state; `control.dlqr`",
        f"- pipeline time: {design.seconds:.2f} s",
        f"- open-loop unstable pole: {sw.open_poles.real.max(axis=1).min():.2f} … {sw.open_poles.real.max(axis=1).max():.2f} rad/s",
        f"- closed-loop poles (dlqr, as ln z / h): real parts {sw.closed_poles.real.min():.1f} … {sw.closed_poles.real.max():.3f} rad/s",
        f"- fitted gains at {len(fit.check_l0_m)} leg lengths, design latency: largest |z| {fit.check_radius.max():.5f} "
        f"(with hip rotor inertia in the model: {hip_max:.5f})",
        f"- worst fit error: {100 * fit.worst_error_fraction:.3f}% of the range of K[{INPUT_NAMES[wi]}][{names[wj]}] (limit 1%)",
        f"- latency 0 and latency_s 0 … {1e3 * dl.check_latency_max_s:g} ms (+ frames), every sweep leg length: "
        f"worst |z| {r_worst:.5f} (L0 {l0_worst:.3f} m, {1e3 * tau_worst[0]:.3f} / {1e3 * tau_worst[1]:.3f} ms); "
        f"the continuous design of before (same Q, R): worst |z| {cont.worst_radius.max():.4f}, unstable from latency_s = {first_bad}",
        "",
        f"## Gains at the standing L0 = {l0_st:.3f} m (fitted, f32), u = −K [x − x_ref; u_(k−1); …]",
        "",
        _fmt_k(k18, names),
        "",
        f"Torque for a 0.1 rad error: θ → T {abs(k18[0, 0]) * 0.1:.2f} N·m, Tp {abs(k18[1, 0]) * 0.1:.2f} N·m; "
        f"φ → T {abs(k18[0, 4]) * 0.1:.2f} N·m, Tp {abs(k18[1, 4]) * 0.1:.2f} N·m "
        f"(wheel peak {c.wheel_peak_torque_nm:g} N·m; hip peak {c.hip_peak_torque_nm:g} N·m per motor).",
        "",
        "## Spectral radius over latency (worst over the leg lengths)",
        "",
        "| latency_s (ms) | delay-aware (shipped) | continuous (before) |",
        "|---|---|---|",
    ]
    for tau, r_new, r_old in zip(dl.check_latencies_s[1::4], design.latency.worst_radius[1::4], cont.worst_radius[1::4]):
        lines.append(f"| {1e3 * (tau[1] - dl.hip_frame_s):.2f} | {r_new:.5f} | {r_old:.5f} |")
    lines += [
        "",
        "## Cross-check with the delay: wheel-only delayed dlqr on the hand model, closed on both models",
        "",
        "| L0 (m) | latency (ms) | MuJoCo: least damped fast mode, Re s (rad/s) | CasADi (rad/s) | MuJoCo max abs(z) | CasADi max abs(z) |",
        "|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {x.l0_m:.3f} | {1e3 * x.latency_s:.1f} | {x.mujoco_rate_rad_s:.4f} | {x.hand_rate_rad_s:.4f} | "
        f"{x.mujoco_radius:.5f} | {x.hand_radius:.5f} |"
        for x in delayed
    ]
    lines += [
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
    lines += ["", "Plots: gains.png, poles.png, latency.png, crosscheck.png", ""]
    (out / "summary.md").write_text("\n".join(lines))
    return out
