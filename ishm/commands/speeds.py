"""``ishm speeds``: resonance and cancellation speeds; its parser and the run."""

from __future__ import annotations

import json
import math

from ishm.errors import IshmError

__all__ = ["add_parser"]


def add_parser(sub) -> None:
    """The ``ishm speeds`` subcommand and its options."""
    s = sub.add_parser("speeds", help="resonance and cancellation speeds",
                       description="Resonance speeds s·n1/i and cancellation speeds 2·L·n1/(2i+1) (i >= 1).")
    s.add_argument("--frequency", type=float, required=True, help="bridge frequency n1, Hz")
    s.add_argument("--span", type=float, required=True, help="span L, m")
    s.add_argument("--spacing", type=float, required=True, help="regular axle-group (car) spacing s, m")
    s.add_argument("--max-speed", type=float, default=420.0, help="highest speed listed, km/h (default 420)")
    s.add_argument("--runs", default=None, help="run speeds to assess, km/h, e.g. 135,150,160")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=_cmd_speeds)


def _cmd_speeds(args) -> int:
    from ishm.speeds import speed_report

    runs = ()
    if args.runs:
        try:
            runs = tuple(float(x) for x in args.runs.split(","))
        except ValueError:
            raise IshmError(f"--runs {args.runs!r} must be speeds in km/h like 135,150") from None
        bad = [v for v in runs if not (math.isfinite(v) and v > 0)]
        if bad:
            raise IshmError(f"--runs {args.runs} holds {bad[0]:g}: run speeds must be positive, km/h")
    report = speed_report(args.frequency, args.span, args.spacing, run_speeds_kmh=runs,
                          max_speed_kmh=args.max_speed)
    if args.json:
        print(json.dumps(report.to_dict(), indent=1))
        return 0
    print(f"bridge n1 = {args.frequency:g} Hz, span L = {args.span:g} m, axle-group spacing s = {args.spacing:g} m")
    print("resonance speeds v_crit,i = s·n1/i:")
    for c in report.resonance:
        print(f"  i = {c.order:2d}: {c.speed_kmh:8.1f} km/h  ({c.speed_m_s:6.2f} m/s)")
    print("cancellation speeds v_canc,i = 2·L·n1/(2i+1), i >= 1:")
    for c in report.cancellation:
        print(f"  i = {c.order:2d}: {c.speed_kmh:8.1f} km/h  ({c.speed_m_s:6.2f} m/s)")
    for r in report.runs:
        d = r.to_dict()
        flags = [k for k in ("near_resonance", "near_cancellation") if d.get(k)]
        print(f"run {d['speed_kmh']:g} km/h: {', '.join(flags) if flags else 'clear of both'}")
    if report.recommended_speeds:
        print("best speeds for identification (near resonance, away from cancellation):")
        for rng in report.recommended_speeds:
            print(f"  {rng.low_kmh:.0f}-{rng.high_kmh:.0f} km/h (around v_crit,{rng.resonance_order} = "
                  f"{rng.resonance_speed_kmh:.1f} km/h)")
    return 0

