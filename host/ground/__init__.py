"""The ground side of npulse: decoded LED messages -> MAVLink (``npulse receive``).

- ``relay``: receiver messages -> items to publish (mode-1 votes preferred, duplicates collapsed,
  mode-2 values paired with their sensor digit); pure, driven by stream time.
- ``names``: NAMED_VALUE_FLOAT names (GYRO_X, ATT_ROLL, BATT_VOLT, ... <= 10 characters).
- ``mavout``: pymavlink publisher (NAMED_VALUE_FLOAT, STATUSTEXT, HEARTBEAT once per second of
  stream time) under its own system id (default 42, component MAV_COMP_ID_ONBOARD_COMPUTER);
  used by ``npulse demo``.
- ``publish``: what ``npulse receive --mavlink-out`` uses: MAVLink 2, ``--identity companion|vehicle``,
  ATTITUDE / SCALED_IMU / BATTERY_STATUS where values map, NAMED_VALUE_FLOAT / STATUSTEXT otherwise,
  LANDING_TARGET / VISION_POSITION_ESTIMATE for mode-3 poses (``npulse pose --mavlink-out``).
"""
