"""Printing helpers shared by the subcommands (JSON lines for ``--json``, plain text otherwise)."""

from __future__ import annotations

import json
import sys
from typing import Any


def emit_json(obj: Any) -> None:
    json.dump(obj, sys.stdout, ensure_ascii=False, default=_default)
    sys.stdout.write("\n")


def _default(o: Any):
    if hasattr(o, "tolist"):
        return o.tolist()
    if isinstance(o, (set, frozenset, tuple)):
        return list(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def prefix(command: str | None = None) -> str:
    """``npulse COMMAND`` (the form argparse uses for usage errors), ``npulse`` without one."""
    return f"npulse {command}" if command else "npulse"


def warn(text: str, command: str | None = None) -> None:
    """One warning line on stderr: ``npulse COMMAND: warning: TEXT``."""
    print(f"{prefix(command)}: warning: {text}", file=sys.stderr, flush=True)


def error_line(text: str, command: str | None = None) -> None:
    """One error line on stderr, in the CLI's form (for commands that return their own exit code)."""
    print(f"{prefix(command)}: error: {text}", file=sys.stderr, flush=True)


def ms(us: int | float) -> str:
    return f"{us / 1000:.1f} ms"


def check_output_file(path, flag: str) -> None:
    """Before a run: the folder that ``path`` (given with ``flag``, e.g. ``-o``) goes into must exist
    and be writable, so that a long run is not lost at the end. OutputPathError otherwise."""
    import os
    from pathlib import Path

    from .errors import OutputPathError

    if path is None:
        return
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise OutputPathError(f"{flag} {path}: is a folder, expected a file name")
    if not folder.is_dir():
        raise OutputPathError(f"{flag} {path}: folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputPathError(f"{flag} {path}: folder {str(folder)!r} is not writable")
