"""Messages and modes: which symbols each LED sends (SPEC.md, Sect. 3), and back.

Mode 1: ``sensor axis S d d d e`` on all P LEDs. Mode 2: LEDs 1..3 send ``axis S d d d e`` for
x, y, z and LED 4 sends ``sensor``. Mode 3: LED k sends its ID symbol. Offline messages are one
predefined-message symbol, or a word spelled in letters.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from . import float5
from .codebook import Codebook
from .errors import EncodeError, Float5DecodeError


@dataclass(frozen=True)
class Transmission:
    """One message per LED (empty tuple: that LED stays dark), sent R times by the timeline."""

    per_led: tuple[tuple[str, ...], ...]
    start_us: int | None = None
    mode: int | None = None
    label: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "per_led", tuple(tuple(m) for m in self.per_led))


def spell(cb: Codebook, text: str) -> tuple[str, ...]:
    """Symbols for an offline message: its predefined symbol if one has this text, else letters.
    An LED ID symbol is refused: a lone LED ID is a mode-3 message (SPEC.md Sect. 3, "LED IDs")."""
    pre = cb.message_by_text(text)
    if pre is not None:
        return (pre.name,)
    if cb.symbol_exists(text):
        if cb.by_name[text].kind == "led_id":
            raise EncodeError(f"{text!r} is an LED ID: LED IDs are sent in mode 3 only (SPEC.md Sect. 3, LED IDs)")
        return (text,)
    out = []
    for ch in text.upper():
        sym = cb.by_name.get(ch)
        if sym is None or sym.kind != "letter":
            raise EncodeError(
                f"{text!r} is neither a predefined message of {cb.name!r} nor spelled in its letters "
                f"(no symbol for {ch!r})"
            )
        out.append(sym.name)
    if not out:
        raise EncodeError("empty message")
    return tuple(out)


def value_symbols(cb: Codebook, value: float, saturate: bool = False) -> tuple[str, ...]:
    return tuple(cb.digit(d).name for d in float5.encode(value, saturate=saturate).digits)


def mode1_value(cb: Codebook, sensor: str | int, axis: str | int, value: float, saturate: bool = False,
                start_us: int | None = None) -> Transmission:
    """Mode 1: the 7-symbol message ``sensor axis float5`` on every LED."""
    cb.require_mode(1)
    s = cb.sensor(sensor)
    a = cb.axis_code(axis)
    msg = (cb.digit(s.code).name, cb.digit(a).name) + value_symbols(cb, value, saturate)
    label = f"{s.name} {cb.axis_name(a)} = {value:g}"
    return Transmission(tuple(msg for _ in range(cb.link.leds)), start_us, 1, label)


def mode2_values(cb: Codebook, sensor: str | int, values: dict[str, float] | Sequence[float],
                 saturate: bool = False, start_us: int | None = None) -> Transmission:
    """Mode 2: LED k (k = 1..3) sends ``axis_k float5(v_k)``, LED 4 sends the sensor digit.

    ``values`` maps axis name -> value (a subset of x, y, z), or is a sequence (x, y, z). Axes not
    given leave their LED dark; LEDs beyond 4 stay dark.
    """
    cb.require_mode(2)
    s = cb.sensor(sensor)
    if not isinstance(values, dict):
        if len(values) != 3:
            raise EncodeError(f"mode 2 takes 3 values (x, y, z), got {len(values)}")
        values = dict(zip(("x", "y", "z"), values))
    per_led: list[tuple[str, ...]] = [() for _ in range(cb.link.leds)]
    for led, axis in enumerate(("x", "y", "z")):
        if axis in values:
            a = cb.axis_code(axis)
            per_led[led] = (cb.digit(a).name,) + value_symbols(cb, values[axis], saturate)
    unknown = set(values) - {"x", "y", "z"}
    if unknown:
        raise EncodeError(f"mode 2 axes are x, y, z; got {sorted(unknown)}")
    per_led[3] = (cb.digit(s.code).name,)
    label = f"{s.name} " + ", ".join(f"{k}={v:g}" for k, v in values.items())
    return Transmission(tuple(per_led), start_us, 2, label)


def mode3_ids(cb: Codebook, start_us: int | None = None) -> Transmission:
    """Mode 3: LED k sends the single symbol LED_k."""
    cb.require_mode(3)
    per_led = tuple((cb.led_id(k).name,) for k in range(1, cb.link.leds + 1))
    return Transmission(per_led, start_us, 3, "LED IDs")


def offline(cb: Codebook, texts: Sequence[str], mode: int = 1, start_us: int | None = None) -> Transmission:
    """Predefined or spelled messages: mode 1 sends texts[0] on all LEDs, mode 2 one text per LED."""
    if mode == 1:
        if len(texts) != 1:
            raise EncodeError(f"mode 1 sends one message on all LEDs, got {len(texts)}")
        msg = spell(cb, texts[0])
        return Transmission(tuple(msg for _ in range(cb.link.leds)), start_us, 1, texts[0])
    if mode == 2:
        if not 1 <= len(texts) <= cb.link.leds:
            raise EncodeError(f"mode 2 sends 1..{cb.link.leds} messages, one per LED, got {len(texts)}")
        per_led = [spell(cb, t) for t in texts] + [() for _ in range(cb.link.leds - len(texts))]
        return Transmission(tuple(per_led), start_us, 2, " | ".join(texts))
    raise EncodeError("offline messages are sent in mode 1 or 2 (mode 3 sends LED IDs)")


# -- interpretation of received symbols ---------------------------------------------------------


@dataclass(frozen=True)
class Content:
    """What a symbol sequence means (SPEC.md, Sect. 3: the mode is inferred from length and kind)."""

    kind: str  # value1 | value2 | sensor | led_id | predefined | text | incomplete | invalid
    mode: int | None = None
    sensor: str | None = None
    axis: str | None = None
    value: float | None = None
    led_id: int | None = None
    text: str | None = None
    reason: str | None = None

    def describe(self) -> str:
        if self.kind == "value1":
            return f"{self.sensor} {self.axis} = {self.value:g}"
        if self.kind == "value2":
            return f"{self.axis} = {self.value:g}"
        if self.kind == "sensor":
            return f"sensor {self.sensor}"
        if self.kind == "led_id":
            return f"LED {self.led_id}"
        if self.kind in ("predefined", "text"):
            return str(self.text)
        return f"{self.kind}: {self.reason}"


def interpret(cb: Codebook, names: Sequence[str]) -> Content:
    syms = [cb.by_name.get(n) for n in names]
    if not names:
        return Content("incomplete", reason="no symbols")
    if any(s is None for s in syms):
        bad = [n for n, s in zip(names, syms) if s is None]
        return Content("invalid", reason=f"unknown symbols {bad}")
    kinds = {s.kind for s in syms}
    n = len(syms)
    if kinds == {"digit"}:
        digits = [s.value for s in syms]
        if n == 1:
            sensor = _sensor_name(cb, digits[0])
            if sensor is None:
                return Content("invalid", reason=f"sensor code {digits[0]} is not in the sensor table")
            return Content("sensor", 2, sensor=sensor)
        if n in (6, 7):
            axis = cb.axis_name(digits[n - 6])
            if axis is None:
                return Content("invalid", reason=f"axis code {digits[n - 6]} is not in the axis table")
            try:
                value = float5.decode(digits[n - 5:])
            except Float5DecodeError as exc:
                return Content("invalid", reason=str(exc))
            if n == 7:
                sensor = _sensor_name(cb, digits[0])
                if sensor is None:
                    return Content("invalid", reason=f"sensor code {digits[0]} is not in the sensor table")
                return Content("value1", 1, sensor=sensor, axis=axis, value=value)
            return Content("value2", 2, axis=axis, value=value)
        if n < 6:
            return Content("incomplete", reason=f"{n} digits: shorter than a mode 1 (7) or mode 2 (6) value")
        return Content("invalid", reason=f"{n} digits: longer than a mode 1 value (7)")
    if n == 1 and syms[0].kind == "led_id":
        return Content("led_id", 3, led_id=syms[0].value)
    if n == 1 and syms[0].kind == "message":
        return Content("predefined", text=syms[0].text)
    if kinds == {"letter"}:
        return Content("text", text="".join(s.name for s in syms))
    return Content("invalid", reason="symbol kinds mixed: " + " ".join(names))


def _sensor_name(cb: Codebook, code: int) -> str | None:
    for s in cb.sensors:
        if s.code == code:
            return s.name
    return None
