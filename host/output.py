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


def ms(us: int | float) -> str:
    return f"{us / 1000:.1f} ms"
