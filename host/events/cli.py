"""``npulse info FILE [--json]``: wired into ``npulse.host.cli`` by ``register(subparsers)``.

Exit codes: 0 on success; 1 when the file cannot be read (EventFileError, message on stderr).
"""

from __future__ import annotations

import argparse
import json
import sys

from .errors import EventFileError
from .info import format_summary, summarize
from .open import FORMATS


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``info`` sub-command to an argparse ``subparsers`` object."""
    p = subparsers.add_parser(
        "info", help="describe an event file (format, geometry, count, duration, rate, polarity)",
        description="Print format, geometry, event count, duration, event rate, polarity balance "
                    "and skipped/anomalous words of an event file (RAW EVT 2.0/3.0, DAT, "
                    "AEDAT 4, NPY, CSV).")
    p.add_argument("file", help="event file")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--format", choices=FORMATS, default=None,
                   help="skip format detection (e.g. for a RAW file without a header)")
    p.add_argument("--strict", action="store_true",
                   help="fail on the first anomaly instead of skipping and counting it")
    p.set_defaults(func=run_info)
    return p


def run_info(args: argparse.Namespace) -> int:
    try:
        s = summarize(args.file, fmt=getattr(args, "format", None),
                      strict=getattr(args, "strict", False))
    except EventFileError as e:
        from npulse.host.output import error_line

        error_line(str(e), "info")
        return 1
    if getattr(args, "json", False):
        print(json.dumps(s, indent=2))
    else:
        print(format_summary(s))
    return 0
