"""EVT 2.0 decoder: word types, time high wrap, policies."""

import numpy as np
import pytest

from _evhelpers import CD, EVT2_HEADER, TH2, ev, write_words
from npulse.host.events import CorruptFileError, iter_events, read_events
from npulse.host.events.evt2write import write_evt2


def raw2(tmp_path, words, **kw):
    return write_words(tmp_path / "a.raw", words, header=EVT2_HEADER, dtype="<u4", **kw)


def test_cd_words_and_time(tmp_path):
    p = raw2(tmp_path, [TH2(10), CD(5, 7, 3, 1), CD(2047, 2047, 63, 0)])
    events, meta = read_events(p)
    assert meta["format"] == "evt2"
    assert np.array_equal(events, ev([(5, 7, 643, 1), (2047, 2047, 703, 0)]))


def test_wrap_backwards_orphans_and_skipped(tmp_path):
    top = (1 << 28) - 1
    words = [CD(1, 1, 0, 1), TH2(top), CD(0, 0, 63, 1), TH2(0), CD(1, 0, 0, 0), TH2(5), TH2(4),
             CD(2, 0, 0, 0), 0xA0000001, 0xE0000000, 0xF0000000, 0x30000000]
    events, meta = read_events(raw2(tmp_path, words))
    assert list(events["t"]) == [(top << 6) + 63, 1 << 34, (1 << 34) + 4 * 64]
    assert meta["anomalies"]["orphan_event"] == 1
    assert meta["anomalies"]["time_backwards"] == 1
    assert meta["anomalies"]["unknown_word"] == 1
    assert meta["skipped"] == {"ext_trigger": 1, "others": 1, "continued": 1}
    assert meta["first_anomaly_offset"] == len(EVT2_HEADER)


def test_partial_word_and_strict(tmp_path):
    p = raw2(tmp_path, [TH2(1), CD(1, 1, 1, 1)], tail=b"\x00\x01\x02")
    events, meta = read_events(p)
    assert len(events) == 1 and meta["anomalies"]["truncated_tail_bytes"] == 3
    assert meta["first_anomaly_offset"] == len(EVT2_HEADER) + 8
    with pytest.raises(CorruptFileError):
        read_events(p, strict=True)


def test_writer_round_trip_and_chunks(tmp_path):
    rng = np.random.default_rng(1)
    n = 20000
    e = ev([])
    e = np.zeros(n, dtype=e.dtype)
    e["x"] = rng.integers(0, 2048, n)
    e["y"] = rng.integers(0, 2048, n)
    e["t"] = np.cumsum(rng.integers(0, 5000, n))
    e["p"] = rng.integers(0, 2, n)
    p = tmp_path / "w.raw"
    write_evt2(p, e)
    got, meta = read_events(p)
    assert np.array_equal(got, e) and meta["geometry_source"] == "header"
    assert np.array_equal(np.concatenate(list(iter_events(p, chunk_events=333))), e)
