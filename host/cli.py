"""The ``npulse`` command line. Subcommands live in small modules, each with ``register(sub)``.

Library code raises typed errors (``NpulseError`` and subclasses); this is the only place that
turns them into messages on stderr and non-zero exit codes. Every message has argparse's own form,
``npulse COMMAND: error: ...`` (``npulse: error: ...`` before a command is known), and warnings
``npulse COMMAND: warning: ...`` (``host/output.py``).
"""

from __future__ import annotations

import argparse
import re
import sys
from importlib import import_module

from npulse import __version__
from npulse.protocol.errors import NpulseError

from .output import prefix

COMMAND_MODULES = (
    "npulse.host.cmd_codebook",
    "npulse.host.cmd_encode",
    "npulse.host.cmd_codegen",
    "npulse.host.cmd_figures",
    "npulse.host.cmd_decode",
    "npulse.host.cmd_eval",
    "npulse.host.cmd_bench",
    "npulse.host.events.cli",
    "npulse.host.sim.cli",
    "npulse.host.bridge.cli",
    "npulse.host.ground.cli",
    "npulse.host.learn.cli",
    "npulse.host.pose.cli",
    "npulse.host.demo",
    "npulse.host.sources.cli",
    "npulse.host.view.cli",
)


# A negative number, or a comma list of numbers starting with one (-3.3e-05, -0.1,-9.81,0.5, -inf), is a
# value, not an option: argparse's own test knows only -1 and -1.5.
_NUMBER = r"(\d+\.?\d*(e[-+]?\d+)?|\.\d+(e[-+]?\d+)?|inf|nan)"
NEGATIVE_NUMBERS = re.compile(rf"^-{_NUMBER}(,\s*[-+]?{_NUMBER})*$", re.IGNORECASE)


def _numbers_are_values(parser: argparse.ArgumentParser) -> None:
    parser._negative_number_matcher = NEGATIVE_NUMBERS
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for p in action.choices.values():
                _numbers_are_values(p)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="npulse", description="Optical telemetry with LED N-pulse codes.")
    parser.add_argument("--version", action="version", version=f"npulse {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        import_module(name).register(sub)
    _numbers_are_values(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except NpulseError as exc:
        print(f"{prefix(args.command)}: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        print(f"{prefix(args.command)}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
