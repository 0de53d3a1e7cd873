"""Planned slots -> protocol messages: ``Transmission``s (for the timeline) and host-link commands.

Both paths send the float32 value (``SourceValue.sent``): the host link carries f32, so the
timeline written by ``--sim`` is the one a transmitter fed over the serial link would produce.
Values beyond float5's range saturate (+/-9.99e9, or zero below 1e-9), as the firmware does. A mode-2
axis without a value is dark on both paths (SPEC Sect. 3 "Unavailable values").
"""

from __future__ import annotations

import math

from npulse.protocol import float5, messages
from npulse.protocol.codebook import Codebook
from npulse.protocol.hostlink import Cmd
from npulse.protocol.messages import Transmission

from .schedule import Planned, to_f32


def transmission_for(cb: Codebook, p: Planned, start_us: int | None = None) -> Transmission:
    if p.kind == "value1":
        v = p.values[0]
        tr = messages.mode1_value(cb, v.sensor, v.axis, v.sent, saturate=True, start_us=start_us)
    elif p.kind == "value2":
        tr = messages.mode2_values(cb, p.sensor, {v.axis: v.sent for v in p.values}, saturate=True,
                                   start_us=start_us)
    elif p.kind == "predefined":
        tr = messages.offline(cb, [p.text], 1, start_us=start_us)
    else:  # pragma: no cover - Planned is built by the scheduler only
        raise ValueError(f"unknown planned kind {p.kind!r}")
    return tr


def expected_value(v: float) -> float:
    """What a receiver decodes for ``v`` sent as f32: float5 of the float32 value."""
    return float5.decode(float5.encode(to_f32(v), saturate=True).digits)


def command_for(cb: Codebook, p: Planned) -> tuple[Cmd, dict]:
    """The host-link command (SPEC.md, Sect. 6) that makes the transmitter send ``p``."""
    if p.kind == "value1":
        v = p.values[0]
        return Cmd.SEND_VALUE1, dict(sensor=cb.sensor(v.sensor).code, axis=cb.axis_code(v.axis), value=v.sent)
    if p.kind == "value2":
        vals = {v.axis: v.sent for v in p.values}  # an axis without a value: NaN, its LED stays dark
        return Cmd.SEND_VALUE3, dict(sensor=cb.sensor(p.sensor).code, x=vals.get("x", math.nan),
                                     y=vals.get("y", math.nan), z=vals.get("z", math.nan))
    if p.kind == "predefined":
        sym = cb.message_by_text(p.text)
        if sym is None:  # spelled text: raw symbols on all LEDs
            names = messages.spell(cb, p.text)
            return Cmd.SEND_SYMBOLS, dict(led_mask=(1 << cb.link.leds) - 1, count=len(names),
                                          symbols=[cb.index_of[n] for n in names])
        return Cmd.SEND_PREDEFINED, dict(mode=1, count=1, symbols=[cb.index_of[sym.name]])
    raise ValueError(f"unknown planned kind {p.kind!r}")  # pragma: no cover
