"""The air side of npulse: MAVLink telemetry -> LED messages (``npulse bridge``).

- ``fields``: which telemetry channels to send (``--fields``), resolved on ``host.telemetry.FIELDS``.
- ``schedule``: the online scheme as a pure function of (readings, period): which message goes out
  in which slot, plus the predefined event messages (low battery, telemetry link lost).
- ``source``: MAVLink input from any pymavlink connection string, a .tlog replayed in real time or
  fast; bad frames are skipped and counted.
- ``autopilot``: onboard logs as sources, ArduPilot dataflash (.BIN) and PX4 ULog (.ulg), with the
  tlog path's field names; a log's kind is told by its bytes and any other file is refused.
- ``link``: the host-link client (SPEC.md, Sect. 6) over pyserial: ACKs, bounded retries, reconnect
  with exponential backoff, a bounded queue with a documented drop policy.
- ``encode``: a planned slot -> ``Transmission`` (timeline) or host-link command (same f32 value).
- ``simout``: the ``--sim`` output (LED timeline CSV and a JSON of what was sent).
- ``standin``: a Python stand-in transmitter speaking the host link on a serial port or pty
  (``python -m npulse.host.bridge.standin --link PATH``).
- ``signals``: Ctrl-C / SIGTERM -> a clean stop with a summary (exit code 130).
"""
