"""Data files shipped with npulse, found by name in a checkout and in an installed wheel.

One lookup: ``data_file(kind, name)``. Kinds and where their files live:

| kind        | in a checkout (repository root)       | in the wheel (``npulse/data/``) |
|-------------|---------------------------------------|---------------------------------|
| ``codebook``  | ``codebooks/NAME.yaml``, ``codebooks/examples/NAME.yaml``, ``codebooks/fast/NAME.yaml`` | ``codebooks/...`` (same layout) |
| ``layout``    | ``codebooks/layouts/NAME.yaml``         | ``codebooks/layouts/NAME.yaml`` |
| ``mavlink``   | ``tests/data/mavlink/NAME``             | ``mavlink/NAME``                |
| ``reference`` | ``tests/data/reference/NAME``           | ``reference/NAME``              |

The wheel gets them through setuptools' ``package-dir`` mapping (``npulse.data.codebooks`` =
``codebooks/`` and so on, see pyproject.toml), so the repository keeps one copy of every file.
A missing file raises ``DataFileError`` naming what was looked for and where.
"""

from __future__ import annotations

from pathlib import Path

from npulse.protocol.errors import NpulseError

_HERE = Path(__file__).resolve().parent
# a checkout: npulse/data/ -> the repository root two levels up (has pyproject.toml)
_CHECKOUT = _HERE.parents[1]

# kind -> list of (folder in the wheel, folder in a checkout), searched in order; suffix added to NAME
_KINDS: dict[str, tuple[str, list[tuple[str, str]]]] = {
    "codebook": (".yaml", [("codebooks", "codebooks"), ("codebooks/examples", "codebooks/examples"),
                           ("codebooks/fast", "codebooks/fast")]),
    "layout": (".yaml", [("codebooks/layouts", "codebooks/layouts")]),
    "mavlink": ("", [("mavlink", "tests/data/mavlink")]),
    "reference": ("", [("reference", "tests/data/reference")]),
}

KINDS = tuple(_KINDS)


class DataFileError(NpulseError):
    """A shipped data file that cannot be found."""


def _folders(kind: str) -> list[Path]:
    suffix, pairs = _KINDS[kind]
    out = []
    for in_wheel, in_checkout in pairs:
        out.append(_HERE / in_wheel)
        if (_CHECKOUT / "pyproject.toml").is_file():
            out.append(_CHECKOUT / in_checkout)
    return out


def data_file(kind: str, name: str) -> Path:
    """The path of shipped data file ``name`` of ``kind`` (``codebook``/``layout``: NAME without
    ``.yaml``, e.g. ``paper-90``, ``uav-kite``; ``mavlink``/``reference``: the file name)."""
    if kind not in _KINDS:
        raise ValueError(f"unknown data kind {kind!r} (one of {', '.join(_KINDS)})")
    suffix = _KINDS[kind][0]
    fname = name if (not suffix or name.endswith(suffix)) else name + suffix
    for folder in _folders(kind):
        p = folder / fname
        if p.is_file():
            return p
    raise DataFileError(f"no shipped {kind} named {name!r} (known: {', '.join(names(kind)) or 'none'})")


def names(kind: str) -> list[str]:
    """Names of the shipped files of ``kind`` (without ``.yaml`` for codebooks and layouts)."""
    suffix = _KINDS[kind][0]
    seen: dict[str, None] = {}
    for folder in _folders(kind):
        if folder.is_dir():
            for p in sorted(folder.iterdir()):
                if p.is_file() and (not suffix or p.name.endswith(suffix)) and not p.name.startswith(("_", ".")):
                    if not suffix and p.suffix == ".md":
                        continue
                    seen[p.name[: -len(suffix)] if suffix else p.name] = None
    return list(seen)


def is_name(arg: str) -> bool:
    """True when ``arg`` looks like a bare name (no folder, no ``.yaml``), not a path."""
    return "/" not in arg and "\\" not in arg and not arg.endswith((".yaml", ".yml")) and arg not in ("", ".", "..")


def resolve(kind: str, arg: str | Path) -> Path:
    """A command-line argument that is a file path or the name of a shipped file: an existing path
    wins; a bare name (``paper-90``, ``uav-kite``) is looked up with ``data_file``; anything else is
    returned as the path it is (its reader then reports it missing)."""
    p = Path(arg)
    if p.exists() or not is_name(str(arg)):
        return p
    return data_file(kind, str(arg))
