"""Reference decoder: per-LED edge times -> symbols -> copies -> voted messages (SPEC.md, Sect. 5).

Every dark interval (falling -> next rising edge) is classified at the midpoints between the
nominal classes t_off (inside a symbol), t_off + B (between symbols), t_off + G (between copies)
and t_off + G_T (between transmissions), then checked against the jitter bound: every interval
within ±2J of nominal, J = jitter_tolerance * min(t_on, t_off). A violation makes the copy
``invalid`` (never a silently wrong ``ok``); a stream cut inside a message gives ``incomplete``.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from . import auth as _auth
from . import check, droneid
from .codebook import Codebook
from .errors import DecodeArgumentError
from .messages import Content, interpret
from .schemes import effective

OK, INCOMPLETE, INVALID = "ok", "incomplete", "invalid"


@dataclass(frozen=True)
class DecodedCopy:
    led: int
    group: int  # transmission group on this LED (copies closer than the G_T threshold)
    start_us: int
    end_us: int
    counts: tuple[int, ...]  # pulses per symbol as received (checked framing: the check symbol last)
    symbols: tuple[str | None, ...]
    status: str
    reason: str | None = None
    counter: int | None = None  # authenticated framing: the message counter of a copy whose tag matched
    drone: int | None = None  # the transmitter ID of the copy's header (link.drone_ids; None: none or bad)
    # per symbol: whether the timing vouches for it (every ON and dark interval of the symbol and the
    # gaps on both sides in band, its count a symbol's; SPEC.md Sect. 5, "What a copy vouches for").
    # None: all symbols when the copy is ok, none otherwise (the checked, ID and authenticated framings)
    sound: tuple[bool, ...] | None = None

    def vouched(self) -> tuple[bool, ...]:
        """Per symbol: whether this copy's timing vouches for it (``sound``, or the copy's status)."""
        if self.sound is not None and len(self.sound) == len(self.symbols):
            return self.sound
        return (self.status == OK,) * len(self.symbols)


@dataclass(frozen=True)
class DecodedMessage:
    """One voted message: what the R copies (and, for mode 1, the LEDs) agree on."""

    leds: tuple[int, ...]
    start_us: int
    end_us: int
    symbols: tuple[str | None, ...]
    content: Content
    status: str
    copies: int
    agree: int
    reason: str | None = None
    vote: str = "sequence"  # sequence | positional | none
    counter: int | None = None  # authenticated framing: the counter of the ok copies (protocol/auth.py)
    drone: int | None = None  # the transmitter ID the voted copies carry (link.drone_ids; None: none)

    @property
    def led(self) -> int | None:
        return self.leds[0] if len(self.leds) == 1 else None


@dataclass
class DecodeResult:
    copies: list[DecodedCopy] = field(default_factory=list)
    messages: list[DecodedMessage] = field(default_factory=list)


@dataclass(frozen=True)
class _Bands:
    t_on: int
    t_off: int
    B: int
    G: int
    G_T: int
    j2: int  # 2J: the allowed deviation of any interval

    @classmethod
    def of(cls, cb: Codebook) -> "_Bands":
        L = cb.link
        return cls(L.t_on, L.t_off, L.B, L.G, L.G_T, 2 * L.jitter_us)

    @property
    def nominal_dark(self) -> np.ndarray:
        return np.array([self.t_off, self.t_off + self.B, self.t_off + self.G, self.t_off + self.G_T])

    @property
    def thresholds(self) -> np.ndarray:
        n = self.nominal_dark
        return (n[:-1] + n[1:]) / 2


def decode_edges(cb: Codebook, edges: Sequence[np.ndarray], scheme: str = "dynamic",
                 end_us: int | None = None, start_us: int | None = None,
                 start_is_edge: bool = False, auth=None, replay=None, min_agree: int = 2) -> DecodeResult:
    """Decode every LED's edges.

    ``min_agree``: a message is ``ok`` only when at least min(min_agree, R) of its copies agree
    (``vote_copies``); one with fewer is ``incomplete``. The default 2 never reports a single copy
    as a message; ``min_agree=1`` asks explicitly for single-copy acceptance (a caller that applies
    its own rule, like the streaming receiver).

    ``auth``: an ``auth.Verifier`` (its key) for a codebook with ``link.auth``; without one such a
    codebook's copies are ``unauthenticated``. ``replay``: the ``auth.ReplayGuard`` whose state
    carries over between calls (None: a fresh one for this call); an ok message whose counter it has
    accepted before becomes ``replayed``.

    ``end_us`` is where observation stopped, ``start_us`` where it began (None: the stream is
    taken to begin and end in a long enough dark). A first copy with less than the symbol-gap band
    of dark after ``start_us`` may have lost its beginning and is ``incomplete`` (SPEC.md, Sect. 5).
    ``start_is_edge``: ``start_us`` is the last edge seen before these edges (a streaming receiver's
    previous copy), so the leading dark is known exactly and must fit a copy-boundary class, else
    the first copy is ``invalid``.
    """
    ecb, timing = effective(cb, scheme)
    result = DecodeResult()
    for led, e in enumerate(edges):
        e = np.asarray(e, dtype=np.int64)
        if timing == "dynamic":
            copies = _dynamic_copies(ecb, led, e, end_us)
        elif timing == "fixed":
            copies = _framed_copies(ecb, led, e, end_us, ascii_mode=False)
        elif ecb.link.check_modulus is not None or ecb.link.drone_ids is not None:
            copies = [DecodedCopy(led, 0, int(e[0]), int(e[-1]), (), (), INVALID,
                                  "the ASCII baseline carries no check symbol (checked codebook)")] if e.size else []
        else:
            copies = _framed_copies(ecb, led, e, end_us, ascii_mode=True)
        if start_us is not None and copies and e.size:
            copies[0] = _leading_dark(ecb, copies[0], int(e[0]) - int(start_us), start_is_edge)
        if ecb.link.auth is not None:  # strip and verify the counter and tag symbols (protocol/auth.py)
            verifier = auth if auth is not None else _auth.Verifier(None)
            if verifier.fingerprint is None:  # the tag covers the codebook's own fingerprint
                verifier = replace(verifier, fingerprint=cb.fingerprint)
            copies = [verifier.copy(ecb, c) for c in copies]
        result.copies.extend(copies)
        result.messages.extend(vote_copies(ecb, copies, min_agree))
    result.messages.sort(key=lambda m: (m.start_us, m.leds))
    if ecb.link.auth is not None:  # anti-replay, in time order (protocol/auth.py ReplayGuard)
        guard = replay if replay is not None else _auth.ReplayGuard.for_codebook(ecb)
        result.messages = [guard.message(m) for m in result.messages]
    return result


def _leading_dark(cb: Codebook, first: DecodedCopy, dark: int, exact: bool = False) -> DecodedCopy:
    """Bounded gaps at the stream start: the observed dark must exceed the symbol-gap band; a dark
    known ``exact``ly (from a previous edge) must fit the message gap or the transmission gap."""
    bands = _Bands.of(cb)
    if exact:
        fits = abs(dark - (bands.t_off + bands.G)) <= bands.j2 or dark >= bands.t_off + bands.G_T - bands.j2
        if fits:
            return first
        why = f"gap {dark} µs before the copy at {first.start_us} µs fits no copy-boundary class"
        return replace(first, status=INVALID, reason="; ".join(r for r in (first.reason, why) if r),
                       sound=_unsound_first(first))
    limit = bands.t_off + bands.B + bands.j2
    if dark > limit or first.status == INVALID:
        return first
    why = f"only {dark} µs of dark observed before the first copy (needs > {limit} µs): its start may be lost"
    return replace(first, status=INCOMPLETE, reason="; ".join(r for r in (first.reason, why) if r),
                   sound=_unsound_first(first))


def _unsound_first(c: DecodedCopy) -> tuple[bool, ...] | None:
    """``c.sound`` with its first symbol no longer vouched for (the dark before it is unknown or bad)."""
    return (False,) + c.sound[1:] if c.sound else c.sound


def _checked(cb: Codebook, counts: list[int], reasons: list[str]) -> list[int]:
    """The data counts of a copy; with the checked framing, strips and verifies the check symbol."""
    rule = check.rule_of(cb)
    if rule is None:
        return counts
    why = rule.verify(counts)
    if why:
        reasons.append(why)
    return counts[:-1] if len(counts) >= 2 else counts


# -- dynamic N-pulse ---------------------------------------------------------------------------


def _dynamic_copies(cb: Codebook, led: int, e: np.ndarray, end_us: int | None) -> list[DecodedCopy]:
    bands = _Bands.of(cb)
    if e.size == 0:
        return []
    if np.any(np.diff(e) <= 0):
        bad = int(np.flatnonzero(np.diff(e) <= 0)[0])
        return [DecodedCopy(led, 0, int(e[0]), int(e[-1]), (), (), INVALID,
                            f"edge times not increasing at edge {bad + 1} ({int(e[bad + 1])} µs)")]
    rises, falls = e[0::2], e[1::2]
    n = rises.size
    open_end = falls.size < n  # the stream ends while the LED is ON
    on = falls - rises[: falls.size]
    dark = rises[1:] - falls[: n - 1]
    cls = np.digitize(dark, bands.thresholds)
    nominal = bands.nominal_dark[cls]
    dark_bad = np.where(cls == 3, dark < nominal - bands.j2, np.abs(dark - nominal) > bands.j2)
    on_bad = np.abs(on - bands.t_on) > bands.j2

    plain = _plain(cb)
    cuts = np.flatnonzero(cls >= 2) + 1  # first pulse index of each new copy
    starts = np.concatenate(([0], cuts))
    stops = np.concatenate((cuts, [n]))
    group = np.concatenate(([0], np.cumsum(cls[cuts - 1] == 3))) if cuts.size else np.zeros(1, dtype=int)
    copies = []
    for ci, (a, b) in enumerate(zip(starts.tolist(), stops.tolist())):
        reasons = []
        inner = cls[a:b - 1]
        sym_cuts = np.flatnonzero(inner == 1) + 1
        counts = np.diff(np.concatenate(([0], sym_cuts, [b - a]))).tolist()
        bad_on = np.flatnonzero(on_bad[a:min(b, on.size)])
        if bad_on.size:
            k = a + int(bad_on[0])
            reasons.append(f"ON interval {int(on[k])} µs at {int(rises[k])} µs outside {bands.t_on}±{bands.j2}")
        bad_dark = np.flatnonzero(dark_bad[a:b - 1])
        if bad_dark.size:
            k = a + int(bad_dark[0])
            reasons.append(f"dark interval {int(dark[k])} µs at {int(falls[k])} µs outside its class band")
        for k in (a - 1, b - 1):  # the copy's leading and trailing boundary gaps
            if 0 <= k < dark.size and dark_bad[k]:
                reasons.append(f"gap {int(dark[k])} µs at {int(falls[k])} µs between copies outside its band")
        data = _checked(cb, counts, reasons)
        drone, data = droneid.split_header(cb.link, data, reasons)
        drone = None if reasons else drone  # an ID the check or the timing did not confirm is no ID
        symbols = tuple(cb.by_pulses[c].name if c in cb.by_pulses else None for c in data)
        if None in symbols:
            unknown = sorted({c for c, s in zip(data, symbols) if s is None})
            reasons.append(f"no symbol has {unknown} pulses")
        last_fall = int(falls[b - 1]) if b - 1 < falls.size else None
        end = (last_fall - bands.t_on + cb.link.t_p) if last_fall is not None else int(rises[b - 1]) + cb.link.t_p
        status = INVALID if reasons else OK
        open_tail = False
        if ci == len(starts) - 1:
            if open_end:
                status, reasons, open_tail = INCOMPLETE, reasons + ["stream ends while the LED is ON"], True
            elif end_us is not None and end_us - last_fall < bands.t_off + bands.G - bands.j2:
                status, reasons, open_tail = INCOMPLETE, reasons + ["stream ends before the message gap"], True
        sound = None
        if plain:  # the paper's framing: which symbols the timing vouches for (positional voting)
            sound = _dynamic_sound(a, counts, symbols, on_bad, dark_bad, open_tail)
        copies.append(DecodedCopy(led, int(group[ci]), int(rises[a]), end, tuple(counts), symbols, status,
                                  "; ".join(reasons) or None, drone=drone, sound=sound))
    return copies


def _plain(cb: Codebook) -> bool:
    """The paper's framing: no check, transmitter-ID or authentication symbols (a copy's symbols are
    its counts one to one, and positional voting is on)."""
    L = cb.link
    return L.check_modulus is None and L.drone_ids is None and L.auth is None


def _dynamic_sound(a: int, counts: list[int], symbols: tuple, on_bad: np.ndarray, dark_bad: np.ndarray,
                   open_tail: bool) -> tuple[bool, ...]:
    """Per symbol of the copy whose first pulse is pulse ``a``: every ON interval of its pulses,
    every dark inside it and the dark before and after it lie in their bands, and its count names a
    symbol. A gained or lost pulse always moves one of those intervals out of its band (one t_p >
    2J), so a symbol next to a timing fault is never vouched for. ``open_tail``: the stream ends in
    or just after the copy, so its last symbol may not be over."""
    out = []
    p0 = a
    for j, (n, name) in enumerate(zip(counts, symbols)):
        p1 = p0 + n
        ok = name is not None and p1 <= on_bad.size and not on_bad[p0:p1].any()
        ok = ok and not dark_bad[max(p0 - 1, 0):min(p1, dark_bad.size)].any()  # darks p0-1 .. p1-1
        if j == len(counts) - 1 and open_tail:
            ok = False
        out.append(bool(ok))
        p0 = p1
    return tuple(out)


# -- fixed N-pulse and ASCII (frame-timed) ----------------------------------------------------------


def _framed_copies(cb: Codebook, led: int, e: np.ndarray, end_us: int | None, ascii_mode: bool) -> list[DecodedCopy]:
    """Frame-timed decoding from each copy's first rising edge (fixed: N t_p frames; ascii: 9 t_p)."""
    bands = _Bands.of(cb)
    L = cb.link
    if e.size == 0:
        return []
    if np.any(np.diff(e) <= 0):
        return [DecodedCopy(led, 0, int(e[0]), int(e[-1]), (), (), INVALID, "edge times not increasing")]
    frame = 9 * L.t_p if ascii_mode else cb.frame_periods * L.t_p
    rises = e[0::2]
    stream_end = int(e[-1]) if end_us is None else int(end_us)
    open_end = e.size % 2 == 1
    copies: list[DecodedCopy] = []
    group = 0
    i = 0
    carried: list[str] = []  # a bad gap before this copy makes it invalid too
    while i < rises.size:
        start = int(rises[i])
        counts: list[int] = []
        chars: list[str] = []
        reasons: list[str] = carried
        frame_sound: list[bool] = []  # per frame: its pulses on their slots (and, below, the gaps beside it)
        first_bad = bool(carried)  # the gap before this copy was out of its band
        carried = []
        k = 0
        while True:
            f = start + k * frame
            # a frame owns the rising edges in [f - 2J, f + frame - 2J) and the falls that follow them
            lo = int(np.searchsorted(rises, f - bands.j2, side="left"))
            hi = int(np.searchsorted(rises, f + frame - bands.j2, side="left"))
            if lo >= rises.size or abs(int(rises[lo]) - f) > bands.j2:
                break  # no pulse at this frame's start: the copy has ended
            fe = e[2 * lo:2 * hi]
            if ascii_mode:
                ch, why = _ascii_frame(fe, f, L.t_p, bands.j2)
                chars.append(ch)
                frame_sound.append(why is None or _ascii_sampled_safely(fe, f, L.t_p, bands.j2))
            else:
                ch, why = None, _fixed_frame(fe, f, L.t_p, L.t_on, bands.j2)
                counts.append(int((fe.size + 1) // 2))
            if why:
                reasons.append(why)
            if not ascii_mode:
                frame_sound.append(why is None)
            k += 1
            i = hi
            if hi >= rises.size:
                break
        end = start + k * frame
        incomplete = open_end and i >= rises.size
        if end_us is not None and i >= rises.size and stream_end - end < bands.G - bands.j2:
            incomplete = True
        drone = None
        if ascii_mode:
            text = "".join(chars)
            symbols = _text_symbols(cb, text)
            if symbols is None:
                reasons.append(f"characters {text!r} are not symbols of the codebook")
                symbols = ()
            counts = [ord(c) for c in chars]
        else:
            data = _checked(cb, counts, reasons) if counts else counts
            drone, data = droneid.split_header(cb.link, data, reasons) if counts else (None, data)
            drone = None if reasons else drone  # an ID the check or the timing did not confirm is no ID
            symbols = tuple(cb.by_pulses[c].name if c in cb.by_pulses else None for c in data)
            if None in symbols:
                reasons.append(f"no symbol has {sorted({c for c, s in zip(data, symbols) if s is None})} pulses")
        if i < rises.size:  # classify the gap to the next copy
            gap = int(rises[i]) - end
            nominal_g, nominal_t = bands.G, bands.G_T
            if gap >= (nominal_g + nominal_t) / 2:
                next_group = group + 1
                if gap < nominal_t - bands.j2:
                    carried = [f"gap {gap} µs before the next transmission is too short"]
            else:
                next_group = group
                if abs(gap - nominal_g) > bands.j2:
                    carried = [f"gap {gap} µs between copies outside {nominal_g}±{bands.j2}"]
            reasons += carried
        else:
            next_group = group
        status = INCOMPLETE if incomplete else (INVALID if reasons else OK)
        sound = None
        if _plain(cb) and frame_sound:  # which symbols the timing vouches for (as in _dynamic_sound)
            fs = list(frame_sound)
            fs[0] = fs[0] and not first_bad
            fs[-1] = fs[-1] and not carried and not incomplete
            if ascii_mode:  # a predefined message's text is one symbol: vouched for when every character is
                sound = tuple(fs) if len(symbols) == len(fs) else (all(fs),) * len(symbols)
            else:
                sound = tuple(f and name is not None for f, name in zip(fs, symbols))
        copies.append(DecodedCopy(led, group, start, end, tuple(counts), tuple(symbols), status,
                                  "; ".join(reasons) or None, drone=drone, sound=sound))
        group = next_group
        if k == 0:  # defensive: never loop without progress
            i += 1
    return copies


def _fixed_frame(fe: np.ndarray, f: int, t_p: int, t_on: int, j2: int) -> str | None:
    rise = fe[0::2]
    expect = f + t_p * np.arange(rise.size)
    if np.any(np.abs(rise - expect) > j2):
        return f"pulse off its slot in frame at {f} µs"
    fall = fe[1::2]
    if fall.size and np.any(np.abs(fall - rise[: fall.size] - t_on) > j2):
        return f"ON interval off t_on in frame at {f} µs"
    return None


def _ascii_frame(fe: np.ndarray, f: int, t_p: int, j2: int) -> tuple[str, str | None]:
    centres = f + (np.arange(9) + 0.5) * t_p
    level = (np.searchsorted(fe, centres, side="right") % 2).astype(int)
    why = None
    rel = (fe - f) / t_p
    if np.any(np.abs(rel - np.round(rel)) * t_p > j2):
        why = f"edge off a bit boundary in character at {f} µs"
    if level[0] != 1 or level[8] != 0:
        why = f"bad start/stop bit in character at {f} µs"
    code = int(sum(int(b) << i for i, b in enumerate(level[1:8])))
    return chr(code) if code else "\0", why


def _ascii_sampled_safely(fe: np.ndarray, f: int, t_p: int, j2: int) -> bool:
    """Whether a character whose edges are off their bit boundaries was still read safely: the
    receiver samples each bit at its centre, so a character vouches for itself when its start and
    stop bits are right, it has exactly one edge per level change of the bits read (no glitch pulse
    inside a bit) and every edge lies within t_p / 2 - 2J of a boundary (another 2J of jitter
    cannot move it across a sample)."""
    centres = f + (np.arange(9) + 0.5) * t_p
    level = (np.searchsorted(fe, centres, side="right") % 2).astype(int)
    if level[0] != 1 or level[8] != 0:
        return False
    changes = int(np.count_nonzero(np.diff(np.concatenate(([0], level)))))
    rel = (fe - f) / t_p
    return fe.size == changes and bool(np.all(np.abs(rel - np.round(rel)) * t_p <= t_p / 2 - j2))


def _text_symbols(cb: Codebook, text: str) -> tuple[str, ...] | None:
    pre = cb.message_by_text(text)
    if pre is not None:
        return (pre.name,)
    if len(text) == 2 and text[0] == "#" and f"LED_{text[1]}" in cb.by_name:
        return (f"LED_{text[1]}",)
    out = []
    for ch in text:
        s = cb.by_name.get(ch)
        if s is None or s.kind not in ("digit", "letter"):
            return None
        out.append(s.name)
    return tuple(out)


# -- voting ------------------------------------------------------------------------------------


def vote_copies(cb: Codebook, copies: Sequence[DecodedCopy], min_agree: int = 2) -> list[DecodedMessage]:
    """One message per transmission group of one LED: majority over its copies (SPEC.md, Sect. 5).
    A message is ``ok`` only when at least ``min(min_agree, R)`` copies agree on it (``agree``, below);
    with fewer it is ``incomplete`` ("only k of R copies agree"). ``min_agree=1`` is the caller's
    explicit request for single-copy acceptance (a receiver that applies its own rule afterwards)."""
    need = _need(cb, min_agree)
    out = []
    groups: dict[tuple[int, int], list[DecodedCopy]] = {}
    for c in copies:
        groups.setdefault((c.led, c.group), []).append(c)
    for (led, _), cs in groups.items():
        out.append(_vote(cb, cs, (led,), need))
    return out


def _need(cb: Codebook, min_agree: int) -> int:
    if not isinstance(min_agree, int) or min_agree < 1:
        raise DecodeArgumentError(f"min_agree must be an integer >= 1, not {min_agree!r}")
    return min(min_agree, cb.link.redundancy)


def _vouched(c: DecodedCopy | DecodedMessage) -> tuple[bool, ...]:
    """Per symbol, whether ``c`` vouches for it: a copy's timing (``DecodedCopy.vouched``); a voted
    message vouches for all its symbols when ok."""
    if isinstance(c, DecodedCopy):
        return c.vouched()
    return (c.status == OK,) * len(c.symbols)


def _agreeing(cs: Sequence[DecodedCopy | DecodedMessage], winner: tuple, drone, counter) -> int:
    """How many copies agree on ``winner``: the least, over its symbol positions, of the copies (of
    its length, drone and counter) that read that symbol there *and* whose timing vouches for it. A
    copy with a timing fault supports the symbols away from the fault, never the ones beside it."""
    same = [c for c in cs if len(c.symbols) == len(winner) and c.drone == drone and c.counter == counter]
    if not winner:
        return 0
    return min(sum(1 for c in same if c.symbols[i] == sym and _vouched(c)[i]) for i, sym in enumerate(winner))


def _vote(cb: Codebook, cs: Sequence[DecodedCopy | DecodedMessage], leds: tuple[int, ...],
          need: int = 1) -> DecodedMessage:
    start, end = min(c.start_us for c in cs), max(c.end_us for c in cs)
    R = cb.link.redundancy
    ok = [c for c in cs if c.status == OK and interpret(cb, c.symbols).kind not in (INCOMPLETE, INVALID)]
    if ok:
        # the transmitter ID is part of what is voted: copies of another drone never agree (droneid.py);
        # the counter likewise (None unless authenticated)
        tally = Counter((c.drone, c.symbols, c.counter) for c in ok)
        best = max(tally.values())
        drone, winner, counter = next(k for k in ((c.drone, c.symbols, c.counter) for c in ok) if tally[k] == best)
        # checked framing: only copies that passed their check agree (a failed copy with the same data
        # symbols is no evidence: its check says something in it is wrong); the paper's framing: a
        # failed copy agrees on the symbols its timing vouches for (_agreeing)
        agree = _agreeing(ok if cb.link.check_modulus is not None else cs, winner, drone, counter)
        status, reason = (OK, None) if agree >= need else (INCOMPLETE, f"only {agree} of {R} copies agree")
        return DecodedMessage(leds, start, end, winner, interpret(cb, winner), status, len(cs), agree, reason,
                              counter=counter, drone=drone)
    # Positional voting repairs copies that each lost a different symbol; more copies than R means a
    # copy was split by a timing fault, and then the pieces must not be voted into a message.
    # With the checked framing only copies that passed their check are voted: a positional majority
    # would build a sequence that no copy's check covered.
    positional = (_positional(cs) if len(cs) <= cb.link.redundancy * len(leds)
                  and cb.link.check_modulus is None and cb.link.auth is None and cb.link.drone_ids is None else None)
    if positional is not None:
        symbols, agree = positional
        content = interpret(cb, symbols)
        if content.kind not in (INCOMPLETE, INVALID):
            status, reason = ((OK, None) if agree >= need else
                              (INCOMPLETE, f"only {agree} of {R} copies vouch for every symbol"))
            return DecodedMessage(leds, start, end, symbols, content, status, len(cs), agree, reason,
                                  vote="positional")
    first = next((c for c in cs if c.status == _auth.UNAUTHENTICATED), cs[0])
    content = interpret(cb, [s for s in first.symbols if s is not None])
    if first.status == _auth.UNAUTHENTICATED:  # a good frame whose tag does not match
        status = _auth.UNAUTHENTICATED
    elif any(c.status == INCOMPLETE for c in cs):
        status = INCOMPLETE
    elif all(c.status == INVALID for c in cs):
        status = INVALID
    else:  # the copies are well-timed but their symbols do not form a message
        status = INCOMPLETE if content.kind == INCOMPLETE else INVALID
    reason = first.reason or content.reason
    return DecodedMessage(leds, start, end, first.symbols, content, status, len(cs), 0, reason, vote="none",
                          drone=first.drone)


def _positional(cs: Sequence[DecodedCopy | DecodedMessage]) -> tuple[tuple[str, ...], int] | None:
    """Per-position majority over the copies of the most common length (needs >= 2 such copies),
    counting at each position only the copies whose timing vouches for the symbol there (a copy
    that gained or lost a pulse is never evidence for the symbol beside its fault); returns the
    sequence and the least number of copies that vouch for a symbol of it (its ``agree``)."""
    lengths = Counter(len(c.symbols) for c in cs)
    length, count = lengths.most_common(1)[0]
    if count < 2 or length == 0:
        return None
    same = [c for c in cs if len(c.symbols) == length]
    out, support = [], []
    for pos in range(length):
        tally = Counter(c.symbols[pos] for c in same if c.symbols[pos] is not None and _vouched(c)[pos])
        if not tally:
            return None
        (sym, n), *rest = tally.most_common()
        if rest and rest[0][1] == n:
            return None
        out.append(sym)
        support.append(n)
    return tuple(out), min(support)


def vote_across_leds(cb: Codebook, messages: Sequence[DecodedMessage], min_agree: int = 2) -> list[DecodedMessage]:
    """Mode 1: messages of different LEDs that overlap in time are one message; vote across them.
    With transmitter IDs (``link.drone_ids``) messages of different drones are never voted together.
    The vote is ``ok`` only when the copies that agree on it, summed over the LEDs whose ok message
    is the winner (their ``agree``), number at least ``min(min_agree, R)``; else ``incomplete``: one
    LED's single copy is no more evidence across LEDs than on its own."""
    need = _need(cb, min_agree)
    if cb.link.drone_ids is not None and len({m.drone for m in messages}) > 1:
        out = []
        for d in sorted({m.drone for m in messages}, key=lambda d: (d is None, d or 0)):
            out += vote_across_leds(cb, [m for m in messages if m.drone == d], min_agree)
        return sorted(out, key=lambda m: (m.start_us, m.leds))
    out: list[DecodedMessage] = []
    pending = sorted(messages, key=lambda m: m.start_us)
    cluster: list[DecodedMessage] = []
    cluster_end = None
    for m in pending + [None]:
        if m is not None and cluster and m.start_us <= cluster_end:
            cluster.append(m)
            cluster_end = max(cluster_end, m.end_us)
            continue
        if cluster:
            leds = tuple(sorted({l for c in cluster for l in c.leds}))
            voted = _vote(cb, cluster, leds)
            if voted.status == OK:
                copies = sum(c.agree for c in cluster if c.status == OK and c.symbols == voted.symbols
                             and c.drone == voted.drone and c.counter == voted.counter)
                if copies < need:
                    voted = replace(voted, status=INCOMPLETE,
                                    reason=f"only {copies} copies over {len(leds)} LEDs agree (needs {need})")
            out.append(replace(voted, copies=sum(c.copies for c in cluster)))
        if m is not None:
            cluster, cluster_end = [m], m.end_us
    return out
