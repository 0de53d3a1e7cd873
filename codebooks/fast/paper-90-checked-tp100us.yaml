# paper-90-tp100us with the checked framing of codebooks/paper-90-checked.yaml (issue 13): one check
# symbol (weighted sum of the pulse counts mod 29, SPEC.md Sect. 1) after every message copy. Why at
# this t_p (issue 14): on the UAV at t_p 100 us propeller blades on a tentative track fake short
# messages (LED_1, one pulse, repeated with the right G) that two copies agree on; with the check a
# one-pulse message must be followed by a 28-pulse check symbol, which a blade does not fake.
# The paper's 90-symbol codebook (codebooks/paper-90.yaml: same symbols, same pulse counts, same
# order) on a fast link: t_p = 100 us, ON = t_p / 2 (the firmware runs it: a 50 us edge grid, its
# limit, SPEC.md Sect. 6; tests/firmware/test_firmware_fast_link.py), and every gap in units of t_p as the paper
# (B = 5 t_p, G = 15 t_p, G_T = 50 t_p), so one symbol and one message take 0.05x the
# paper's time. Generated: protocol/generated/ (`make generate`); firmware: send the link with
# SET_TIMING (1 us resolution, protocol/SPEC.md Sect. 6). Keep in step with paper-90.yaml.
npulse_codebook: 1
name: paper-90-checked-tp100us
description: "The paper's 90 symbols at t_p = 100 us with the checked framing (one check symbol mod 29; issue 14)"
modes: [1, 2, 3]
link:
  pulse_period_us: 100 # t_p
  pulse_on_us: 50 # ON half; OFF half = t_p - ON
  symbol_off_periods: 5         # B = 5 t_p
  message_gap_periods: 15       # G = 15 t_p (SPEC.md: why)
  transmission_gap_periods: 50  # G_T = 50 t_p, between transmissions (groups of R copies)
  redundancy: 3                 # R copies of each message
  leds: 4                       # P
  jitter_tolerance: 0.3         # each edge may move by 0.3 * min(ON, OFF)
  check_modulus: 29             # checked framing (SPEC.md 1, Checked framing): + 1 check symbol of 1..29 pulses
sensors:                        # sensor-type digit of modes 1 and 2
  - {code: 1, name: gyroscope, unit: "rad/s", channels: [x, y, z]}
  - {code: 2, name: accelerometer, unit: "m/s^2", channels: [x, y, z]}
  - {code: 3, name: magnetometer, unit: "uT", channels: [x, y, z]}
  - {code: 4, name: attitude, unit: "rad", channels: [roll, pitch, yaw]}
  - {code: 5, name: battery, unit: "V, A, %", channels: [voltage, current, remaining]}
  - {code: 6, name: altitude, unit: "m, m, m/s", channels: [relative, msl, climb]}
axes: {1: x, 2: y, 3: z}
symbols:
  - {name: LED_1, kind: led_id, pulses: 1}
  - {name: LED_2, kind: led_id, pulses: 2}
  - {name: LED_3, kind: led_id, pulses: 3}
  - {name: LED_4, kind: led_id, pulses: 4}
  - {name: "0", kind: digit, pulses: 5}
  - {name: "1", kind: digit, pulses: 6}
  - {name: "2", kind: digit, pulses: 7}
  - {name: "3", kind: digit, pulses: 8}
  - {name: "4", kind: digit, pulses: 9}
  - {name: "5", kind: digit, pulses: 10}
  - {name: "6", kind: digit, pulses: 11}
  - {name: "7", kind: digit, pulses: 12}
  - {name: "8", kind: digit, pulses: 13}
  - {name: "9", kind: digit, pulses: 14}
  - {name: LOW_BATTERY, kind: message, pulses: 15, text: "Low battery"}
  - {name: COLLISION_WARNING, kind: message, pulses: 16, text: "Collision warning"}
  - {name: TARGET_DETECTED, kind: message, pulses: 17, text: "Target detected"}
  - {name: IMU_FAULT, kind: message, pulses: 18, text: "IMU fault"}
  - {name: TELEMETRY_LINK_LOST, kind: message, pulses: 19, text: "Telemetry link lost"}
  - {name: GPS_LOST, kind: message, pulses: 20, text: "GPS lost"}
  - {name: GPS_FIX_ACQUIRED, kind: message, pulses: 21, text: "GPS fix acquired"}
  - {name: ARMED, kind: message, pulses: 22, text: "Armed"}
  - {name: DISARMED, kind: message, pulses: 23, text: "Disarmed"}
  - {name: TAKING_OFF, kind: message, pulses: 24, text: "Taking off"}
  - {name: LANDING, kind: message, pulses: 25, text: "Landing"}
  - {name: LANDED, kind: message, pulses: 26, text: "Landed"}
  - {name: HOVERING, kind: message, pulses: 27, text: "Hovering"}
  - {name: RETURNING_HOME, kind: message, pulses: 28, text: "Returning home"}
  - {name: MISSION_STARTED, kind: message, pulses: 29, text: "Mission started"}
  - {name: MISSION_COMPLETE, kind: message, pulses: 30, text: "Mission complete"}
  - {name: WAYPOINT_REACHED, kind: message, pulses: 31, text: "Waypoint reached"}
  - {name: CRITICAL_BATTERY, kind: message, pulses: 32, text: "Critical battery"}
  - {name: MOTOR_FAILURE, kind: message, pulses: 33, text: "Motor failure"}
  - {name: HIGH_VIBRATION, kind: message, pulses: 34, text: "High vibration"}
  - {name: STRONG_WIND, kind: message, pulses: 35, text: "Strong wind"}
  - {name: GEOFENCE_BREACH, kind: message, pulses: 36, text: "Geofence breach"}
  - {name: OBSTACLE_AHEAD, kind: message, pulses: 37, text: "Obstacle ahead"}
  - {name: EMERGENCY_LANDING, kind: message, pulses: 38, text: "Emergency landing"}
  - {name: RC_SIGNAL_LOST, kind: message, pulses: 39, text: "RC signal lost"}
  - {name: COMPASS_ERROR, kind: message, pulses: 40, text: "Compass error"}
  - {name: BAROMETER_FAULT, kind: message, pulses: 41, text: "Barometer fault"}
  - {name: ESC_OVERHEAT, kind: message, pulses: 42, text: "ESC overheat"}
  - {name: CAMERA_READY, kind: message, pulses: 43, text: "Camera ready"}
  - {name: RECORDING_STARTED, kind: message, pulses: 44, text: "Recording started"}
  - {name: RECORDING_STOPPED, kind: message, pulses: 45, text: "Recording stopped"}
  - {name: PAYLOAD_RELEASED, kind: message, pulses: 46, text: "Payload released"}
  - {name: PAYLOAD_ATTACHED, kind: message, pulses: 47, text: "Payload attached"}
  - {name: LOITERING, kind: message, pulses: 48, text: "Loitering"}
  - {name: ALTITUDE_HOLD, kind: message, pulses: 49, text: "Altitude hold"}
  - {name: POSITION_HOLD, kind: message, pulses: 50, text: "Position hold"}
  - {name: MANUAL_MODE, kind: message, pulses: 51, text: "Manual mode"}
  - {name: AUTO_MODE, kind: message, pulses: 52, text: "Auto mode"}
  - {name: FAILSAFE_ACTIVE, kind: message, pulses: 53, text: "Failsafe active"}
  - {name: PREFLIGHT_CHECK_OK, kind: message, pulses: 54, text: "Preflight check OK"}
  - {name: PREFLIGHT_CHECK_FAILED, kind: message, pulses: 55, text: "Preflight check failed"}
  - {name: SYSTEM_OK, kind: message, pulses: 56, text: "System OK"}
  - {name: SENSOR_CALIBRATION, kind: message, pulses: 57, text: "Sensor calibration"}
  - {name: LOW_SIGNAL, kind: message, pulses: 58, text: "Low signal"}
  - {name: STORAGE_FULL, kind: message, pulses: 59, text: "Storage full"}
  - {name: AREA_CLEAR, kind: message, pulses: 60, text: "Area clear"}
  - {name: PERSON_DETECTED, kind: message, pulses: 61, text: "Person detected"}
  - {name: REQUEST_LANDING_CLEARANCE, kind: message, pulses: 62, text: "Request landing clearance"}
  - {name: HOLDING_POSITION_FOR_OPERATOR, kind: message, pulses: 63, text: "Holding position for operator"}
  - {name: ABORTING_MISSION, kind: message, pulses: 64, text: "Aborting mission"}
  - {name: A, kind: letter, pulses: 65}
  - {name: B, kind: letter, pulses: 66}
  - {name: C, kind: letter, pulses: 67}
  - {name: D, kind: letter, pulses: 68}
  - {name: E, kind: letter, pulses: 69}
  - {name: F, kind: letter, pulses: 70}
  - {name: G, kind: letter, pulses: 71}
  - {name: H, kind: letter, pulses: 72}
  - {name: I, kind: letter, pulses: 73}
  - {name: J, kind: letter, pulses: 74}
  - {name: K, kind: letter, pulses: 75}
  - {name: L, kind: letter, pulses: 76}
  - {name: M, kind: letter, pulses: 77}
  - {name: N, kind: letter, pulses: 78}
  - {name: O, kind: letter, pulses: 79}
  - {name: P, kind: letter, pulses: 80}
  - {name: Q, kind: letter, pulses: 81}
  - {name: R, kind: letter, pulses: 82}
  - {name: S, kind: letter, pulses: 83}
  - {name: T, kind: letter, pulses: 84}
  - {name: U, kind: letter, pulses: 85}
  - {name: V, kind: letter, pulses: 86}
  - {name: W, kind: letter, pulses: 87}
  - {name: X, kind: letter, pulses: 88}
  - {name: Y, kind: letter, pulses: 89}
  - {name: Z, kind: letter, pulses: 90}
