"""SAR and MAR exactly as the paper defines them (Sect. III-C), and the ok messages that lie.

SAR = correctly received symbols / transmitted symbols, over every transmitted copy on every LED
(a copy's symbols are compared position by position with what the receiver decoded for that copy).
MAR = correctly received messages / transmitted messages, where a message is what one transmission
sends on one LED (modes 2, 3) or on all LEDs (mode 1: received if decoded correctly from at least
one LED, or by the vote across LEDs), after voting over its R copies — and only when no wrong ok
message came with it (below): a transmission that also produced a lie is not received.
A decoded copy is matched to a transmitted one by LED (the nearest truth LED image position to the
track, within ``gate_px`` and within 0.45 x the smallest LED spacing, so the match is unambiguous)
and start time (within ``t_tol_us``).

Every ``ok`` message is also checked against what was sent *at its time* (its [start_us, end_us]
overlapping a unit's copies on its LED, within ``t_tol_us``; ``unscored`` copies — transmissions
cut by the end of the run — count as sent, but are not scored):

- a LED message attributed to a LED: compared with the units that LED sent at that time;
- a mode-1 vote (``kind='voted'``) or a LED message on a track near no LED: compared with the units
  any LED sent at that time (nobody can tell which LED it belongs to, so it lies about all of them);
- ``phantom_ok``: nothing was sent then (by that LED; by any LED for the second kind);
- ``wrong_ok``: something was sent, but the content differs from every unit sent then; each scored
  unit it was compared with is then not received (MAR).
``spurious_ok`` (older, weaker): ok messages whose content equals nothing sent anywhere in the run.

Several drones (truth copies with ``body``; issue 13): an ok message matches a unit only when it also
names that unit's drone (``Message.drone == TruthCopy.drone``; both None without transmitter IDs),
so a message attributed to the wrong drone is a ``wrong_ok``. A mode-1 vote is compared with the
units of the bodies its tracks belong to at its time (a track belongs to the body of the LED its
per-LED messages overlapping the vote were attributed to: a track may hop between drones over a run);
a vote whose tracks lie on two bodies then mixed them and is a ``wrong_ok`` too. ``per_drone`` scores every body on its own: its units sent and received (MAR), and
``attributed``: units for which an ok message with the unit's content named the right drone.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np


@dataclass(frozen=True)
class TruthCopy:
    led: int
    transmission: int
    copy: int
    start_us: int
    end_us: int
    symbols: tuple[str, ...]
    drone: int | None = None  # the sender's transmitter ID (None: the codebook has none)
    body: int | None = None  # which body sent it (several drones in view; None: one body)


@dataclass
class Score:
    symbols_sent: int = 0
    symbols_ok: int = 0
    messages_sent: int = 0
    messages_ok: int = 0
    spurious_ok: int = 0  # ok messages that match nothing that was sent
    wrong_ok: int = 0  # ok messages whose content differs from what was sent at that time (module doc)
    phantom_ok: int = 0  # ok messages when nothing was sent
    details: list = field(default_factory=list)
    lies: list = field(default_factory=list)  # one dict per wrong or phantom ok message
    per_drone: dict = field(default_factory=dict)  # body -> {drone, messages_sent, messages_ok, attributed}

    @property
    def sar(self) -> float:
        return 100.0 * self.symbols_ok / self.symbols_sent if self.symbols_sent else float("nan")

    @property
    def mar(self) -> float:
        return 100.0 * self.messages_ok / self.messages_sent if self.messages_sent else float("nan")

    def to_dict(self) -> dict:
        return {"SAR": self.sar, "MAR": self.mar, "symbols_sent": self.symbols_sent, "symbols_ok": self.symbols_ok,
                "messages_sent": self.messages_sent, "messages_ok": self.messages_ok,
                "wrong_ok": self.wrong_ok, "phantom_ok": self.phantom_ok, "spurious_ok": self.spurious_ok,
                **({"per_drone": {str(k): v for k, v in sorted(self.per_drone.items())}} if self.per_drone else {})}


def _symbols_correct(sent: Sequence[str], got: Sequence[str | None]) -> int:
    return sum(1 for a, b in zip(sent, got) if a == b)


def _unit_key(c: TruthCopy, modes: dict[int, int]) -> tuple:
    return (c.transmission,) if modes.get(c.transmission) == 1 else (c.transmission, c.led)


def _windows(copies: Sequence[TruthCopy]) -> dict[int, tuple[int, int]]:
    """Per LED: the [first start, last end] of its copies in one unit."""
    w: dict[int, tuple[int, int]] = {}
    for c in copies:
        a, b = w.get(c.led, (c.start_us, c.end_us))
        w[c.led] = (min(a, c.start_us), max(b, c.end_us))
    return w


def score(truth: Sequence[TruthCopy], modes: dict[int, int], messages, led_positions: Callable[[int], np.ndarray],
          gate_px: float = 20.0, t_tol_us: int = 3000, unscored: Sequence[TruthCopy] = ()) -> Score:
    """Score receiver ``messages`` (host.receiver.Message) against the transmitted copies ``truth``;
    ``unscored``: copies that were sent but are not scored (cut transmissions), for wrong/phantom."""
    s = Score()
    led_msgs: dict[int, list] = {}
    led_of: dict[int, int] = {}  # id(message) -> the LED it is attributed to
    for m in messages:
        if m.kind != "led" or m.position is None:
            continue
        # Message.position is the track's position at position_us (the start of its last supporting copy)
        pos = led_positions(m.position_us if m.position_us is not None else m.t_us)
        d = np.hypot(pos[:, 0] - m.position[0], pos[:, 1] - m.position[1])
        led = int(np.argmin(d))
        pair = np.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
        spacing = float(np.min(pair[np.triu_indices(len(pos), 1)])) if len(pos) > 1 else np.inf
        if d[led] <= min(gate_px, 0.45 * spacing):
            led_msgs.setdefault(led, []).append(m)
            led_of[id(m)] = led
    voted = [m for m in messages if m.kind == "voted"]
    # SAR over copies
    for c in truth:
        s.symbols_sent += len(c.symbols)
        best = 0
        for m in led_msgs.get(c.led, []):
            for start, syms in zip(m.copy_starts, m.copy_symbols):
                if abs(start - c.start_us) <= t_tol_us:
                    best = max(best, _symbols_correct(c.symbols, syms))
        s.symbols_ok += best
    # units: what one transmission sends on one LED (modes 2, 3) or on all LEDs (mode 1)
    units: dict[tuple, list[TruthCopy]] = {}
    for c in truth:
        units.setdefault(_unit_key(c, modes), []).append(c)
    sent: list[tuple[tuple | None, tuple, dict[int, tuple[int, int]], int | None, int | None]] = [
        (key, cs[0].symbols, _windows(cs), cs[0].drone, cs[0].body) for key, cs in units.items()]
    cut: dict[tuple, list[TruthCopy]] = {}
    for c in unscored:
        cut.setdefault(_unit_key(c, modes), []).append(c)
    sent += [(None, cs[0].symbols, _windows(cs), cs[0].drone, cs[0].body) for cs in cut.values()]
    body_of_led = {c.led: c.body for c in list(truth) + list(unscored) if c.body is not None}
    track_msgs: dict[int, list] = {}  # track -> its per-LED messages attributed to a LED of a known body
    for m in messages:
        if id(m) in led_of and m.track is not None and led_of[id(m)] in body_of_led:
            track_msgs.setdefault(m.track, []).append(m)

    def bodies_of(m) -> set | None:
        """The bodies a message belongs to (None: unknown, any body). A vote's: the bodies of the
        per-LED messages of its tracks *at the vote's time* (overlapping its span within
        ``t_tol_us``: the messages that were voted), never of the whole run, since a track can hop
        from one drone's LED to the other's when their images pass each other."""
        if not body_of_led:
            return None
        if id(m) in led_of:
            return {body_of_led.get(led_of[id(m)])}
        if m.kind == "voted":
            found = {body_of_led[led_of[id(o)]] for t in m.tracks for o in track_msgs.get(t, ())
                     if o.start_us <= m.end_us + t_tol_us and o.end_us >= m.start_us - t_tol_us}
            return found or None
        return None
    # every ok message against what was sent at its time
    lied: set[tuple] = set()
    for m in messages:
        if m.status != "ok":
            continue
        led = led_of.get(id(m))
        bodies = bodies_of(m)
        if bodies is not None and len(bodies) > 1:  # a vote over the LEDs of two bodies mixed them
            s.wrong_ok += 1
            lied.update(key for key, _, win, _, b in sent if key is not None and b in bodies
                        and any(m.start_us <= t1 + t_tol_us and m.end_us >= t0 - t_tol_us for t0, t1 in win.values()))
            s.lies.append({"lie": "mixed", "t_us": int(m.t_us), "kind": m.kind, "led": led, "symbols": list(m.symbols),
                           "drone": m.drone, "bodies": sorted(bodies)})
            continue
        at_time = []
        for key, want, win, drone, body in sent:
            if bodies is not None and body not in bodies:
                continue
            spans = [win[led]] if led is not None and led in win else ([] if led is not None else list(win.values()))
            if any(m.start_us <= t1 + t_tol_us and m.end_us >= t0 - t_tol_us for t0, t1 in spans):
                at_time.append((key, (drone, want)))
        if not at_time:
            s.phantom_ok += 1
            s.lies.append({"lie": "phantom", "t_us": int(m.t_us), "kind": m.kind, "led": led, "symbols": list(m.symbols)})
        elif not any(want == (m.drone, m.symbols) for _, want in at_time):
            s.wrong_ok += 1
            lied.update(key for key, _ in at_time if key is not None)
            s.lies.append({"lie": "wrong", "t_us": int(m.t_us), "kind": m.kind, "led": led, "symbols": list(m.symbols),
                           "drone": m.drone, "sent": [list(w[1]) for _, w in at_time],
                           "sent_drones": [w[0] for _, w in at_time]})
    # MAR over messages
    matched_ok = set()
    for key, copies in units.items():
        s.messages_sent += 1
        want = copies[0].symbols
        drone, body = copies[0].drone, copies[0].body
        t0, t1 = min(c.start_us for c in copies), max(c.end_us for c in copies)
        leds = {c.led for c in copies}
        ok = False
        for led in leds:
            for m in led_msgs.get(led, []):
                if (m.status == "ok" and m.symbols == want and m.drone == drone
                        and m.start_us <= t1 + t_tol_us and m.end_us >= t0 - t_tol_us):
                    ok = True
                    matched_ok.add(id(m))
        for m in voted:
            mb = bodies_of(m)
            if (m.status == "ok" and m.symbols == want and m.drone == drone and (mb is None or mb == {body})
                    and m.start_us <= t1 + t_tol_us and m.end_us >= t0 - t_tol_us):
                ok = True
                matched_ok.add(id(m))
        received = ok and key not in lied
        s.messages_ok += received
        if body is not None:
            # decoded: an ok message carried this unit's content on its body, naming any drone
            same = [m for led in leds for m in led_msgs.get(led, [])] + [m for m in voted if bodies_of(m) in (None, {body})]
            decoded = any(m.status == "ok" and m.symbols == want and m.start_us <= t1 + t_tol_us
                          and m.end_us >= t0 - t_tol_us for m in same)
            pd = s.per_drone.setdefault(body, {"drone": drone, "messages_sent": 0, "messages_ok": 0, "decoded": 0,
                                               "attributed": 0})
            pd["messages_sent"] += 1
            pd["messages_ok"] += received
            pd["decoded"] += decoded or ok
            pd["attributed"] += ok
        s.details.append({"unit": list(key), "symbols": list(want), "ok": received, "decoded": ok,
                          "wrong_ok_with_it": key in lied})
    for m in messages:
        if m.status == "ok" and id(m) not in matched_ok:
            if not any(m.symbols == cs[0].symbols for cs in units.values()):
                s.spurious_ok += 1
    return s
