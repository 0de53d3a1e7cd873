"""Authentication (issue 13 item 4; SPEC.md 1, Authentication; protocol/auth.py): the counter and
truncated HMAC-SHA-256 tag on every copy, ``unauthenticated`` for a good frame with a bad tag,
``replayed`` for a counter accepted before, the key file, the YAML option."""

from __future__ import annotations

import hashlib
import hmac
import random
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from npulse.protocol import auth, check, messages, timeline
from npulse.protocol.codebook import load_codebook, parse_codebook
from npulse.protocol.decoder import decode_edges
from npulse.protocol.errors import CodebookError, EncodeError

ROOT = Path(__file__).resolve().parents[1]
CB = load_codebook(ROOT / "codebooks" / "paper-90-auth.yaml")
KEY = bytes.fromhex("8f" * 16 + "3a" * 16)
A = CB.link.auth


def _decode(edges, key=KEY, **kw):
    return decode_edges(CB, edges, auth=auth.Verifier(key), **kw)


def test_paper_codebooks_keep_their_fingerprints():
    # the option is fingerprinted only when present: paper-90 and paper-90-checked (with its per-kind
    # modulus, issue 13) are as they are without it
    assert load_codebook(ROOT / "codebooks" / "paper-90.yaml").fingerprint == "cd0160714ff9cd85"
    assert load_codebook(ROOT / "codebooks" / "paper-90-checked.yaml").fingerprint == "ceae1143ca47396d"
    assert CB.fingerprint not in ("cd0160714ff9cd85", "ceae1143ca47396d")
    assert A == auth.AuthParams(24, 24, 3) and A.symbols == 16


def test_tag_is_hmac_sha256_truncated():
    counts = [6, 6, 9, 7, 10, 13, 6]
    m = bytes.fromhex(CB.fingerprint) + (77).to_bytes(4, "big") + bytes([7]) + bytes(counts)
    assert auth.mac_input(CB.fingerprint, 77, counts) == m
    full = hmac.new(KEY, m, hashlib.sha256).digest()
    assert auth.tag(KEY, A, CB.fingerprint, 77, counts) == int.from_bytes(full[:3], "big")
    extra = auth.auth_counts(KEY, A, CB.fingerprint, 77, counts)
    assert len(extra) == 16 and all(1 <= c <= 8 for c in extra)
    assert extra[:8] == [1, 1, 1, 1, 1, 2, 2, 6]  # 77 = 0o115 in 8 octal digits, + 1 pulse each


def _signed_timeline(trs, key=KEY, counter=0):
    signed, nxt = auth.sign_transmissions(CB, trs, key, counter)
    return timeline.build_timeline(CB, signed), signed, nxt


def test_round_trip_ok_with_counter_shared_by_identical_leds():
    trs = [messages.mode1_value(CB, "gyroscope", "x", 0.258), messages.mode2_values(CB, "accelerometer", (1, 2, 3)),
           messages.mode3_ids(CB)]
    tl, signed, nxt = _signed_timeline(trs)
    assert nxt == 1 + 4 + 4  # mode 1: one counter for the 4 LEDs; then one per distinct message
    r = _decode(tl.edges)
    assert all(m.status == "ok" for m in r.messages), [(m.status, m.reason) for m in r.messages]
    assert [m.counter for m in r.messages] == [0, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8]
    assert [m.symbols for m in r.messages[:4]] == [trs[0].per_led[0]] * 4  # auth symbols stripped
    # every copy carries data + 16 auth symbols + the check symbol, and the check covers them all
    c = r.copies[0]
    assert len(c.counts) == 7 + 16 + 1 and check.verify(list(c.counts), 29) is None


@pytest.mark.parametrize("key", [bytes(32), None, KEY[:-1] + b"\x00"])
def test_wrong_or_missing_key_is_unauthenticated_never_ok(key):
    tl, _, _ = _signed_timeline([messages.mode1_value(CB, "battery", 1, 11.1)])
    r = _decode(tl.edges, key=key)
    assert r.messages and {m.status for m in r.messages} == {"unauthenticated"}
    assert all(c.status == "unauthenticated" for c in r.copies)


def _forged_edges(names, start, counter, tag_counts):
    """One LED's R copies of ``names`` with this counter and these tag symbols (check recomputed:
    a well-formed frame)."""
    b = A.bits_per_symbol
    cnt = [((counter >> (b * (7 - i))) & 7) + 1 for i in range(8)]
    full = tuple(names) + tuple(CB.by_pulses[c].name for c in cnt + list(tag_counts))
    tr = messages.Transmission(tuple(full if led == 0 else () for led in range(CB.link.leds)), start_us=start)
    return timeline.build_timeline(CB, [tr]).edges[0]


@settings(max_examples=60, deadline=None)
@given(st.sampled_from([s.name for s in CB.symbols if s.kind == "message"]),
       st.integers(0, 2 ** 24 - 1), st.lists(st.integers(1, 8), min_size=8, max_size=8))
def test_a_spoofer_without_the_key_is_never_ok(name, counter, tag_counts):
    want = auth.auth_counts(KEY, A, CB.fingerprint, counter, [CB.symbol(name).pulses])[8:]
    e = _forged_edges([name], 0, counter, tag_counts)
    r = _decode([e])
    status = {m.status for m in r.messages}
    assert status == ({"ok"} if tag_counts == want else {"unauthenticated"})


def test_replayed_transmission_is_rejected_and_counted():
    trs = [messages.mode1_value(CB, "gyroscope", "x", 0.5), messages.offline(CB, ["Landing"], mode=1)]
    signed, _ = auth.sign_transmissions(CB, trs, KEY)
    tl = timeline.build_timeline(CB, signed + [signed[0]])  # the first transmission again: a recording replayed
    guard = auth.ReplayGuard.for_codebook(CB)
    r = _decode(tl.edges, replay=guard)
    st_ = [(m.counter, m.status) for m in r.messages]
    assert st_ == [(0, "ok")] * 4 + [(1, "ok")] * 4 + [(0, "replayed")] * 4, st_
    assert guard.accepted == 2 and guard.replayed == 4
    # the guard's state carries over: the same recording played again an hour later is all replayed
    r2 = _decode([e + 3_600_000_000 for e in tl.edges], replay=guard)
    assert {m.status for m in r2.messages} == {"replayed"} and guard.replayed == 16


def test_replay_guard_window_and_out_of_order():
    g = auth.ReplayGuard(same_us=100, window=4)
    assert g.check(10, 0, ("A",)) is None
    assert g.check(8, 1000, ("B",)) is None  # late but within the window, not seen: accepted
    assert g.check(10, 50, ("A",)) is None  # the same message (another LED of the transmission)
    assert "accepted before" in g.check(10, 5000, ("A",))
    assert "accepted before" in g.check(10, 60, ("C",))
    assert "below the highest" in g.check(6, 6000, ("D",))
    assert g.replayed == 3 and g.accepted == 2


def test_sign_limits():
    with pytest.raises(EncodeError, match="at most 11 symbols"):
        auth.sign_names(CB, ["A"] * 12, KEY, 0)
    with pytest.raises(EncodeError, match="does not fit 24 bits"):
        auth.sign_names(CB, ["A"], KEY, 2 ** 24)
    with pytest.raises(EncodeError, match="32"):
        auth.sign_names(CB, ["A"], KEY[:16], 0)


def test_key_file(tmp_path):
    p = tmp_path / "k.hex"
    p.write_text("# npulse key\n\n" + KEY.hex() + "\n")
    assert auth.read_key_file(p) == KEY
    p.write_text("# x\n" + KEY.hex()[:-2] + "\n")
    with pytest.raises(auth.KeyFileError, match=r"k.hex:2: expected 64 hex digits"):
        auth.read_key_file(p)
    p.write_text(KEY.hex() + "\n" + KEY.hex() + "\n")
    with pytest.raises(auth.KeyFileError, match=r"k.hex:2: a second key"):
        auth.read_key_file(p)
    p.write_text("# nothing\n")
    with pytest.raises(auth.KeyFileError, match="no key"):
        auth.read_key_file(p)
    with pytest.raises(auth.KeyFileError, match="cannot read"):
        auth.read_key_file(tmp_path / "missing")


def _yaml_with(auth_block: str) -> str:
    text = (ROOT / "codebooks" / "paper-90-checked.yaml").read_text()
    return text.replace("  check_modulus: 29", "  check_modulus: 29\n" + auth_block, 1)


@pytest.mark.parametrize("block, msg", [
    ("  auth: {tag_bits: 25, counter_bits: 24}\n", "multiple of bits_per_symbol"),
    ("  auth: {tag_bits: 24}\n", "lacks required key 'counter_bits'"),
    ("  auth: {tag_bits: 24, counter_bits: 24, colour: 1}\n", "unknown key 'colour'"),
    ("  auth: {tag_bits: 4, counter_bits: 24}\n", "must be >= 8"),
    ("  auth: {tag_bits: 51, counter_bits: 30}\n", "no room for data"),
])
def test_yaml_errors_name_the_line(block, msg):
    with pytest.raises(CodebookError, match=msg) as ei:
        parse_codebook(_yaml_with(block), "x.yaml")
    assert "x.yaml:" in str(ei.value)


def test_yaml_needs_symbols_for_every_value():
    text = _yaml_with("  auth: {tag_bits: 24, counter_bits: 24, bits_per_symbol: 3}\n")
    text = text.replace("{name: LED_4, kind: led_id, pulses: 4}", "{name: LED_4, kind: led_id, pulses: 95}")
    with pytest.raises(CodebookError, match=r"symbols of 1..8 pulses.*\[4\]"):
        parse_codebook(text, "x.yaml")


def test_generated_codec_carries_auth():
    from npulse.protocol.generated import CODECS

    codec = CODECS["paper-90-auth"]
    assert codec.AUTH == {"tag_bits": 24, "counter_bits": 24, "bits_per_symbol": 3}
    assert codec.codebook().link.auth == A and codec.codebook().fingerprint == CB.fingerprint


def test_random_messages_round_trip():
    rnd = random.Random(1304)
    trs = []
    for _ in range(6):
        names = [rnd.choice("ABCDEFGHIJKLMNOPQRSTUVWXYZ") for _ in range(rnd.randint(1, 11))]
        trs.append(messages.Transmission(tuple(tuple(names) for _ in range(CB.link.leds))))
    tl, _, _ = _signed_timeline(trs, counter=4000)
    r = _decode(tl.edges)
    assert [m.status for m in r.messages] == ["ok"] * 24
    assert [m.counter for m in r.messages[::4]] == list(range(4000, 4006))
    assert all(np.all(np.diff(e) > 0) for e in tl.edges)


def test_encode_cli_signs_with_the_key_file(tmp_path, capsys):
    from npulse.host.cli import main

    key = tmp_path / "k.hex"
    key.write_text(KEY.hex() + "\n")
    out = tmp_path / "t.csv"
    assert main(["encode", "--codebook", "paper-90-auth", "--mode", "1", "--message", "Landing", "--key-file",
                 str(key), "--counter", "77", "--timeline", str(out)]) == 0
    edges = timeline.read_edges_csv(out, CB.link.leds)
    r = _decode(edges)
    assert [(m.status, m.counter, m.symbols) for m in r.messages] == [("ok", 77, ("LANDING",))] * 4
    assert main(["encode", "--codebook", "paper-90-auth", "--mode", "1", "--message", "Landing"]) != 0
    assert "give --key-file" in capsys.readouterr().err


def test_simulated_transmitter_signs_truth_keeps_the_data():
    from npulse.host.sim.engine import World

    w = World("indoor-dark", seed=5, duration_s=3.0, codebook=CB, auth_key=KEY)
    truth = w.truth()
    sent = [tuple(m) for tr in truth["transmissions"] for m in tr["per_led"] if m]
    assert sent and all(len(m) <= auth.max_data_symbols(CB) for m in sent)
    assert all(c["symbols"] == tr["per_led"][c["led"]] for tr in truth["transmissions"] for c in tr["copies"])
    r = _decode(w.edges)
    done = [m for m in r.messages if m.status == "ok"]
    assert done and [m.counter for m in done] == sorted(m.counter for m in done)
    assert {m.symbols for m in done} <= set(sent)
    assert {m.status for m in _decode(w.edges, key=bytes(32)).messages} <= {"unauthenticated", "incomplete"}


def test_optimized_and_ascii_schemes_are_refused():
    with pytest.raises(EncodeError, match="optimized scheme"):
        timeline.build_timeline(CB, [messages.mode3_ids(CB)], "optimized")
    with pytest.raises(EncodeError, match="ASCII"):
        decode_edges(CB, [np.array([0, 1000])], "ascii")
