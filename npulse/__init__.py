"""npulse: optical telemetry from aerial robots (LED N-pulse protocol, event-camera receiver).

Import root of the distribution. ``npulse.protocol`` is the folder ``protocol/`` and
``npulse.host`` is ``host/`` (setuptools ``package-dir`` mapping).
"""

__version__ = "0.1.0"
