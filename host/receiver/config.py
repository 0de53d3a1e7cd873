"""Receiver parameters. Times in µs, distances in pixels."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field


@dataclass(frozen=True)
class ReceiverConfig:
    """Every parameter of ``Receiver``, with the values used for the paper's Table I as defaults.

    Times in µs, distances in pixels (of the sensor: ``width`` x ``height``). Groups: the time grid
    (``step_us``, ``detect_window_us``), the filters (refractory, band-pass ``highpass_*``,
    neighbour, hot pixels, ``beta`` downsampling with ``seed``), detection (``detector`` grid /
    dbscan / pointnet, ``tau``, cluster limits), tracking (gate, timeouts, locking, the rigid-body
    ``kite_*`` rule), edges and decoding (``scheme``). Frozen: use ``dataclasses.replace``.
    """

    width: int = 1280
    height: int = 720
    # time grid: every stage runs once per step; detection uses the last detect_window_us
    step_us: int = 5_000
    detect_window_us: int = 20_000
    # filters (Sect. II-B)
    refractory_us: int = 0  # drop an event closer than this to the previous one of its pixel (0 = off)
    highpass_us: int | None = None  # detection: keep an event if its pixel fired the other polarity this
    # recently (None: 1.5 x the scheme's shortest ON/OFF interval: min(t_on, t_off), or t_p for ascii)
    highpass_min_us: int | None = None  # ... and at least this long ago (None: half the shortest interval)
    neighbour_us: int = 2_000  # detection: keep an event only if a 3x3 neighbour fired this recently
    hot_pixel_period_us: int = 1_000_000  # hot-pixel census period
    hot_pixel_ratio: float = 20.0  # hot: count > ratio * the largest count of its 8 neighbours
    hot_pixel_min: int = 200  # ... and at least this many events in the period
    beta: float = 1.0  # detection keeps each event with probability 1 / beta (random downsampling)
    seed: int = 0
    # detection
    detector: str = "grid"  # grid | dbscan | pointnet
    detector_weights: str | None = None  # pointnet: weights file (None: the committed model)
    bin_px: int = 2  # histogram cell size for the grid detector
    tau: int = 3  # histogram threshold (events per cell in the detection window)
    min_cluster_events: int = 8
    dbscan_eps_px: float = 3.0
    dbscan_min_samples: int = 3
    max_clusters: int = 12
    max_cluster_radius_px: float | None = 8.0  # larger clusters (RMS radius) are not LEDs (rotor hubs; None: no limit)
    leds: int = 4  # P: more clusters than this is reported as a warning
    # tracking
    gate_px: float = 10.0  # association gate: a LED moves < 1 px per step; farther is another source
    track_timeout_us: int = 10_000_000  # a track that has shown a good pulse, unseen this long, ends
    tentative_timeout_us: int = 100_000  # ... one that has not (clutter so far)
    lock_us: int = 250_000  # a track is locked (its LED is transmitting) this long after a good pulse
    good_pulse_tolerance: float = 0.25  # a good pulse: rise and fall from bursts, t_on ± this x t_on apart
    velocity_gain: float = 0.3
    position_gain: float = 0.6
    # rigid body: a locked track dark in a step takes kite_gain x the alpha-beta update of the locked
    # tracks within kite_px of it that pulsed (host/receiver/track.py; 0: off)
    kite_gain: float = 1.0
    kite_px: float = 150.0
    # pulse extraction
    radius_px: float = 5.0  # pixels around a track whose events are its LED's (at least ...)
    radius_max_px: float = 8.0  # ... and at most: a LED is a few pixels; more only gathers clutter
    burst_us: int = 400  # events of one polarity within this window form an edge
    burst_min: int = 2
    # a burst's centroid must lie within max(burst_offset_min_px, burst_offset_ratio x disc radius)
    # of the track's centre (propeller blades sweep the rim of a disc; a LED's burst is centred)
    burst_offset_ratio: float = 0.6
    burst_offset_min_px: float = 2.0
    burst_strong_min: int = 8  # a strong burst (counted anywhere in the disc) has at least this many events
    guard_us: int | None = None  # ignore other-polarity events this soon after an edge (None: 0.3 t_on)
    # decoding: edge jitter bound used by the decoder (None: the codebook's)
    jitter_tolerance: float | None = 0.45
    scheme: str = "dynamic"
    min_agree: int = 2  # a message is "ok" when at least this many of its R copies agree (else incomplete)

    def to_dict(self) -> dict:
        return asdict(self)
