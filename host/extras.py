"""Optional dependencies: a clear error naming the pip extra when one is missing.

``pose`` brings OpenCV (``npulse pose``), ``plots`` brings matplotlib (``npulse figures``, the demo's
report plots, ``pose --plot``), ``ulog`` brings pyulog (PX4 ``.ulg`` bridge sources).
"""

from __future__ import annotations

from importlib import import_module

from npulse.protocol.errors import NpulseError

# module -> (pip extra, distribution name)
EXTRAS = {"cv2": ("pose", "opencv-python-headless"), "matplotlib": ("plots", "matplotlib"),
          "pyulog": ("ulog", "pyulog")}


class MissingExtraError(NpulseError):
    """An optional dependency is not installed; the message names the extra that brings it."""


def require(module: str, what: str):
    """Import and return ``module``; MissingExtraError naming its extra when it is not installed."""
    try:
        return import_module(module)
    except ImportError:
        extra, dist = EXTRAS[module.split(".")[0]]
        raise MissingExtraError(f"{what} needs {dist}, which is not installed: pip install 'npulse[{extra}]'") from None


def pyplot(what: str):
    """matplotlib.pyplot on the Agg backend (MissingExtraError naming ``plots`` when absent)."""
    mpl = require("matplotlib", what)
    mpl.use("Agg")
    return import_module("matplotlib.pyplot")


def have(module: str) -> bool:
    try:
        import_module(module)
    except ImportError:
        return False
    return True
