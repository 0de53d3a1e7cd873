"""The ground side of npulse: decoded LED messages -> MAVLink (``npulse receive``).

- ``relay``: receiver messages -> items to publish (mode-1 votes preferred, duplicates collapsed,
  mode-2 values paired with their sensor digit); pure, driven by stream time.
- ``names``: NAMED_VALUE_FLOAT names (GYRO_X, ATT_ROLL, BATT_VOLT, ... <= 10 characters).
- ``publish``: the one MAVLink publisher (``npulse receive --mavlink-out``, ``npulse demo`` with
  system 42, MAVLink 1 and a NAMED_VALUE_FLOAT for every value): MAVLink 2 by default, ``--identity companion|vehicle``,
  ATTITUDE / SCALED_IMU / BATTERY_STATUS where values map, NAMED_VALUE_FLOAT / STATUSTEXT otherwise,
  LANDING_TARGET / VISION_POSITION_ESTIMATE for mode-3 poses (``npulse pose --mavlink-out``).
"""
