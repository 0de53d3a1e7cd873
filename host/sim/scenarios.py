"""The scenario library: named, deterministic-by-seed setups mirroring the paper's Table I.

| scenario | paper (Sect. III, Table I) |
|---|---|
| ``indoor-dark`` | controlled, indoor, lights off: lab panel (12 x 11 cm), 5 mm lens |
| ``indoor-lamps`` | controlled, indoor, lights on (mains lamps, 100 Hz flicker) |
| ``outdoor-d2`` .. ``outdoor-d15`` | controlled, outdoor, panel at d = 2..15 m in 0.5 m steps, daylight |
| ``uav-mode1/2/3`` | real-life: DJI M600-like hexarotor at 15-30 m, kite 56 x 30 cm, 16 mm lens, overcast |
| ``uav-mode2-ascii`` | the ablation: mode 2 with the ASCII baseline scheme |
| ``bench-dense`` | not in the paper: a fully textured flickering scene (>= 10 Mev/s) for throughput tests |
| ``uav-two-drones`` | not in the paper: two kite drones 1.5-10 m apart, own IDs and schedules (host/sim/fleet.py) |

Message schedule (the paper's online and offline schemes): an online reading in the scenario's
mode every ``online_period_s`` (3 s) from ``first_s``, each sent R = 3 times by the timeline, with
seeded random sensor values; the offline predefined messages are interleaved half a period later
(mode 1: one message on all LEDs; mode 2: four messages at once, one per LED). Mode 3 sends the LED
IDs in both slots. Transmissions that start before the end of the simulation are kept (the last
may be cut; the ground truth marks it ``complete: false``), so a longer run extends a shorter one.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from .airframe import Airframe, Mount
from .errors import UnknownScenarioError
from .optics import PSF

PAPER_OFFLINE = ("Low battery", "Collision warning", "Target detected", "Returning home",
                 "Mission complete")


@dataclass(frozen=True)
class Lighting:
    kind: str  # dark | lamps | daylight | overcast
    mean_cd: float  # mean background luminance (cd/m^2)
    texture_sigma: float = 0.0  # log-normal texture (0: uniform)
    flicker_hz: float = 0.0
    flicker_depth: float = 0.0  # lamp modulation depth m
    flicker_share: tuple[float, float] = (1.0, 1.0)  # range of the lamps' share of a pixel's light
    shot_scale: float = 1.0  # multiplies the sensor's shot-noise rate

    def to_dict(self) -> dict:
        return asdict(self)


DARK = Lighting("dark", 1.0, 0.8, shot_scale=1.0)
LAMPS = Lighting("lamps", 40.0, 0.8, 100.0, 0.097, (0.2, 1.0), 1.5)
DAYLIGHT = Lighting("daylight", 2000.0, 0.8, shot_scale=3.0)
OVERCAST = Lighting("overcast", 4000.0, 0.0, shot_scale=6.0)
DENSE = Lighting("lamps", 60.0, 1.0, 100.0, 0.096, (0.6, 1.0), 1.5)


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    rig: str  # "panel" | "uav"
    lens_mm: float
    lighting: Lighting
    mode: int = 1
    scheme: str = "dynamic"
    duration_s: float = 16.0
    distance_m: float = 2.5  # panel
    altitude_m: tuple[float, float] = (15.0, 30.0)  # uav: drawn uniformly per seed
    led_cd: float = 35.0  # Cree XP-E2 white at ~350 mA: ~110 lm, Lambertian -> ~35 cd on axis
    k1: float = -0.05
    k2: float = 0.0
    f_number: float = 1.4
    psf: PSF = field(default_factory=PSF)
    sensor: tuple[tuple[str, float], ...] = ()  # SensorParams overrides
    online_period_s: float = 3.0
    first_s: float = 0.2
    offline: tuple[str, ...] = PAPER_OFFLINE
    props: bool = False
    blade_contrast: float = 0.05  # blade/sky luminance: rho_blade 0.25 x ground albedo 0.2
    motion_step_us: int = 500
    drift_m: float = 0.5
    yaw_rate_dps: float = 6.0
    vib_mm: float = 1.0
    vib_deg: float = 0.3
    # issue 12, the hard geometry: a dark airframe with LED mounts (None: the kite under the body)
    frame: Airframe | None = None
    sensor_preset: str | None = None  # the scenario's default bias preset (presets.py; --sensor-preset wins)
    drones: int = 1  # bodies in view (> 1: host/sim/fleet.py)
    separation_m: tuple[float, float] = (1.5, 10.0)  # drones > 1: distance of the bodies, drawn per seed

    def to_dict(self) -> dict:
        d = asdict(self)
        d["sensor"] = dict(self.sensor)
        return d


def _panel(name, desc, lighting, distance_m=2.5, **kw) -> Scenario:
    return Scenario(name, desc, "panel", 5.0, lighting, distance_m=distance_m, k1=-0.08, k2=0.01, **kw)


INDOOR_LED_CD = 3.5  # indoors the panel LEDs run at ~1/10 of the outdoor current


# Outdoors on the UAV the biases are tuned against spurious events (the paper's "bias tuning"):
# higher contrast thresholds and a long refractory period.
UAV_SENSOR = (("theta_on", 0.4), ("theta_off", 0.4), ("refractory_us", 300.0))


def _uav(name, desc, mode, scheme="dynamic") -> Scenario:
    # 9 s: three online readings (0.2, 3.2, 6.2 s) and three offline messages, all complete; the
    # propellers make 6-25 Mev/s (altitude 30..15 m), so files grow fast
    return Scenario(name, desc, "uav", 16.0, OVERCAST, mode=mode, scheme=scheme, k1=-0.02,
                    props=True, sensor=UAV_SENSOR, duration_s=9.0)


def _build() -> dict[str, Scenario]:
    out: dict[str, Scenario] = {}

    def add(s: Scenario) -> None:
        out[s.name] = s

    add(_panel("indoor-dark", "lab panel at 2.5 m indoors, lights off (Table I: lights off); mode 1",
               DARK, led_cd=INDOOR_LED_CD))
    add(_panel("indoor-lamps", "lab panel at 2.5 m indoors under mains lamps (100 Hz flicker); mode 1",
               LAMPS, led_cd=INDOOR_LED_CD))
    for i in range(27):
        d = 2.0 + 0.5 * i
        tag = f"{d:g}"
        add(_panel(f"outdoor-d{tag}", f"lab panel outdoors in daylight at d = {tag} m, 5 mm lens; mode 1",
                   DAYLIGHT, distance_m=d, sensor=(("theta_on", 0.3), ("theta_off", 0.3))))
    add(_uav("uav-mode1", "hexarotor at 15-30 m, kite LEDs, 16 mm lens, overcast; mode 1 (same message on all LEDs)", 1))
    add(_uav("uav-mode2", "as uav-mode1; mode 2 (x, y, z on LEDs 1-3, sensor type on LED 4)", 2))
    add(_uav("uav-mode3", "as uav-mode1; mode 3 (LED IDs, for pose estimation)", 3))
    add(_uav("uav-mode2-ascii", "as uav-mode2 with the ASCII baseline scheme (the paper's ablation)", 2,
             scheme="ascii"))
    # two drones (issue 13): mode 1, both transmitting at once, no propeller events (the bodies,
    # IDs and the vote per body are what it tests; near-props scenes are elsewhere)
    add(replace(_uav("uav-two-drones", "two hexarotors 1.5-10 m apart at 15-40 m, kite LEDs, own transmitter "
                     "IDs and independent schedules; mode 1, overcast, no propeller events", 1),
                props=False, drones=2))
    add(replace(_panel("bench-dense", "fully textured scene under strongly flickering lamps, >= 10 Mev/s "
                       "(receiver throughput benchmark); panel at 2.5 m, mode 1", DENSE),
                duration_s=4.0, sensor=(("theta_on", 0.2), ("theta_off", 0.2), ("theta_sigma", 0.03))))
    return out


SCENARIOS: dict[str, Scenario] = _build()


# -- issue 12: the hard geometry (LEDs on a dark airframe, blade tips at the LEDs) -------------------

# The centre frame's rim LEDs sit in hoods (18 mm deep, an opening as wide as the emitter, 1.5 mm): whole
# when seen straight from below, partly hidden at the tilts and offsets of a hover (airframe.py).
_HOOD = {"recess_m": 0.018, "aperture_m": 0.0015}
# Near props: LEDs 1 and 3 on brackets beside arms 0 and 3 (22 mm off the axis: clear of the 30 mm arm,
# which would hide the nearest tips), 11 mm nearer the centre than the blade-tip circle. At 18-23 m
# (1 px = 5.5-7 mm) the visible tips pass 1-3 px beside them: 1.06-2.81 px over seeds 1000-1011, every
# 20 ms (tilt and perspective move it, so the rotor plane sits only 3 cm above the arms and the LEDs
# 1 cm under them: a low motor). LEDs 2 and 4 on the rim of the centre frame, ~22 px from the tips.
NEAR_PROPS_MOUNTS = (Mount("arm", 0, gap_m=0.011, side_m=0.022), Mount("edge", angle_deg=120.0, **_HOOD),
                     Mount("arm", 3, gap_m=0.011, side_m=0.022), Mount("edge", angle_deg=0.0, **_HOOD))
NEAR_PROPS_FRAME = Airframe(NEAR_PROPS_MOUNTS, rotor_z_m=-0.03, led_dz_m=0.01)
# Body: LEDs 1 and 3 on the rim (hooded), 2 and 4 under arms 1 and 4 near the centre frame, 0.10 m
# inside the tip radius (>= 13 px at 15-25 m).
BODY_MOUNTS = (Mount("edge", angle_deg=0.0, **_HOOD), Mount("arm", 1, gap_m=0.10),
               Mount("edge", angle_deg=180.0, **_HOOD), Mount("arm", 4, gap_m=0.10))


def _hard(name, desc, mode, frame, altitude_m, sensor=UAV_SENSOR, preset=None) -> Scenario:
    # 6 s: two online readings (0.2, 3.2 s) and two offline messages (mode 3: four ID transmissions)
    return replace(_uav(name, desc, mode), frame=frame, altitude_m=altitude_m, sensor=sensor,
                   sensor_preset=preset, duration_s=6.0)


def _hard_scenarios() -> dict[str, Scenario]:
    out = {}
    for m in (1, 2, 3):
        out[f"uav-mode{m}-near-props"] = _hard(
            f"uav-mode{m}-near-props", f"hexarotor at 18-23 m with a dark frame; LEDs under two arms with the "
            f"blade tips 1-3 px away and on the frame's rim; randomised sensor; mode {m}", m,
            NEAR_PROPS_FRAME, (18.0, 23.0), preset="random")
    out["uav-mode2-body"] = _hard(
        "uav-mode2-body", "hexarotor at 15-25 m with a dark frame and arms (occluding, edges moving with "
        "vibration and yaw); LEDs on the rim (hooded) and under the arms, blade tips >= 10 px away; mode 2", 2,
        Airframe(BODY_MOUNTS), (15.0, 25.0))
    return out


SCENARIOS.update(_hard_scenarios())


def get_scenario(name_or_scenario) -> Scenario:
    if isinstance(name_or_scenario, Scenario):
        return name_or_scenario
    s = SCENARIOS.get(str(name_or_scenario))
    if s is None:
        raise UnknownScenarioError(str(name_or_scenario), list(SCENARIOS))
    return s


def list_scenarios() -> list[tuple[str, str]]:
    return [(s.name, s.description) for s in SCENARIOS.values()]


# -- the message schedule -------------------------------------------------------------------


def _reading(cb, sensor_name: str, rng: np.random.Generator, altitude: float) -> dict[str, float]:
    """Plausible x, y, z readings of a sensor (the codebook's channel order)."""
    n = rng.normal
    if sensor_name == "gyroscope":
        v = n(0, 0.3, 3)
    elif sensor_name == "accelerometer":
        v = np.array([n(0, 0.5), n(0, 0.5), 9.81 + n(0, 0.3)])
    elif sensor_name == "magnetometer":
        v = np.array([20.0, -5.0, 40.0]) + n(0, 5, 3)
    elif sensor_name == "attitude":
        v = np.array([n(0, 0.05), n(0, 0.05), rng.uniform(-math.pi, math.pi)])
    elif sensor_name == "battery":
        v = np.array([rng.uniform(22.0, 25.2), rng.uniform(8.0, 25.0), rng.uniform(20.0, 100.0)])
    elif sensor_name == "altitude":
        v = np.array([altitude + n(0, 0.3), 200.0 + altitude + n(0, 0.3), n(0, 0.3)])
    else:
        v = n(0, 1.0, 3)
    return dict(zip(("x", "y", "z"), (float(x) for x in v)))


def schedule(scn: Scenario, cb, rng: np.random.Generator, duration_us: int, altitude: float = 0.0) -> list:
    """Transmissions (with requested start times) that start before ``duration_us``."""
    from npulse.protocol import messages

    out = []
    period = int(round(scn.online_period_s * 1e6))
    first = int(round(scn.first_s * 1e6))
    sensors = [s for s in cb.sensors]
    k = 0
    off_i = 0
    while True:
        t_on = first + k * period
        if t_on >= duration_us:
            break
        sensor = sensors[int(rng.integers(len(sensors)))]
        vals = _reading(cb, sensor.name, rng, altitude)
        if scn.mode == 1:
            axis = ("x", "y", "z")[int(rng.integers(3))]
            out.append(messages.mode1_value(cb, sensor.code, axis, vals[axis], saturate=True, start_us=t_on))
        elif scn.mode == 2:
            out.append(messages.mode2_values(cb, sensor.code, vals, saturate=True, start_us=t_on))
        else:
            out.append(messages.mode3_ids(cb, start_us=t_on))
        t_off = t_on + period // 2
        if t_off < duration_us:
            if scn.mode == 3:
                out.append(messages.mode3_ids(cb, start_us=t_off))
            elif off_i < len(scn.offline):
                if scn.mode == 1:
                    out.append(messages.offline(cb, [scn.offline[off_i]], mode=1, start_us=t_off))
                    off_i += 1
                else:
                    texts = [scn.offline[(off_i + j) % len(scn.offline)] for j in range(4)]
                    out.append(messages.offline(cb, texts, mode=2, start_us=t_off))
                    off_i += 1
        k += 1
    return out
