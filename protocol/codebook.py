"""Codebooks: the alphabet (symbol -> pulse count), the link timing and the sensor/axis tables.

One YAML file is the single source; ``load_codebook`` validates it and every error names
``file:line``. The same object is rebuilt by the generated Python codecs (``protocol/generated``)
and must compare equal to the one loaded from YAML.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from .auth import AuthParams
from .check import is_prime
from .errors import CodebookError, EncodeError
from .yamlsrc import Located, load_located

SCHEMA_VERSION = 1
KINDS = ("led_id", "digit", "message", "letter")
MODES = (1, 2, 3)
_TOP_KEYS = {"npulse_codebook", "name", "description", "modes", "link", "sensors", "axes", "symbols"}
_TOP_REQUIRED = {"npulse_codebook", "name", "link", "symbols"}
_LINK_INT_KEYS = (
    "pulse_period_us",
    "pulse_on_us",
    "symbol_off_periods",
    "message_gap_periods",
    "transmission_gap_periods",
    "redundancy",
    "leds",
)
_LINK_KEYS = set(_LINK_INT_KEYS) | {"jitter_tolerance", "check_modulus", "check_modulus_digit", "auth", "drone_ids"}
_AUTH_KEYS = {"tag_bits", "counter_bits", "bits_per_symbol"}
_SYMBOL_KEYS = {"name", "kind", "pulses", "text", "weight"}
_SENSOR_KEYS = {"code", "name", "unit", "channels"}
_LED_NAME = re.compile(r"^LED_([1-9][0-9]*)$")
_MESSAGE_NAME = re.compile(r"^[A-Z][A-Z0-9_]*$")


@dataclass(frozen=True)
class Link:
    """Timing of the link. t_p = pulse_period_us, B = symbol_off_periods * t_p, G and G_T alike."""

    pulse_period_us: int
    pulse_on_us: int
    symbol_off_periods: int
    message_gap_periods: int
    transmission_gap_periods: int
    redundancy: int
    leds: int
    jitter_tolerance: float = 0.3
    check_modulus: int | None = None  # q of the checked framing (protocol/check.py); None: no check
    auth: AuthParams | None = None  # authentication (protocol/auth.py); None: none
    check_modulus_digit: int | None = None  # q_d for copies with a digit (check.CheckRule); None: q for all
    drone_ids: int | None = None  # D of the transmitter-ID header (protocol/droneid.py); None: no header

    @property
    def t_p(self) -> int:
        return self.pulse_period_us

    @property
    def t_on(self) -> int:
        return self.pulse_on_us

    @property
    def t_off(self) -> int:
        return self.pulse_period_us - self.pulse_on_us

    @property
    def B(self) -> int:
        return self.symbol_off_periods * self.pulse_period_us

    @property
    def G(self) -> int:
        return self.message_gap_periods * self.pulse_period_us

    @property
    def G_T(self) -> int:
        return self.transmission_gap_periods * self.pulse_period_us

    @property
    def jitter_us(self) -> int:
        """J: the largest displacement of any single edge the decoder must survive (µs)."""
        return int(self.jitter_tolerance * min(self.t_on, self.t_off))


@dataclass(frozen=True)
class Symbol:
    name: str
    kind: str
    pulses: int
    text: str | None = None
    weight: float | None = None

    @property
    def value(self) -> int | str:
        """The digit (int), the LED ID (int), the letter, or the message text."""
        if self.kind == "digit":
            return int(self.name)
        if self.kind == "led_id":
            return int(self.name[4:])
        if self.kind == "message":
            return self.text or ""
        return self.name

    @property
    def chars(self) -> str:
        """What the ASCII baseline sends for this symbol: digit, letter, text, or ``#k`` for LED k."""
        if self.kind == "led_id":
            return f"#{self.value}"
        return str(self.value)


@dataclass(frozen=True)
class Sensor:
    code: int
    name: str
    unit: str = ""
    channels: tuple[str, ...] = ("x", "y", "z")


@dataclass(frozen=True)
class Codebook:
    name: str
    link: Link
    symbols: tuple[Symbol, ...]
    sensors: tuple[Sensor, ...] = ()
    axes: tuple[tuple[int, str], ...] = ()
    modes: tuple[int, ...] = ()
    description: str = ""
    source: str | None = field(default=None, compare=False)

    # -- lookups ---------------------------------------------------------------------------
    @cached_property
    def by_name(self) -> dict[str, Symbol]:
        return {s.name: s for s in self.symbols}

    @cached_property
    def by_pulses(self) -> dict[int, Symbol]:
        return {s.pulses: s for s in self.symbols}

    @cached_property
    def index_of(self) -> dict[str, int]:
        return {s.name: i for i, s in enumerate(self.symbols)}

    @property
    def N(self) -> int:
        return len(self.symbols)

    @property
    def frame_periods(self) -> int:
        """Fixed N-pulse frame length in t_p: the largest pulse count (N when counts are 1..N)."""
        return max(s.pulses for s in self.symbols)

    def symbol(self, name: str) -> Symbol:
        try:
            return self.by_name[name]
        except KeyError:
            raise EncodeError(f"codebook {self.name!r} has no symbol {name!r}") from None

    def symbol_exists(self, name: str) -> bool:
        return name in self.by_name

    def digit(self, d: int) -> Symbol:
        return self.symbol(str(d))

    def led_id(self, k: int) -> Symbol:
        """The ID symbol of LED k (1-based)."""
        return self.symbol(f"LED_{k}")

    def message_by_text(self, text: str) -> Symbol | None:
        want = text.strip().casefold()
        for s in self.symbols:
            if s.kind == "message" and (s.text or "").casefold() == want:
                return s
        return None

    def sensor(self, key: str | int) -> Sensor:
        for s in self.sensors:
            if s.code == key or s.name == key or str(s.code) == str(key):
                return s
        names = ", ".join(s.name for s in self.sensors) or "none"
        raise EncodeError(f"codebook {self.name!r} has no sensor {key!r} (known: {names})")

    def axis_code(self, axis: str | int) -> int:
        for code, name in self.axes:
            if name == axis or code == axis or str(code) == str(axis):
                return code
        raise EncodeError(f"codebook {self.name!r} has no axis {axis!r}")

    def axis_name(self, code: int) -> str | None:
        return dict(self.axes).get(code)

    def missing_for_mode(self, mode: int) -> list[str]:
        """Symbols/tables the alphabet lacks for ``mode`` (empty list: the mode is usable)."""
        missing: list[str] = []
        if mode in (1, 2):
            missing += [f"digit {d}" for d in range(10) if str(d) not in self.by_name]
            if not self.sensors:
                missing.append("sensor table")
            if not self.axes:
                missing.append("axis table")
            if mode == 2 and self.link.leds < 4:
                missing.append("at least 4 LEDs (3 axes + sensor type)")
        elif mode == 3:
            missing += [f"LED_{k}" for k in range(1, self.link.leds + 1) if f"LED_{k}" not in self.by_name]
        else:
            missing.append(f"mode {mode} does not exist (modes are 1, 2, 3)")
        return missing

    def require_mode(self, mode: int) -> None:
        missing = self.missing_for_mode(mode)
        if missing:
            raise EncodeError(f"codebook {self.name!r} cannot encode mode {mode}: lacks {', '.join(missing)}")

    def with_counts(self, counts: dict[str, int], name: str | None = None) -> "Codebook":
        """A copy whose symbols have the given pulse counts (others unchanged); not re-validated."""
        syms = tuple(
            Symbol(s.name, s.kind, counts.get(s.name, s.pulses), s.text, s.weight) for s in self.symbols
        )
        return Codebook(name or self.name, self.link, syms, self.sensors, self.axes, self.modes, self.description)

    def swapped(self, a: str, b: str) -> "Codebook":
        """A copy with the pulse counts of symbols ``a`` and ``b`` exchanged."""
        sa, sb = self.symbol(a), self.symbol(b)
        return self.with_counts({a: sb.pulses, b: sa.pulses})

    # -- identity --------------------------------------------------------------------------
    def canonical(self) -> dict[str, Any]:
        """The content that the fingerprint covers (SPEC.md, Fingerprint)."""
        link = {k: getattr(self.link, k) for k in _LINK_INT_KEYS}
        link["jitter_tolerance"] = float(self.link.jitter_tolerance)
        if self.link.check_modulus is not None:  # absent key: codebooks without a check keep their fingerprint
            link["check_modulus"] = self.link.check_modulus
        if self.link.auth is not None:  # likewise: codebooks without authentication keep their fingerprint
            link["auth"] = self.link.auth.canonical()
        if self.link.check_modulus_digit is not None:
            link["check_modulus_digit"] = self.link.check_modulus_digit
        if self.link.drone_ids is not None:  # absent key: codebooks without a drone ID keep their fingerprint
            link["drone_ids"] = self.link.drone_ids
        return {
            "modes": list(self.modes),
            "link": link,
            "sensors": [
                {"code": s.code, "name": s.name, "unit": s.unit, "channels": list(s.channels)} for s in self.sensors
            ],
            "axes": [[c, n] for c, n in self.axes],
            "symbols": [
                {"name": s.name, "kind": s.kind, "pulses": s.pulses, "text": s.text, "weight": s.weight}
                for s in self.symbols
            ],
        }

    @cached_property
    def fingerprint(self) -> str:
        """First 8 bytes of sha256 of the canonical JSON, as 16 lowercase hex digits."""
        blob = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"), ensure_ascii=False)
        return hashlib.sha256(blob.encode("utf-8")).hexdigest()[:16]

    @classmethod
    def from_canonical(cls, name: str, data: dict[str, Any], description: str = "") -> "Codebook":
        link = Link(**data["link"])
        sensors = tuple(Sensor(s["code"], s["name"], s["unit"], tuple(s["channels"])) for s in data["sensors"])
        axes = tuple((int(c), str(n)) for c, n in data["axes"])
        syms = tuple(Symbol(s["name"], s["kind"], s["pulses"], s["text"], s["weight"]) for s in data["symbols"])
        return cls(name, link, syms, sensors, axes, tuple(data["modes"]), description)


# -- loading and validation -------------------------------------------------------------------


def load_codebook(path: str | Path) -> Codebook:
    """Read and validate a codebook YAML file. Raises CodebookError naming ``file:line``."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise CodebookError(str(path), None, f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise CodebookError(str(path), None, f"not UTF-8 text (byte {exc.start})") from None
    return parse_codebook(text, str(path))


def parse_codebook(text: str, path: str = "<string>") -> Codebook:
    root = load_located(text, path)
    v = _Validator(path)
    return v.codebook(root)


class _Validator:
    def __init__(self, path: str):
        self.path = path

    def fail(self, line: int | None, msg: str) -> None:
        raise CodebookError(self.path, line, msg)

    def mapping(self, node: Located, what: str, allowed: set[str], required: set[str]) -> dict[str, Located]:
        if not isinstance(node.value, dict):
            self.fail(node.line, f"{what} must be a mapping, got {type(node.value).__name__}")
        for key in node.value:
            if key not in allowed:
                self.fail(node.line_of(key), f"unknown key {key!r} in {what} (allowed: {', '.join(sorted(allowed))})")
        for key in sorted(required):
            if key not in node.value:
                self.fail(node.line, f"{what} lacks required key {key!r}")
        return node.children

    def integer(self, node: Located, what: str, lo: int | None = None, hi: int | None = None) -> int:
        val = node.value
        if isinstance(val, bool) or not isinstance(val, int):
            self.fail(node.line, f"{what} must be an integer, got {val!r}")
        if lo is not None and val < lo:
            self.fail(node.line, f"{what} must be >= {lo}, got {val}")
        if hi is not None and val > hi:
            self.fail(node.line, f"{what} must be <= {hi}, got {val}")
        return val

    def number(self, node: Located, what: str, lo: float, hi: float) -> float:
        val = node.value
        if isinstance(val, bool) or not isinstance(val, (int, float)) or val != val:
            self.fail(node.line, f"{what} must be a number, got {val!r}")
        if not lo <= val <= hi:
            self.fail(node.line, f"{what} must be in [{lo}, {hi}], got {val}")
        return float(val)

    def string(self, node: Located, what: str) -> str:
        if not isinstance(node.value, str) or not node.value:
            self.fail(node.line, f"{what} must be a non-empty string, got {node.value!r}")
        return node.value

    def codebook(self, root: Located) -> Codebook:
        top = self.mapping(root, "codebook", _TOP_KEYS, _TOP_REQUIRED)
        version = self.integer(top["npulse_codebook"], "npulse_codebook")
        if version != SCHEMA_VERSION:
            self.fail(top["npulse_codebook"].line, f"unsupported schema version {version} (this is {SCHEMA_VERSION})")
        name = self.string(top["name"], "name")
        description = ""
        if "description" in top:
            description = self.string(top["description"], "description")
        link = self.link(top["link"])
        sensors = self.sensors(top["sensors"]) if "sensors" in top else ()
        axes = self.axes(top["axes"]) if "axes" in top else ()
        symbols = self.symbols(top["symbols"], link)
        modes: tuple[int, ...] = ()
        if "modes" in top:
            node = top["modes"]
            if not isinstance(node.value, list):
                self.fail(node.line, "modes must be a list such as [1, 2, 3]")
            seen = []
            for i, item in node.children.items():
                m = self.integer(item, "mode", 1, 3)
                if m in seen:
                    self.fail(item.line, f"mode {m} listed twice")
                seen.append(m)
            modes = tuple(seen)
        if link.check_modulus is not None:
            self.check_modulus(link, symbols, top["link"].children["check_modulus"])
        if link.auth is not None:
            self.auth(link, symbols, top["link"].children["auth"])
        if link.check_modulus_digit is not None:
            self.check_modulus_digit(link, symbols, top["link"].children["check_modulus_digit"])
        if link.drone_ids is not None:
            from .droneid import validation_problem

            why = validation_problem(link, symbols)
            if why:
                self.fail(top["link"].children["drone_ids"].line, why)
        cb = Codebook(name, link, symbols, sensors, axes, modes, description, source=self.path)
        for i, m in enumerate(modes):
            missing = cb.missing_for_mode(m)
            if missing:
                self.fail(top["modes"].child(i).line, f"mode {m} needs {', '.join(missing)}, which the codebook lacks")
        return cb

    def link(self, node: Located) -> Link:
        kids = self.mapping(node, "link", _LINK_KEYS, set(_LINK_INT_KEYS))
        vals: dict[str, Any] = {k: self.integer(kids[k], f"link.{k}", 1) for k in _LINK_INT_KEYS}
        if "jitter_tolerance" in kids:
            vals["jitter_tolerance"] = self.number(kids["jitter_tolerance"], "link.jitter_tolerance", 0.0, 0.49)
        if "check_modulus" in kids:
            vals["check_modulus"] = self.integer(kids["check_modulus"], "link.check_modulus", 3, 255)
        if "auth" in kids:
            vals["auth"] = self.auth_params(kids["auth"])
        if "check_modulus_digit" in kids:
            if "check_modulus" not in kids:
                self.fail(kids["check_modulus_digit"].line, "link.check_modulus_digit needs link.check_modulus")
            vals["check_modulus_digit"] = self.integer(kids["check_modulus_digit"], "link.check_modulus_digit", 3, 255)
        if "drone_ids" in kids:
            vals["drone_ids"] = self.integer(kids["drone_ids"], "link.drone_ids", 1, 255)
        link = Link(**vals)
        if link.t_on >= link.t_p:
            self.fail(kids["pulse_on_us"].line, f"pulse_on_us ({link.t_on}) must be < pulse_period_us ({link.t_p})")
        if link.G <= link.B:
            self.fail(
                kids["message_gap_periods"].line,
                f"message gap G ({link.message_gap_periods} t_p) must be longer than symbol OFF period B "
                f"({link.symbol_off_periods} t_p)",
            )
        if link.G_T <= link.G:
            self.fail(kids["transmission_gap_periods"].line, "transmission gap G_T must be longer than message gap G")
        j2 = 2 * link.jitter_us
        checks = [
            ("pulse_on_us", link.t_on - j2 > 0, "ON half shorter than twice the jitter bound"),
            ("pulse_on_us", link.t_off - j2 > 0, "OFF half shorter than twice the jitter bound"),
            ("symbol_off_periods", link.B > 2 * j2, "B does not exceed 4 J: symbol and pulse gaps overlap"),
            ("message_gap_periods", link.G - link.B > 2 * j2, "G - B does not exceed 4 J: gap classes overlap"),
            ("transmission_gap_periods", link.G_T - link.G > 2 * j2, "G_T - G does not exceed 4 J: gaps overlap"),
        ]
        for key, ok, why in checks:
            if not ok:
                self.fail(kids[key].line, f"{why} (J = {link.jitter_us} µs)")
        return link

    def sensors(self, node: Located) -> tuple[Sensor, ...]:
        if not isinstance(node.value, list):
            self.fail(node.line, "sensors must be a list of {code, name, unit, channels}")
        out: list[Sensor] = []
        codes: set[int] = set()
        names: set[str] = set()
        for i, item in node.children.items():
            kids = self.mapping(item, "sensor", _SENSOR_KEYS, {"code", "name"})
            code = self.integer(kids["code"], "sensor code", 0, 9)
            name = self.string(kids["name"], "sensor name")
            if code in codes:
                self.fail(kids["code"].line, f"duplicate sensor code {code}")
            if name in names:
                self.fail(kids["name"].line, f"duplicate sensor name {name!r}")
            codes.add(code)
            names.add(name)
            unit = self.string(kids["unit"], "sensor unit") if "unit" in kids else ""
            channels: tuple[str, ...] = ("x", "y", "z")
            if "channels" in kids:
                ch = kids["channels"]
                if not isinstance(ch.value, list) or len(ch.value) != 3:
                    self.fail(ch.line, "channels must be a list of 3 names (for axes x, y, z)")
                channels = tuple(self.string(c, "channel name") for c in ch.children.values())
            out.append(Sensor(code, name, unit, channels))
        return tuple(out)

    def axes(self, node: Located) -> tuple[tuple[int, str], ...]:
        if not isinstance(node.value, dict):
            self.fail(node.line, "axes must be a mapping such as {1: x, 2: y, 3: z}")
        out = []
        for code, child in node.children.items():
            if isinstance(code, bool) or not isinstance(code, int) or not 0 <= code <= 9:
                self.fail(child.line, f"axis code must be a digit 0..9, got {code!r}")
            name = self.string(child, "axis name")
            if name not in ("x", "y", "z"):
                self.fail(child.line, f"axis name must be x, y or z, got {name!r}")
            if name in (n for _, n in out):
                self.fail(child.line, f"axis {name!r} listed twice")
            out.append((code, name))
        return tuple(out)

    def symbols(self, node: Located, link: Link) -> tuple[Symbol, ...]:
        if not isinstance(node.value, list) or not node.value:
            self.fail(node.line, "symbols must be a non-empty list")
        out: list[Symbol] = []
        names: dict[str, int] = {}
        counts: dict[int, int] = {}
        for i, item in node.children.items():
            kids = self.mapping(item, "symbol", _SYMBOL_KEYS, {"name", "kind", "pulses"})
            name = self.string(kids["name"], "symbol name")
            kind = self.string(kids["kind"], "symbol kind")
            if kind not in KINDS:
                self.fail(kids["kind"].line, f"unknown symbol kind {kind!r} (kinds: {', '.join(KINDS)})")
            pulses = self.integer(kids["pulses"], f"pulse count of {name!r}")
            if pulses < 1:
                self.fail(kids["pulses"].line, f"pulse count of {name!r} must be >= 1, got {pulses}")
            if name in names:
                self.fail(kids["name"].line, f"duplicate symbol name {name!r} (first at line {names[name]})")
            if pulses in counts:
                self.fail(
                    kids["pulses"].line,
                    f"duplicate pulse count {pulses} for {name!r} (also used at line {counts[pulses]})",
                )
            names[name] = kids["name"].line
            counts[pulses] = kids["pulses"].line
            self.check_name(kind, name, kids["name"].line, link)
            text = None
            if kind == "message":
                if "text" not in kids:
                    self.fail(item.line, f"message symbol {name!r} needs a text")
                text = self.string(kids["text"], "message text")
            elif "text" in kids:
                self.fail(kids["text"].line, f"only message symbols have a text ({name!r} is a {kind})")
            weight = None
            if "weight" in kids:
                weight = self.number(kids["weight"], "weight", 0.0, float("inf"))
            out.append(Symbol(name, kind, pulses, text, weight))
        texts: dict[str, str] = {}
        for s, (i, item) in zip(out, node.children.items()):
            if s.text is not None:
                key = s.text.casefold()
                if key in texts:
                    self.fail(item.line, f"message text {s.text!r} also used by {texts[key]!r}")
                texts[key] = s.name
        return tuple(out)

    def auth_params(self, node: Located) -> AuthParams:
        kids = self.mapping(node, "link.auth", _AUTH_KEYS, {"tag_bits", "counter_bits"})
        b = self.integer(kids["bits_per_symbol"], "link.auth.bits_per_symbol", 1, 6) if "bits_per_symbol" in kids else 3
        t = self.integer(kids["tag_bits"], "link.auth.tag_bits", 8, 64)
        c = self.integer(kids["counter_bits"], "link.auth.counter_bits", 8, 32)
        for key, v in (("tag_bits", t), ("counter_bits", c)):
            if v % b:
                self.fail(kids[key].line, f"link.auth.{key} ({v}) must be a multiple of bits_per_symbol ({b})")
        return AuthParams(t, c, b)

    def auth(self, link: Link, symbols: tuple[Symbol, ...], node: Located) -> None:
        """Auth symbols are the codebook's symbols of 1..2^b pulses, and some data must still fit."""
        a = link.auth
        have = {s.pulses for s in symbols}
        missing = [p for p in range(1, a.max_pulses + 1) if p not in have]
        if missing:
            self.fail(node.line, f"link.auth needs symbols of 1..{a.max_pulses} pulses (bits_per_symbol "
                                 f"{a.bits_per_symbol}); none has {missing}")
        limit = 32 if link.check_modulus is None else link.check_modulus - 2
        if a.symbols >= limit:
            self.fail(node.line, f"link.auth takes {a.symbols} symbols per copy: no room for data "
                                 f"(at most {limit} symbols per copy)")

    def check_modulus(self, link: Link, symbols: tuple[Symbol, ...], node: Located) -> None:
        """q prime, larger than every within-kind count span (swaps), and fits a fixed frame."""
        q = link.check_modulus
        if not is_prime(q):
            self.fail(node.line, f"link.check_modulus {q} is not a prime")
        for kind in ("digit", "letter"):  # the kinds of every message of 2+ symbols (SPEC.md, Sect. 3)
            counts = [s.pulses for s in symbols if s.kind == kind]
            if counts and max(counts) - min(counts) >= q:
                self.fail(node.line, f"link.check_modulus {q} must exceed the pulse-count span of kind {kind!r} "
                                     f"({min(counts)}..{max(counts)}), or swaps of such symbols go undetected")
        if q > max(s.pulses for s in symbols):
            self.fail(node.line, f"link.check_modulus {q} exceeds the largest pulse count: a check symbol "
                                 "would not fit a fixed N-pulse frame")

    def check_modulus_digit(self, link: Link, symbols: tuple[Symbol, ...], node: Located) -> None:
        """q_d (SPEC.md 1, "Per-kind modulus"): prime, above the digits' span, digits consecutive,
        a mode-1 value (7 digits) within q_d - 2, below every letter count, and every single error
        and data/check swap of every one-symbol message detected across the two moduli."""
        from . import check

        qd, where = link.check_modulus_digit, f"link.check_modulus_digit {link.check_modulus_digit}"
        digits = sorted(s.pulses for s in symbols if s.kind == "digit")
        if not is_prime(qd):
            self.fail(node.line, f"{where} is not a prime")
        if len(digits) != 10 or digits[-1] - digits[0] != 9:
            self.fail(node.line, f"{where} needs the ten digits on consecutive pulse counts")
        if digits[-1] - digits[0] >= qd:
            self.fail(node.line, f"{where} must exceed the pulse-count span of the digits ({digits[0]}..{digits[-1]})")
        if qd - 2 < 7:
            self.fail(node.line, f"{where} carries at most {qd - 2} data symbols: a mode-1 value has 7")
        if qd > max(s.pulses for s in symbols):
            self.fail(node.line, f"{where} exceeds the largest pulse count: a check symbol would not fit a fixed frame")
        letters = [s.pulses for s in symbols if s.kind == "letter"]
        if letters and min(letters) <= qd:
            self.fail(node.line, f"{where} must be below every letter's pulse count (a letter swapped into the check "
                                 "position must fail the range 1..q_d)")
        rule = check.CheckRule(link.check_modulus, qd, frozenset(digits))
        for s in symbols:  # one-symbol messages: the only ones a single error can move between the moduli
            sent = [s.pulses, rule.check_count([s.pulses])]
            bad = [[sent[0] + d, sent[1]] for d in (-1, 1)] + [[sent[0], sent[1] + d] for d in (-1, 1)]
            bad += [sent[::-1]] if sent[0] != sent[1] else []
            for b in bad:
                if min(b) >= 1 and rule.verify(b) is None:
                    self.fail(node.line, f"{where}: message {s.name!r} sent as {sent} passes the check when "
                                         f"received as {b}")

    def check_name(self, kind: str, name: str, line: int, link: Link) -> None:
        if kind == "digit" and name not in tuple("0123456789"):
            self.fail(line, f"digit symbol name must be a quoted digit '0'..'9', got {name!r}")
        if kind == "letter" and not (len(name) == 1 and "A" <= name <= "Z"):
            self.fail(line, f"letter symbol name must be one of A..Z, got {name!r}")
        if kind == "led_id":
            m = _LED_NAME.match(name)
            if not m or not 1 <= int(m.group(1)) <= link.leds:
                self.fail(line, f"LED ID symbol name must be LED_1..LED_{link.leds}, got {name!r}")
        if kind == "message" and not _MESSAGE_NAME.match(name):
            self.fail(line, f"message symbol name must be UPPER_SNAKE_CASE, got {name!r}")
