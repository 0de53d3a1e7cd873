"""Hypothesis strategies: random valid codebooks and random transmissions for them."""

from __future__ import annotations

import string

from hypothesis import strategies as st

from npulse.protocol import messages
from npulse.protocol.codebook import Codebook, Link, Sensor, Symbol, parse_codebook
from npulse.protocol.optimize import dump_codebook


@st.composite
def codebooks(draw, min_leds: int = 1) -> Codebook:
    t_p = draw(st.sampled_from([1000, 2000, 4000]))
    t_on = draw(st.sampled_from([0.3, 0.5, 0.7])) * t_p
    B = draw(st.integers(3, 8))
    G = B + draw(st.integers(3, 15))
    G_T = G + draw(st.integers(5, 40))
    leds = draw(st.integers(min_leds, 6))
    link = Link(t_p, int(t_on), B, G, G_T, draw(st.integers(1, 4)), leds, 0.3)
    letters = draw(st.lists(st.sampled_from(string.ascii_uppercase), min_size=1, max_size=8, unique=True))
    n_msgs = draw(st.integers(0, 6))
    names: list[tuple[str, str, str | None]] = [(f"LED_{k}", "led_id", None) for k in range(1, leds + 1)]
    names += [(str(d), "digit", None) for d in range(10)]
    names += [(f"MSG_{i}", "message", f"Status {i} ok") for i in range(n_msgs)]
    names += [(c, "letter", None) for c in letters]
    pool = draw(st.permutations(list(range(1, len(names) + 16))))
    symbols = tuple(Symbol(n, k, p, t) for (n, k, t), p in zip(draw(st.permutations(names)), pool))
    sensors = (Sensor(1, "gyroscope", "rad/s"), Sensor(2, "accelerometer", "m/s^2"), Sensor(7, "battery", "V"))
    modes = tuple(m for m in (1, 2, 3) if m != 2 or leds >= 4)
    cb = Codebook("random", link, symbols, sensors, ((1, "x"), (2, "y"), (3, "z")), modes)
    return parse_codebook(dump_codebook(cb), "random.yaml")  # exercises the writer and the validator


values = st.one_of(st.floats(min_value=1e-9, max_value=9.99e9), st.floats(min_value=-9.99e9, max_value=-1e-9),
                   st.just(0.0))


@st.composite
def transmissions(draw, cb: Codebook) -> messages.Transmission:
    kinds = ["mode1", "mode3", "offline"] + (["mode2", "offline2"] if 2 in cb.modes else [])
    kind = draw(st.sampled_from(kinds))
    sensor = draw(st.sampled_from([s.name for s in cb.sensors]))
    if kind == "mode1":
        return messages.mode1_value(cb, sensor, draw(st.sampled_from("xyz")), draw(values))
    if kind == "mode2":
        return messages.mode2_values(cb, sensor, [draw(values) for _ in range(3)])
    if kind == "mode3":
        return messages.mode3_ids(cb)
    words = [_word(draw, cb) for _ in range(1 if kind == "offline" else draw(st.integers(1, cb.link.leds)))]
    return messages.offline(cb, words, mode=1 if kind == "offline" else 2)


def _word(draw, cb: Codebook) -> str:
    pre = [s.text for s in cb.symbols if s.kind == "message"]
    letters = [s.name for s in cb.symbols if s.kind == "letter"]
    if pre and draw(st.booleans()):
        return draw(st.sampled_from(pre))
    return "".join(draw(st.lists(st.sampled_from(letters), min_size=1, max_size=6)))
