"""The delay-aware design (lqr_design/delay.py): the sampled, delayed plant is the continuous one
sampled, and the shipped gains hold the loop at every latency of the checked range where the
continuous gains of before do not."""

import dataclasses
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from lqr_design import DesignError, run_design
from lqr_design.config import TunedFor, load_config
from lqr_design.delay import augment, closed_loop_radius, discretize, latency_check
from lqr_design.fit import eval_f32
from lqr_design.pipeline import DEFAULT_CONFIG
from lqr_design.sweep import continuous_gains
from wheelleg import robot_dir

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from robot_variants import VARIANTS, make_variant  # noqa: E402


def _truth(a, b, x0, inputs, period_s, latency_s, periods):
    """The continuous plant integrated with the inputs u_k applied from k·h + τ_j (zero before)."""

    def u(t):
        out = np.zeros(b.shape[1])
        for j, tau in enumerate(latency_s):
            k = int(np.floor((t - tau) / period_s + 1e-12))
            out[j] = inputs[k, j] if 0 <= k < len(inputs) else 0.0
        return out

    edges = sorted({k * period_s + tau for k in range(periods + 1) for tau in latency_s} | {periods * period_s})
    x, t0 = np.asarray(x0, float), 0.0
    for t1 in [e for e in edges if 0.0 < e <= periods * period_s]:
        u_piece = u(0.5 * (t0 + t1))  # constant between two edges
        sol = solve_ivp(lambda t, y, u_piece=u_piece: a @ y + b @ u_piece, (t0, t1), x, rtol=1e-10, atol=1e-12)
        x, t0 = sol.y[:, -1], t1
    return x


@pytest.mark.parametrize("latency_ms", [(0.0, 0.0), (2.0, 2.0), (1.135, 1.64), (0.3, 4.7)])
def test_the_delayed_sampled_plant_is_the_continuous_one_sampled(design, latency_ms):
    a, b = design.sweep.a[20], design.sweep.b[20]
    h, lat = 0.002, np.array(latency_ms) * 1e-3
    rng = np.random.default_rng(1)
    inputs = rng.normal(size=(12, 2))
    x0 = rng.normal(size=6) * 0.01
    plant = discretize(a, b, h, lat)
    aa, ba = augment(plant, max(plant.history, 1))
    z = np.concatenate([x0, np.zeros(aa.shape[0] - 6)])
    for k in range(len(inputs)):
        z = aa @ z + ba @ inputs[k]
    want = _truth(a, b, x0, inputs, h, lat, len(inputs))
    np.testing.assert_allclose(z[:6], want, rtol=1e-6, atol=1e-9)


def test_shipped_gains_hold_every_latency_and_leg_length(design):
    lat = design.latency
    radius, l0, tau = lat.worst
    assert lat.latency_s[:, 1].max() == pytest.approx(0.006 + design.config.delay.hip_frame_s)
    assert (lat.latency_s[0] == 0.0).all()  # no latency at all is checked too
    assert radius < 0.9965, (radius, l0, tau)  # the slow position mode, ~-1.9 rad/s
    print(f"worst spectral radius {radius:.5f} at L0 {l0:.3f} m, latency {1e3 * tau} ms")


def test_the_continuous_gains_of_before_go_unstable_within_the_range(design):
    sw, dl = design.sweep, design.config.delay
    old = latency_check(sw.l0_m, sw.a, sw.b, continuous_gains(sw.a, sw.b, design.config.q, design.config.r),
                        dl.control_period_s, dl.check_latencies_s)  # fmt: skip
    unstable = dl.check_latencies_s[old.worst_radius >= 1.0, 1] - dl.hip_frame_s
    assert old.worst_radius.max() > 1.02 and unstable.min() <= 0.0035, (old.worst_radius.max(), unstable)
    print(f"continuous gains: unstable from latency_s {1e3 * unstable.min():.2f} ms, |z| up to {old.worst_radius.max():.4f}")


def test_the_history_gains_matter(design):
    """The shipped gains without their input-history columns lose the 6 ms case: the history
    terms are part of the design, not decoration."""
    dl = design.config.delay
    i = int(np.argmin(np.abs(design.sweep.l0_m - 0.18)))
    a, b = design.sweep.a[i], design.sweep.b[i]
    k = eval_f32(design.fit.coeffs32, design.sweep.l0_m[i : i + 1])[0]
    tau = 0.006 + dl.frames_s
    with_history = closed_loop_radius(a, b, k, dl.control_period_s, tau)
    without = closed_loop_radius(a, b, k[:, :6], dl.control_period_s, tau)
    assert with_history < 0.997 < without, (with_history, without)


# -- another robot: the weights scaled to it, the latency range enforced ---------------------------
def test_the_weights_scale_with_the_robots_size(design):
    cfg = load_config(DEFAULT_CONFIG)
    c = design.robot.constants
    assert cfg.tuned_for == TunedFor(c.total_mass_kg, c.standing_l0_m)  # tuned on the reference robot
    assert cfg.scaled_to(c.total_mass_kg, c.standing_l0_m) is cfg  # whose gains stay as they were
    assert design.config.scale == (1.0, 1.0)
    k, m = 0.75, 0.8
    other = cfg.scaled_to(m * c.total_mass_kg, k * c.standing_l0_m)
    assert other.scale == pytest.approx((k, m))
    # angles, position and speed as they were, angular rates x k; torques x 1/(m k)^2 x 1/k
    np.testing.assert_allclose(np.diag(other.q) / np.diag(cfg.q), [1, k, 1, 1, 1, k])
    np.testing.assert_allclose(np.diag(other.r) / np.diag(cfg.r), [m**-2 * k**-3] * 2)
    untuned = dataclasses.replace(cfg, tuned_for=None)  # no [lqr.tuned_for]: the weights as written
    assert untuned.scaled_to(m * c.total_mass_kg, k * c.standing_l0_m) is untuned


@pytest.fixture(scope="module")
def smaller(tmp_path_factory):
    """The 25 % smaller variant robot's model and design config (tests/robot_variants.py)."""
    _, length_scale, mass_scale, l0_range_m = next(v for v in VARIANTS if v[0] == "smaller")
    path = make_variant(tmp_path_factory.mktemp("smaller") / "robot", length_scale, mass_scale, l0_range_m)
    robot_dir._generate_module().generate(path, path / robot_dir.PARAMS_FILE)
    return path


def test_the_smaller_robot_holds_every_latency_with_the_scaled_weights(smaller):
    d = run_design(smaller / "wheelleg.xml", smaller / robot_dir.DESIGN_FILE)
    assert d.config.scale == pytest.approx((0.75, 0.75))
    assert (d.latency.latency_s[0] == 0.0).all() and d.latency.latency_s[-1, 0] >= 0.006
    assert len(d.latency.unstable_s) == 0 and d.latency.worst[0] < 0.998, d.latency.worst


def test_a_design_that_loses_part_of_the_latency_range_is_refused(smaller, tmp_path):
    """The reference robot's weights unscaled on the smaller robot: its faster loop is unstable
    with no latency at all and from ~3.4 ms on; the design says so and writes nothing."""
    text = (smaller / robot_dir.DESIGN_FILE).read_text()
    unscaled = re.sub(r"(?ms)^\[lqr\.tuned_for\].*?(?=^\[)", "", text)
    assert "tuned_for" not in unscaled and "[delay]" in unscaled
    cfg = tmp_path / "design.toml"
    cfg.write_text(unscaled)
    with pytest.raises(DesignError, match=r"unstable at \d+ of the checked latencies \(wheel/hips, ms\): 0\.00/0\.00, .*raise \[lqr\.r\]"):
        run_design(smaller / "wheelleg.xml", cfg)
