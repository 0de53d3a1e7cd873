"""EVT 3.0 decoder: every word type, time wrap, state across chunk boundaries, policies."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from _evhelpers import B, EVT3_HEADER, TH, TL, V8, V12, X, Y, ev, write_words
from npulse.host.events import EVENT_DTYPE, CorruptFileError, iter_events, read_events
from npulse.host.events.evt3 import EVT3, decode_evt3, read_evt3
from npulse.host.events.rawwords import geometry_record


def decode_words(words, splits=()):
    """Run the kernel directly over words cut at ``splits``; return events and counts."""
    words = np.array(words, dtype="<u2")
    words.flags.writeable = False  # as the readers pass them: one numba signature
    st = EVT3.make_state(0)
    cnt = np.zeros(len(EVT3.skipped) + len(EVT3.anomalies) + 1, dtype=np.int64)
    cnt[-1] = -1
    out = np.empty(12 * len(words) + 24, dtype=EVENT_DTYPE)
    n = 0
    bounds = [0, *splits, len(words)]
    for a, b in zip(bounds, bounds[1:]):
        part = words[a:b]
        pos = 0
        while pos < len(part):
            pos, n = decode_evt3(part, pos, a, out, n, len(out), st, cnt, geometry_record())
    names = EVT3.skipped + EVT3.anomalies
    return out[:n].copy(), {k: int(v) for k, v in zip(names, cnt)}, int(cnt[-1])


def test_single_events_and_time():
    got, c, first = decode_words([TH(1), TL(5), Y(10), X(3, 1), TL(6), X(4, 0)])
    assert np.array_equal(got, ev([(3, 10, 4096 + 5, 1), (4, 10, 4096 + 6, 0)]))
    assert first == -1 and not any(c.values())


def test_vectors_12_and_8_advance_base():
    words = [TH(0), TL(0), Y(2), B(100, 0), V12(0b101000000001), V8(0b10000001), B(7, 1),
             V12(0), V8(1)]
    got, c, _ = decode_words(words)
    want = [(100, 2, 0, 0), (109, 2, 0, 0), (111, 2, 0, 0), (112, 2, 0, 0), (119, 2, 0, 0),
            (19, 2, 0, 1)]
    assert np.array_equal(got, ev(want))


def test_addr_x_keeps_vector_base_and_polarity():
    got, _, _ = decode_words([TH(0), Y(0), B(10, 1), X(500, 0), V8(1)])
    assert np.array_equal(got, ev([(500, 0, 0, 0), (10, 0, 0, 1)]))


def test_time_high_wraps_past_2_24():
    words = [TH(4095), TL(4095), Y(0), X(0, 1), TH(0), TL(0), X(1, 1), TH(4095), TH(1), X(2, 1)]
    got, c, _ = decode_words(words)
    assert list(got["t"]) == [(1 << 24) - 1, 1 << 24, (2 << 24) + 4096]
    assert c["time_backwards"] == 0


def test_repeated_time_words_change_nothing():
    got, c, _ = decode_words([TH(5), TH(5), TL(1), TL(1), Y(0), X(0, 0), TH(5), X(1, 0)])
    assert list(got["t"]) == [5 * 4096 + 1] * 2 and not any(c.values())


def test_time_high_keeps_low_bits():
    got, _, _ = decode_words([TH(1), TL(7), Y(0), X(0, 0), TH(2), X(1, 0)])
    assert list(got["t"]) == [4096 + 7, 2 * 4096 + 7]


def test_small_step_back_is_kept_and_counted():
    got, c, first = decode_words([TH(10), Y(0), X(0, 0), TH(9), X(1, 0)])
    assert list(got["t"]) == [10 * 4096, 9 * 4096]
    assert c["time_backwards"] == 1 and first == 3


def test_time_low_going_down_is_not_a_wrap():
    got, _, _ = decode_words([TH(3), TL(4000), Y(0), X(0, 0), TL(5), X(1, 0)])
    assert list(got["t"]) == [3 * 4096 + 4000, 3 * 4096 + 5]


def test_skipped_words_counted_not_anomalies():
    words = [TH(0), Y(0), 0xA001, 0xE123, 0x7005, 0xF0FF, X(1, 1)]
    got, c, first = decode_words(words)
    assert len(got) == 1
    assert (c["ext_trigger"], c["others"], c["continued"]) == (1, 1, 2)
    assert first == -1


@pytest.mark.parametrize("typ", [0x1, 0x9, 0xB, 0xC, 0xD])
def test_unknown_words_skipped_and_counted(typ):
    got, c, first = decode_words([TH(0), Y(0), (typ << 12) | 0x123, X(1, 1)])
    assert len(got) == 1 and c["unknown_word"] == 1 and first == 2


def test_orphans_before_state_is_known():
    words = [Y(0), X(1, 1), TH(0), X(2, 0), V12(0b111), Y(3), X(4, 1), V8(0b11), B(0, 0), V8(1)]
    got, c, first = decode_words(words)
    # X before TIME_HIGH; V12 (3 events) and V8 (2) before VECT_BASE_X are orphans
    assert np.array_equal(got, ev([(2, 0, 0, 0), (4, 3, 0, 1), (0, 3, 0, 0)]))
    assert c["orphan_event"] == 1 + 3 + 2 and first == 1


def test_vector_past_x_2047_dropped_and_counted():
    got, c, _ = decode_words([TH(0), Y(0), B(2040, 1), V12(0xFFF)])
    assert list(got["x"]) == list(range(2040, 2048))
    assert c["out_of_range"] == 4


def test_system_type_bit_of_addr_y_ignored():
    got, _, _ = decode_words([TH(0), Y(5, sys=1), X(1, 0)])
    assert got["y"][0] == 5


def test_state_carried_across_every_split_point():
    words = [TH(4094), TL(17), Y(9), B(30, 1), V12(0xABC), V8(0x5A), X(7, 0), TH(4095), TL(3),
             Y(1), B(0, 0), V12(0xFFF), TH(2), X(5, 1), 0xA000, TL(9), V8(0xFF)]
    whole, cw, fw = decode_words(words)
    for i in range(1, len(words)):
        for j in range(i, len(words)):
            got, c, f = decode_words(words, splits=(i, j))
            assert np.array_equal(got, whole) and c == cw and f == fw


def test_file_reader_header_geometry_and_offsets(tmp_path):
    p = write_words(tmp_path / "a.raw", [TH(0), Y(0), 0x1000, X(1, 1)])
    events, meta = read_events(p)
    assert meta["format"] == "evt3" and meta["geometry"] == [1280, 720]
    assert meta["geometry_source"] == "header"
    assert meta["data_offset"] == len(EVT3_HEADER)
    assert meta["anomalies"]["unknown_word"] == 1
    assert meta["first_anomaly_offset"] == len(EVT3_HEADER) + 4
    with pytest.raises(CorruptFileError) as e:
        read_events(p, strict=True)
    assert e.value.offset == len(EVT3_HEADER) + 4
    assert str(e.value).startswith(f"{p}:byte {len(EVT3_HEADER) + 4}: ")


def test_trailing_partial_word_counted(tmp_path):
    p = write_words(tmp_path / "a.raw", [TH(0), Y(0), X(1, 1)], tail=b"\x01")
    events, meta = read_evt3(p)
    assert len(events) == 1
    assert meta["anomalies"]["truncated_tail_bytes"] == 1
    assert meta["first_anomaly_offset"] == len(EVT3_HEADER) + 6
    s = iter_events(p, chunk_events=16)
    assert np.array_equal(s.read_all(), events) and s.meta["anomalies"] == meta["anomalies"]
    with pytest.raises(CorruptFileError):
        read_evt3(p, strict=True)
    with pytest.raises(CorruptFileError):
        iter_events(p, chunk_events=16, strict=True).read_all()


def test_time_offset_header(tmp_path):
    hdr = b"% evt 3.0\n% npulse_time_offset_us 33554432\n% end\n"
    p = write_words(tmp_path / "a.raw", [TH(1), Y(0), X(1, 1)], header=hdr)
    events, _ = read_events(p)
    assert events["t"][0] == (1 << 25) + 4096


def test_header_without_end_line(tmp_path):
    p = write_words(tmp_path / "a.raw", [TH(0), Y(3), X(1, 1)], header=b"% evt 3.0\n")
    events, meta = read_events(p)
    assert meta["data_offset"] == 10 and len(events) == 1 and meta["geometry"] == [2, 4]
    assert meta["geometry_source"] == "inferred"


def test_chunked_stream_bounded_and_equal(tmp_path):
    from npulse.host.events.bench import synthetic_events
    from npulse.host.events.evt3write import write_evt3
    events = synthetic_events(60_000, seed=3)
    p = tmp_path / "s.raw"
    write_evt3(p, events)
    whole, meta = read_events(p)
    assert np.array_equal(whole, events)
    for ce in (16, 17, 1000, 4099):
        chunks = list(iter_events(p, chunk_events=ce))
        assert all(0 < len(c) <= ce for c in chunks)
        assert np.array_equal(np.concatenate(chunks), whole)


def test_chunk_events_minimum(tmp_path):
    p = write_words(tmp_path / "a.raw", [TH(0)])
    with pytest.raises(ValueError):
        iter_events(p, chunk_events=4)


def _reference_decode(words):
    """The table of this module's docstring word by word, in plain Python (events, counts, index of
    the first anomalous word): what the kernel's fast paths (a row and its event in one pass, vectors
    written whole) must give."""
    y = base = vpol = high = low = tbase = 0
    have_t = have_y = have_b = False
    out, c, first = [], dict.fromkeys(EVT3.skipped + EVT3.anomalies, 0), -1

    def anomaly(name, i, k=1):
        nonlocal first
        c[name] += k
        if first < 0:
            first = i

    for i, w in enumerate(int(v) for v in words):
        typ, t = w >> 12, tbase + low
        if typ == 0x2:
            if have_t and have_y:
                out.append((w & 0x7FF, y, t, (w >> 11) & 1))
            else:
                anomaly("orphan_event", i)
        elif typ in (0x4, 0x5):
            width, m = (12, w & 0xFFF) if typ == 0x4 else (8, w & 0xFF)
            for k in range(width):
                if m >> k & 1:
                    if not (have_t and have_y and have_b):
                        anomaly("orphan_event", i)
                    elif base + k < 2048:
                        out.append((base + k, y, t, vpol))
                    else:
                        anomaly("out_of_range", i)
            base += width
        elif typ == 0x6:
            low = w & 0xFFF
        elif typ == 0x0:
            y, have_y = w & 0x7FF, True
        elif typ == 0x3:
            base, vpol, have_b = w & 0x7FF, (w >> 11) & 1, True
        elif typ == 0x8:
            h = w & 0xFFF
            if have_t:
                if h < high:
                    if high - h > 2048:
                        tbase += 1 << 24
                    else:
                        anomaly("time_backwards", i)
                tbase += (h - high) << 12
            else:
                tbase, have_t = h << 12, True
            high = h
        elif typ == 0xA:
            c["ext_trigger"] += 1
        elif typ == 0xE:
            c["others"] += 1
        elif typ in (0x7, 0xF):
            c["continued"] += 1
        else:
            anomaly("unknown_word", i)
    return ev(out) if out else np.zeros(0, dtype=EVENT_DTYPE), c, first


_WORDS = st.one_of(
    st.tuples(st.integers(0, 1300), st.integers(0, 1300), st.integers(0, 1)).map(lambda a: [Y(a[0]), X(a[1], a[2])]),
    st.integers(0, 2047).map(lambda v: [Y(v)]), st.integers(0, 2047).map(lambda v: [X(v, v & 1)]),
    st.integers(0, 4095).map(lambda v: [TH(v)]), st.integers(0, 4095).map(lambda v: [TL(v)]),
    st.integers(0, 2047).map(lambda v: [B(v, v & 1)]), st.integers(0, 4095).map(lambda v: [V12(v)]),
    st.integers(0, 255).map(lambda v: [V8(v)]), st.sampled_from([[0xA000], [0xE000], [0x7000], [0x1000], [0xF000]]))


@settings(max_examples=150, deadline=None)
@given(st.lists(_WORDS, max_size=40).map(lambda ws: [w for p in ws for w in p]), st.data())
def test_kernel_is_the_word_table_at_any_split(words, data):
    """Random word streams, rich in rows with one event (the pair the kernel decodes in one pass),
    cut at any two points: the kernel gives the table's events, counts and first anomaly."""
    want, cw, fw = _reference_decode(words)
    i = data.draw(st.integers(0, len(words)))
    j = data.draw(st.integers(i, len(words)))
    got, c, f = decode_words(words, splits=(i, j))
    assert np.array_equal(got, want) and c == cw and f == fw
