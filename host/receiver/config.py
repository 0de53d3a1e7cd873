"""Receiver parameters. Times in µs, distances in pixels.

``ReceiverConfig`` is flat (every field can be set by name, ``dataclasses.replace`` works); each
stage of the pipeline reads only its own frozen slice of it — ``cfg.filter``, ``cfg.detect``,
``cfg.track``, ``cfg.pulses``, ``cfg.vote`` — and the values derived from the codebook's link
timing are resolved once, by ``cfg.resolve(link)``, with the rule of each beside it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

from npulse.protocol.codebook import Link as LinkParams


@dataclass(frozen=True)
class FilterConfig:
    """Hot-pixel / refractory filters, and the detection band-pass (host/receiver/filters.py)."""

    refractory_us: int
    highpass_us: int | None
    highpass_min_us: int | None
    neighbour_us: int
    hot_pixel_period_us: int
    hot_pixel_ratio: float
    hot_pixel_min: int
    beta: float
    seed: int


@dataclass(frozen=True)
class DetectConfig:
    """Sliding histogram + a registered detector (host/receiver/detect.py)."""

    detector: str
    detector_weights: str | None
    window_us: int
    bin_px: int
    tau: int
    min_cluster_events: int
    dbscan_eps_px: float
    dbscan_min_samples: int
    max_clusters: int
    max_cluster_radius_px: float | None
    leds: int


@dataclass(frozen=True)
class TrackConfig:
    """Tracking (host/receiver/track.py); every constant of the tracker is here."""

    gate_px: float = 10.0
    timeout_us: int = 10_000_000
    tentative_timeout_us: int = 100_000
    lock_us: int = 250_000
    position_gain: float = 0.6
    velocity_gain: float = 0.3
    kite_gain: float = 1.0
    kite_px: float = 150.0
    kite_agree_px: float = 1.0
    history_every_us: int = 10_000
    merge_px: float = 4.0
    reacquire_after_us: int = 200_000
    follow_max_dt_us: int = 50_000
    correct_max_dt_us: int = 200_000
    hold_dark: bool = False
    body_shift: bool = True  # locked tracks that absorb clusters displaced alike move together (track.py)


@dataclass(frozen=True)
class PulseConfig:
    """Edge extraction per track (host/receiver/pulses.py)."""

    radius_px: float
    radius_max_px: float
    burst_us: int
    burst_min: int
    burst_offset_ratio: float
    burst_offset_min_px: float
    burst_strong_min: int
    guard_us: int | None
    good_pulse_tolerance: float


@dataclass(frozen=True)
class VoteConfig:
    """Copies -> message status, and the vote across LEDs (host/receiver/vote.py)."""

    min_agree: int
    hold_steps: int


# Every receiver time that follows the codebook's link: field -> (rule, its value for a link). The
# factors make the paper's link (t_p 2 ms, t_on 1 ms, B 10 ms, G 30 ms, G_T 100 ms) give the values
# of its Table I (5 ms steps, 20 ms window, 400 µs bursts, ...); a field set by name wins.
# The step (B / 2) is the shortest of them and what the receiver's cost scales with (a fixed cost per
# step: at t_p 100 us, 4000 steps per second of stream). What it has to bound (issue 14): a message is
# emitted at the end of the step after its copy ends (latency + <= 1 step), the detection window must
# hold >= 2 steps (a born track reads back the window's earlier steps), the tentative timeout (G_T)
# and the vote hold are counted in steps, and a LED must move < its disc radius (5 px) within one step;
# edge times are event times, not step times. So anything up to B (2 steps per detection window) keeps
# every bound at the fast links; measured on the UAV at 20 m, t_p 100 us (seed 5001, 0-110 ms): 500 us
# steps decode the same 8 of 8 messages in about half the wall time. B / 2 is kept: it is Table I's
# 5 ms at the paper's link, and a rule that differs there needs Table I re-run (issue 14: docs/results/
# fast-link.md, "Where issue 14 stands", the step-length paragraph).
LINK_RULES = {
    "step_us": ("B / 2", lambda L: L.B // 2),
    "detect_window_us": ("2 B", lambda L: 2 * L.B),
    "neighbour_us": ("t_p", lambda L: L.t_p),
    "track_timeout_us": ("100 G_T", lambda L: 100 * L.G_T),
    "tentative_timeout_us": ("G_T", lambda L: L.G_T),
    "lock_us": ("2.5 G_T", lambda L: int(2.5 * L.G_T)),
    "history_every_us": ("B", lambda L: L.B),
    "reacquire_after_us": ("2 G_T", lambda L: 2 * L.G_T),
    "follow_max_dt_us": ("5 B", lambda L: 5 * L.B),
    "correct_max_dt_us": ("2 G_T", lambda L: 2 * L.G_T),
    "burst_us": ("0.4 t_on", lambda L: max(1, int(0.4 * L.t_on))),
}


@dataclass(frozen=True)
class Resolved:
    """The values derived from the link timing, each by the rule beside it (``ReceiverConfig.resolve``)."""

    link: LinkParams  # the codebook's link, with the config's jitter tolerance when it sets one
    highpass_us: int  # 1.5 x the scheme's shortest interval: min(t_on, t_off), or t_p for ascii
    highpass_min_us: int  # 0.5 x min(t_on, t_off)
    guard_us: int  # 0.3 x min(t_on, t_off)
    good_us: int  # good_pulse_tolerance x t_on
    n_hist: int  # steps in the detection window: max(1, detect_window_us // step_us)
    hold_us: int  # a vote group is closed this long after its last member: hold_steps x step_us
    timing: dict | None = None  # the ``LINK_RULES`` fields as resolved (µs), field -> value


@dataclass(frozen=True)
class ReceiverConfig:
    """Every parameter of ``Receiver``, with the values used for the paper's Table I as defaults.

    Times in µs, distances in pixels (of the sensor: ``width`` x ``height``). A time left None follows
    the codebook's link by the rule in ``LINK_RULES`` (written beside each field; ``resolved(link)``
    fills them in, the ``Receiver`` runs that). Groups: the time grid
    (``step_us``, ``detect_window_us``), the filters (refractory, band-pass ``highpass_*``,
    neighbour, hot pixels, ``beta`` downsampling with ``seed``), detection (``detector`` grid /
    dbscan / pointnet, ``tau``, cluster limits), tracking (gate, timeouts, locking, the rigid-body
    ``kite_*`` rule), edges and decoding (``scheme``). Frozen: use ``dataclasses.replace``.
    """

    width: int = 1280
    height: int = 720
    # time grid: every stage runs once per step; detection uses the last detect_window_us
    step_us: int | None = None  # None: B / 2 (5 ms at the paper's link): a symbol gap spans two steps
    detect_window_us: int | None = None  # None: 2 B (20 ms): ~10 pulses of a symbol in the window
    # filters (Sect. II-B)
    refractory_us: int = 0  # drop an event closer than this to the previous one of its pixel (0 = off)
    highpass_us: int | None = None  # detection: keep an event if its pixel fired the other polarity this
    # recently (None: 1.5 x the scheme's shortest ON/OFF interval: min(t_on, t_off), or t_p for ascii)
    highpass_min_us: int | None = None  # ... and at least this long ago (None: half the shortest interval)
    neighbour_us: int | None = None  # detection: keep an event only if a 3x3 neighbour fired this recently
    # (None: t_p, 2 ms: a neighbour that saw the same pulse)
    hot_pixel_period_us: int = 1_000_000  # hot-pixel census period: a property of the sensor (a hot pixel's
    # rate does not follow the link), not of the link; the ratio test below is what spares a LED's pixels
    hot_pixel_ratio: float = 20.0  # hot: count > ratio * the largest count of its 8 neighbours
    hot_pixel_min: int = 200  # ... and at least this many events in the period
    beta: float = 1.0  # detection keeps each event with probability 1 / beta (random downsampling)
    seed: int = 0
    # detection
    detector: str = "grid"  # grid | dbscan | pointnet (host/receiver/detect.py: the registry)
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
    track_timeout_us: int | None = None  # a track that has shown a good pulse, unseen this long, ends
    # (None: 100 G_T, 10 s)
    tentative_timeout_us: int | None = None  # ... one that has not (clutter so far; None: G_T, 100 ms)
    lock_us: int | None = None  # a track is locked (its LED is transmitting) this long after a good pulse
    # (None: 2.5 G_T, 250 ms: across the gaps inside a transmission and the one after it)
    good_pulse_tolerance: float = 0.25  # a good pulse: rise and fall from bursts, t_on ± this x t_on apart
    velocity_gain: float = 0.3
    position_gain: float = 0.6
    # rigid body: a locked track dark in a step moves by kite_gain x the median motion of the three or more
    # locked tracks within kite_px of it that pulsed (host/receiver/track.py ``Tracker.share``; 0: off)
    kite_gain: float = 1.0
    kite_px: float = 150.0
    # ... only when three or more of those tracks moved with their median: each within kite_agree_px of
    # it over its own update interval (a LED's burst centroid jitters by < 1 px; a blade-following
    # track moves 2-4 px a step along its arc: Tracker.share's docstring, measured at UAV 40 m)
    kite_agree_px: float = 1.0
    history_every_us: int | None = None  # a track's position history: at most one entry per this (None: B)
    merge_px: float = 4.0  # two tracks closer than this are one LED
    # True: a track that has shown a good pulse is its LED's: while not locked (its LED dark) clusters do
    # not move it; it keeps its place, moved only by its LED's own bursts (host/receiver/track.py). Off by
    # default: on the fast link's tuning seeds it changed no message count (Tracker.update's docstring)
    hold_dark: bool = False
    body_shift: bool = True  # locked tracks that absorb clusters displaced alike move together (track.py ``_body_shift``)
    # True: a locked track that has not carried an ok message and whose last good pulse is older than a copy
    # gap (t_off + G + t_on + 4J: its LED is not inside a transmission) absorbs only a cluster within merge_px;
    # a cluster farther is another source and gets a track of its own (track.py ``Tracker.update``; dynamic
    # timing only; False: off, for comparison)
    dark_absorb: bool = True
    body_layout: bool = True  # mode 3: the layout of the last confirmed LED IDs places a LED no track holds (track.py ``_layout``)
    reacquire_after_us: int | None = None  # a track re-found by a cluster after this long unseen jumps to it
    # (None: 2 G_T, 200 ms)
    follow_max_dt_us: int | None = None  # a LED's own bursts update its velocity only across gaps shorter than
    # this (None: 5 B, 50 ms: longer than a message gap G, shorter than a transmission gap G_T)
    correct_max_dt_us: int | None = None  # ... and clusters across gaps shorter than this (None: 2 G_T, 200 ms)
    # pulse extraction
    radius_px: float = 5.0  # pixels around a track whose events are its LED's (at least ...)
    radius_max_px: float = 8.0  # ... and at most: a LED is a few pixels; more only gathers clutter
    burst_us: int | None = None  # events of one polarity within this window form an edge (None: 0.4 t_on,
    # 400 µs; always shorter than t_p - guard_us, so a burst never spans two edges of one level)
    burst_min: int = 2
    # a burst's centroid must lie within max(burst_offset_min_px, burst_offset_ratio x disc radius)
    # of the track's centre (propeller blades sweep the rim of a disc; a LED's burst is centred)
    burst_offset_ratio: float = 0.6
    burst_offset_min_px: float = 2.0
    burst_strong_min: int = 8  # a strong burst (counted anywhere in the disc) has at least this many events
    guard_us: int | None = None  # ignore other-polarity events this soon after an edge (None: 0.3 t_on)
    # per-pixel blade evidence (host/receiver/sweeps.py): a pixel whose level changes twice within half
    # the shortest ON/OFF interval (no LED does) is swept by a blade; its events make no edges while the
    # blade keeps coming back (False: off, for comparison)
    sweep_rule: bool = True
    sweep_repeats: bool = True  # ... and one polarity repeating after a pause is a sweep (not for ascii: sweeps.py)
    # ... a sweep of repeats farther apart than this ends at the pixel's next polarity change (a LED's slow dark
    # tail, sweeps.py); closer ones may be one transition's events split by latency jitter (a blade's pass): the
    # sensor's latency jitter bound, µs (the simulator's jitter_max_us, host/sim/sensor.py)
    sweep_spread_us: int = 300
    # a track not locked passes edges to its decoder only from a good pulse on (host/receiver/darkgate.py;
    # dynamic and fixed timing only: no ASCII pulse lasts t_on):
    # a dark LED's track does not turn clutter edges into pulses (False: off, for comparison)
    dark_gate: bool = True
    # the dark rule (host/receiver/pulses.py, dynamic timing): a rise at a dark after the LED's own last fall (one
    # that ended a good pulse) that the code never makes (not t_off, t_off + B, t_off + G ± 2J, nor a transmission
    # gap) needs a full burst (False: off)
    rise_darks: bool = True
    # decoding: edge jitter bound used by the decoder, a ratio: J = 0.45 x min(t_on, t_off) (None: the codebook's)
    jitter_tolerance: float | None = 0.45
    scheme: str = "dynamic"
    min_agree: int = 2  # a message is "ok" when at least this many of its R copies agree (else incomplete)
    vote_hold_steps: int = 2  # mode 1: a group of messages is voted this many steps after its last member

    def to_dict(self) -> dict:
        return asdict(self)

    # -- the stages' slices ------------------------------------------------------------------
    def _slice(self, cls, **renamed):
        names = {f.name for f in fields(cls)} - set(renamed)
        return cls(**{n: getattr(self, n) for n in names}, **{k: getattr(self, v) for k, v in renamed.items()})

    @property
    def filter(self) -> FilterConfig:
        return self._slice(FilterConfig)

    @property
    def detect(self) -> DetectConfig:
        return self._slice(DetectConfig, window_us="detect_window_us")

    @property
    def track(self) -> TrackConfig:
        return self._slice(TrackConfig, timeout_us="track_timeout_us")

    @property
    def pulses(self) -> PulseConfig:
        return self._slice(PulseConfig)

    @property
    def vote(self) -> VoteConfig:
        return self._slice(VoteConfig, hold_steps="vote_hold_steps")

    def resolved(self, link: LinkParams) -> "ReceiverConfig":
        """This config with every time left None filled in from ``link`` by ``LINK_RULES``."""
        fill = {k: rule(link) for k, (_, rule) in LINK_RULES.items() if getattr(self, k) is None}
        return replace(self, **fill) if fill else self

    def resolve(self, link: LinkParams) -> Resolved:
        """Every derived value, once (the rules: ``Resolved``'s fields and ``LINK_RULES``)."""
        c = self.resolved(link)
        if c.jitter_tolerance is not None:
            link = replace(link, jitter_tolerance=c.jitter_tolerance)
        shortest = min(link.t_on, link.t_off)
        band = link.t_p if c.scheme == "ascii" else shortest
        return Resolved(
            link=link,
            highpass_us=int(1.5 * band) if c.highpass_us is None else c.highpass_us,
            highpass_min_us=int(0.5 * shortest) if c.highpass_min_us is None else c.highpass_min_us,
            guard_us=int(0.3 * shortest) if c.guard_us is None else c.guard_us,
            good_us=int(c.good_pulse_tolerance * link.t_on),
            n_hist=max(1, c.detect_window_us // c.step_us),
            hold_us=c.vote_hold_steps * c.step_us,
            timing={k: getattr(c, k) for k in LINK_RULES},
        )
