"""python -m lqr_design [--check] [--report DIR] [--config PATH] [--model PATH] [--out PATH] [--data PATH]"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from wheelleg.robot_params import ParamError

from .check import compare
from .errors import DesignError
from .pipeline import DEFAULT_CONFIG, DEFAULT_MODEL, DEFAULT_OUT, run_design


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m lqr_design", description=__doc__)
    ap.add_argument("--model", type=Path, default=DEFAULT_MODEL, help="MJCF of the robot (default models/wheelleg.xml)")
    ap.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="sweep range and Q, R (default lqr_design/config.toml)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="generated Rust (default rust/core/src/gains.rs)")
    ap.add_argument("--data", type=Path, help="also write the gains and robot constants as JSON (a robot folder's robot.json)")
    ap.add_argument("--check", action="store_true", help="fail (exit 1) if --out differs from a fresh run; write nothing")
    ap.add_argument("--report", type=Path, metavar="DIR", help="also write plots and summary.md to DIR")
    args = ap.parse_args(argv)
    try:
        design = run_design(args.model, args.config)
        if args.report is not None:
            from .report import write_report  # matplotlib only when asked

            write_report(design, args.report)
            print(f"report written to {args.report}")
        if args.check:
            committed = args.out.read_text() if args.out.is_file() else None
            result = compare(committed, design.rust)
            print(result.summary, file=sys.stdout if result.ok else sys.stderr)
            return 0 if result.ok else 1
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(design.rust)
        if args.data is not None:
            args.data.parent.mkdir(parents=True, exist_ok=True)
            args.data.write_text(design.data)
            print(f"wrote {args.data}")
        f = design.fit
        print(
            f"wrote {args.out} in {design.seconds:.2f} s: {len(design.sweep.l0_m)} leg lengths "
            f"[{design.config.l0_min_m}, {design.config.l0_max_m}] m, worst fit error "
            f"{100 * f.worst_error_fraction:.2f}% of range (K{f.worst_index}), fitted closed loop stable at "
            f"{len(f.check_l0_m)} points (max |z| {f.check_radius.max():.4f} at {1e3 * design.config.delay.control_period_s:g} ms); "
            f"latency 0-{1e3 * design.config.delay.check_latency_max_s:g} ms: worst |z| {design.latency.worst[0]:.4f}"
        )
        return 0
    except (DesignError, ParamError) as e:
        print(f"lqr_design: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
