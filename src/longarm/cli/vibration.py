"""``longarm vibration``: the flexible-arm study of path profiles (:mod:`longarm.dynamics.study`).

Errors longarm raises on purpose (:class:`~longarm.errors.LongArmError`) are printed as one
line on stderr, ``longarm vibration: error: ...``, with exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from longarm.dynamics.flexible import DEFAULT_DAMPING_RATIO
from longarm.dynamics.profiles import COMPARISONS, DEFAULT_DURATION, PROFILES
from longarm.dynamics.simulation import CONTROLLERS, DEFAULT_BANDWIDTH_HZ
from longarm.dynamics.study import DEFAULT_SETTLE
from longarm.errors import LongArmError

__all__ = ["main", "parser"]


def parser() -> argparse.ArgumentParser:
    """The subcommand's options."""
    p = argparse.ArgumentParser(
        prog="longarm vibration",
        description="Flexible-arm comparison of path profiles of different smoothness: at equal "
        "time, each stretched to its own joint limits, and (where LongArm.retime exists) the "
        "quartic path re-timed time-optimally.",
    )
    p.add_argument(
        "--duration", type=float, default=DEFAULT_DURATION, help="equal-time / base T [s]"
    )
    p.add_argument("--orientation", choices=("so3", "axis-angle"), default="so3")
    p.add_argument("--controller", choices=CONTROLLERS, default="pd")
    p.add_argument("--bandwidth", type=float, default=DEFAULT_BANDWIDTH_HZ, help="PD [Hz]")
    p.add_argument("--damping", type=float, default=DEFAULT_DAMPING_RATIO, help="ratio [-]")
    p.add_argument("--settle", type=float, default=DEFAULT_SETTLE, help="[s] after the stop")
    p.add_argument("--profiles", nargs="+", choices=tuple(PROFILES), default=list(PROFILES))
    p.add_argument("--comparisons", nargs="+", choices=COMPARISONS, default=list(COMPARISONS))
    p.add_argument("--out", type=Path, default=Path("vibration"), help="folder for the plots")
    p.add_argument("--no-plots", action="store_true")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the study, print the table, write the plots. Returns the exit status."""
    args = parser().parse_args(None if argv is None else list(argv))
    try:
        from longarm.dynamics.study import format_table, run_comparison

        table = run_comparison(
            profiles=args.profiles,
            comparisons=args.comparisons,
            duration=args.duration,
            orientation=args.orientation,
            controller=args.controller,
            bandwidth_hz=args.bandwidth,
            damping_ratio=args.damping,
            settle=args.settle,
        )
        print(format_table(table))
        if not args.no_plots:
            from longarm.dynamics.figures import write_plots

            for path in write_plots(table, args.out):
                print(f"wrote {path}")
    except LongArmError as exc:
        print(f"longarm vibration: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
