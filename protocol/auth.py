"""Authentication (SPEC.md, Sect. 1, "Authentication"): a truncated HMAC-SHA-256 tag and a message
counter on every message copy, optional per codebook (``link.auth`` in the YAML).

Rule. A codebook with ``link.auth: {tag_bits: T, counter_bits: C, bits_per_symbol: b}`` sends after
the data symbols x_1..x_n of every copy (and before the check symbol, when the framing is checked)
C/b counter symbols, then T/b tag symbols. Each carries b bits, most significant first, as v + 1
pulses (1..2^b; on the air it is the codebook's symbol with that many pulses). The tag is the first
T bits of

    HMAC-SHA-256(key, fingerprint (8 bytes, big-endian) || counter (4 bytes, big-endian)
                      || n (1 byte) || x_1 .. x_n (1 byte each: pulse counts))

(FIPS 180-4 SHA-256, RFC 2104 HMAC, key of 32 bytes). The counter is an unsigned C-bit integer that
the transmitter never reuses: within one transmission the LEDs that carry the same data symbols
share one counter value, every other message takes the next value, in LED order.

A receiver accepts a copy only when its tag matches (else ``unauthenticated``) and a message only when
its counter has not been accepted before (``ReplayGuard``: else ``replayed``). Units: pulse counts,
bits, µs.
"""

from __future__ import annotations

import hashlib
import hmac
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Sequence

from .errors import EncodeError, NpulseError

if TYPE_CHECKING:  # pragma: no cover
    from .codebook import Codebook
    from .decoder import DecodedCopy, DecodedMessage
    from .messages import Transmission

KEY_BYTES = 32
UNAUTHENTICATED = "unauthenticated"
REPLAYED = "replayed"
REPLAY_WINDOW = 64  # counters this far below the highest accepted one can still come late (out of order)


class KeyFileError(NpulseError):
    """A key file that cannot be read or does not hold 64 hex digits; names the file and line."""


@dataclass(frozen=True)
class AuthParams:
    """``link.auth`` of a codebook: tag and counter lengths in bits, bits carried per symbol."""

    tag_bits: int
    counter_bits: int
    bits_per_symbol: int = 3

    @property
    def counter_symbols(self) -> int:
        return self.counter_bits // self.bits_per_symbol

    @property
    def tag_symbols(self) -> int:
        return self.tag_bits // self.bits_per_symbol

    @property
    def symbols(self) -> int:
        """Auth symbols per copy (counter + tag)."""
        return self.counter_symbols + self.tag_symbols

    @property
    def max_pulses(self) -> int:
        return 1 << self.bits_per_symbol

    def canonical(self) -> dict:
        return {"tag_bits": self.tag_bits, "counter_bits": self.counter_bits, "bits_per_symbol": self.bits_per_symbol}


# -- keys ----------------------------------------------------------------------------------------

_HEX_LINE = re.compile(r"^[0-9a-fA-F]{64}$")


def read_key_file(path: str | Path) -> bytes:
    """The 32-byte key of a key file: one line of 64 hex digits; blank lines and lines starting
    with ``#`` are ignored; nothing else is allowed."""
    try:
        text = Path(path).read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError) as exc:
        raise KeyFileError(f"{path}: cannot read key file: {exc}") from None
    found: bytes | None = None
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        if not _HEX_LINE.match(s):
            raise KeyFileError(f"{path}:{lineno}: expected 64 hex digits (a 32-byte key), got {len(s)} characters")
        if found is not None:
            raise KeyFileError(f"{path}:{lineno}: a second key; a key file holds one")
        found = bytes.fromhex(s)
    if found is None:
        raise KeyFileError(f"{path}: no key (expected one line of 64 hex digits)")
    return found


# -- the tag -------------------------------------------------------------------------------------


def mac_input(fingerprint: str, counter: int, data_counts: Sequence[int]) -> bytes:
    """The bytes the HMAC covers (module docstring)."""
    if len(data_counts) > 255 or any(not 0 < int(x) < 256 for x in data_counts):
        raise EncodeError("authenticated messages carry at most 255 symbols of 1..255 pulses")
    return (int(fingerprint, 16).to_bytes(8, "big") + (counter & 0xFFFFFFFF).to_bytes(4, "big")
            + bytes([len(data_counts)]) + bytes(int(x) for x in data_counts))


def tag(key: bytes, params: AuthParams, fingerprint: str, counter: int, data_counts: Sequence[int]) -> int:
    """The first ``tag_bits`` bits of HMAC-SHA-256(key, mac_input(...)) as an integer."""
    if len(key) != KEY_BYTES:
        raise EncodeError(f"the key has {len(key)} bytes, expected {KEY_BYTES}")
    digest = hmac.new(key, mac_input(fingerprint, counter, data_counts), hashlib.sha256).digest()
    return int.from_bytes(digest, "big") >> (256 - params.tag_bits)


def _digits(value: int, n: int, b: int) -> list[int]:
    return [((value >> (b * (n - 1 - i))) & ((1 << b) - 1)) + 1 for i in range(n)]


def _value(counts: Sequence[int], b: int) -> int:
    v = 0
    for c in counts:
        v = (v << b) | (int(c) - 1)
    return v


def auth_counts(key: bytes, params: AuthParams, fingerprint: str, counter: int,
                data_counts: Sequence[int]) -> list[int]:
    """Pulse counts of the counter and tag symbols that follow these data counts."""
    if not 0 <= counter < (1 << params.counter_bits):
        raise EncodeError(f"counter {counter} does not fit {params.counter_bits} bits")
    t = tag(key, params, fingerprint, counter, data_counts)
    b = params.bits_per_symbol
    return _digits(counter, params.counter_symbols, b) + _digits(t, params.tag_symbols, b)


def max_data_symbols(cb: "Codebook") -> int:
    """Longest message an authenticated copy carries: the check's limit (q - 2) and the firmware's
    32 symbols per LED, both less the auth symbols."""
    from . import check

    a = cb.link.auth.symbols
    limit = 32 if cb.link.check_modulus is None else min(32, check.max_data_symbols(cb.link.check_modulus))
    return limit - a


def sign_names(cb: "Codebook", names: Sequence[str], key: bytes, counter: int) -> tuple[str, ...]:
    """``names`` followed by the names of its counter and tag symbols."""
    params = cb.link.auth
    if params is None:
        raise EncodeError(f"codebook {cb.name!r} has no link.auth")
    if len(names) > max_data_symbols(cb):
        raise EncodeError(f"an authenticated message carries at most {max_data_symbols(cb)} symbols, got {len(names)}")
    counts = [cb.symbol(n).pulses for n in names]
    extra = auth_counts(key, params, cb.fingerprint, counter, counts)
    return tuple(names) + tuple(cb.by_pulses[c].name for c in extra)


def sign_transmissions(cb: "Codebook", transmissions: Iterable["Transmission"], key: bytes,
                       counter: int = 0) -> tuple[list["Transmission"], int]:
    """The transmissions with auth symbols appended to every LED's message, and the next unused
    counter. Counter rule (module docstring): LEDs with the same message share one value."""
    out = []
    for tr in transmissions:
        seen: dict[tuple[str, ...], tuple[str, ...]] = {}
        per = []
        for names in tr.per_led:
            names = tuple(names)
            if not names:
                per.append(())
                continue
            if names not in seen:
                seen[names] = sign_names(cb, names, key, counter)
                counter += 1
            per.append(seen[names])
        out.append(replace(tr, per_led=tuple(per)))
    return out, counter


# -- receiving -----------------------------------------------------------------------------------


@dataclass
class Verifier:
    """Checks the tags of decoded copies (``key`` None: no key given, nothing authenticates).

    ``fingerprint``: the codebook's as the transmitter has it (the tag covers it); None: that of the
    codebook passed to ``copy``. A receiver that adjusts the link (its own tolerances) or a decoder
    of an effective scheme codebook passes the original one's."""

    key: bytes | None
    fingerprint: str | None = None

    def copy(self, cb: "Codebook", c: "DecodedCopy") -> "DecodedCopy":
        """The copy with its auth symbols stripped and verified: ``ok`` stays ok only with a
        matching tag (then ``counter`` is set); a bad tag gives ``unauthenticated``."""
        params = cb.link.auth
        a = params.symbols
        n_check = 0 if cb.link.check_modulus is None else 1
        counts = list(c.counts)
        data_n = len(counts) - n_check - a
        if data_n < 1:
            if c.status == "ok":
                return replace(c, status="invalid", reason=f"{len(counts)} symbols: too short for the "
                               f"{a} counter and tag symbols of an authenticated copy")
            return c
        data_counts, auth = counts[:data_n], counts[data_n:data_n + a]
        symbols = tuple(c.symbols[:data_n])
        if c.status != "ok":
            return replace(c, symbols=symbols)
        if any(not 1 <= x <= params.max_pulses for x in auth):
            return replace(c, symbols=symbols, status="invalid",
                           reason=f"counter/tag symbols outside 1..{params.max_pulses} pulses: {auth}")
        b = params.bits_per_symbol
        counter = _value(auth[:params.counter_symbols], b)
        got = _value(auth[params.counter_symbols:], b)
        if self.key is None:
            return replace(c, symbols=symbols, status=UNAUTHENTICATED, counter=counter,
                           reason="no key given: the tag cannot be checked")
        want = tag(self.key, params, self.fingerprint or cb.fingerprint, counter, data_counts)
        if not hmac.compare_digest(got.to_bytes(8, "big"), want.to_bytes(8, "big")):
            return replace(c, symbols=symbols, status=UNAUTHENTICATED, counter=counter,
                           reason=f"tag does not match (counter {counter})")
        return replace(c, symbols=symbols, counter=counter)


@dataclass
class ReplayGuard:
    """Anti-replay over accepted messages (SPEC.md 1, Authentication): a counter is accepted once —
    again only for the same symbols starting within ``same_us`` of its first acceptance (the other
    LEDs of the same transmission, or a re-decode) — and never ``window`` or more below the
    highest counter accepted. State lives as long as this object (one decoder or receiver run)."""

    same_us: int
    window: int = REPLAY_WINDOW
    highest: int | None = None
    seen: dict[int, tuple[int, tuple]] = field(default_factory=dict)  # counter -> (first start, symbols)
    accepted: int = 0
    replayed: int = 0

    def check(self, counter: int, start_us: int, symbols: tuple) -> str | None:
        """None when accepted (and recorded), else why it is a replay."""
        prev = self.seen.get(counter)
        if prev is not None:
            if prev[1] == tuple(symbols) and abs(start_us - prev[0]) <= self.same_us:
                return None
            self.replayed += 1
            return f"counter {counter} was accepted before (message at {prev[0]} µs)"
        if self.highest is not None and counter <= self.highest - self.window:
            self.replayed += 1
            return f"counter {counter} is {self.window} or more below the highest accepted ({self.highest})"
        self.seen[counter] = (int(start_us), tuple(symbols))
        self.accepted += 1
        if self.highest is None or counter > self.highest:
            self.highest = counter
            for k in [k for k in self.seen if k <= counter - self.window]:
                del self.seen[k]
        return None

    def message(self, m: "DecodedMessage") -> "DecodedMessage":
        """An ok message with a counter, checked; a replay gets status ``replayed``."""
        if m.status != "ok" or m.counter is None:
            return m
        why = self.check(m.counter, m.start_us, tuple(m.symbols))
        return m if why is None else replace(m, status=REPLAYED, reason=why)

    @classmethod
    def for_codebook(cls, cb: "Codebook") -> "ReplayGuard":
        return cls(same_us=cb.link.G_T // 2)
