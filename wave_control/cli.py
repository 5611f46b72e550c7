"""``python -m wave_control <command>`` (also installed as ``wave-control``)."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from wave_control.core.errors import WaveControlError


def _simulate(args: argparse.Namespace) -> int:
    from wave_control.tools.simulate import simulate

    metrics = simulate(args.config, args.out, plot=args.plot)
    sim = metrics['simulation']
    print(f"simulated {sim['samples']} samples ({sim['duration_s']:g} s at {sim['rate_hz']:g} Hz, "
          f"{sim['samples_per_s']:.3g} samples/s); wrote {args.out}/bag and "
          f'{args.out}/metrics.json')
    print(json.dumps(sim['max_abs_position_m']))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with one sub-command per tool."""
    parser = argparse.ArgumentParser(prog='wave-control', description=__doc__)
    commands = parser.add_subparsers(dest='command', required=True)
    sim = commands.add_parser('simulate', help='run the rig (and pipeline) without a ROS graph')
    sim.add_argument('config', help='scenario YAML (a path, or a name in the config folder)')
    sim.add_argument('--out', required=True, help='output folder (bag/ and metrics.json)')
    sim.add_argument('--plot', action='store_true', help='also write positions.png')
    sim.set_defaults(run=_simulate)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except WaveControlError as exc:
        print(f'wave-control {args.command}: error: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
