"""The ``physdyn`` command (also ``python -m physdyn``).

Each subcommand is a pair of functions: ``_add_NAME(subparsers)`` declares its
arguments and ``_run_NAME(args) -> int`` does the work. Bad input raises
:class:`physdyn.errors.InputError`, printed as one line with exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from physdyn.errors import InputError

__all__ = ["main"]

Runner = Callable[[argparse.Namespace], int]


# --------------------------------------------------------------------------- urdf
def _add_urdf(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("urdf", help="write the humanoid as a standard URDF file")
    p.add_argument("--height", type=float, default=None, help="subject height [m] (default: SMPL neutral, 1.70)")
    p.add_argument("--mass", type=float, default=70.0, help="subject mass [kg] (default 70)")
    p.add_argument("--gender", choices=["neutral", "male", "female"], default="neutral")
    p.add_argument("--out", required=True, help="output .urdf path")


def _run_urdf(args: argparse.Namespace) -> int:
    from physdyn.body import Humanoid

    if args.height is None:
        body = Humanoid.default(mass=args.mass, gender=args.gender)
    else:
        body = Humanoid.from_height(args.height, mass=args.mass, gender=args.gender)
    path = body.write_urdf(args.out)
    print(f"wrote {path} (height {body.height:.3f} m, mass {body.total_mass:.2f} kg)")
    return 0


# ----------------------------------------------------------------------- registry
_COMMANDS: list[tuple[Callable[[argparse._SubParsersAction], None], str, Runner]] = [
    (_add_urdf, "urdf", _run_urdf),
]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``physdyn`` command."""
    from physdyn import __version__

    parser = argparse.ArgumentParser(
        prog="physdyn",
        description="Physically plausible, scene-aware human motion from monocular estimates.",
    )
    parser.add_argument("--version", action="version", version=f"physdyn {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for add, _, _ in _COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (2 for bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    runner = {name: run for _, name, run in _COMMANDS}[args.command]
    try:
        return runner(args)
    except InputError as exc:
        print(f"physdyn {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
