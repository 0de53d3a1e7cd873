"""Event sources behind one interface: ROS 2 bags (rosbags), stdin EVT 3.0, dv:// (dv-processing), metavision:."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, strategies as st

from _livehelpers import PAPER90_YAML, decode_json, free_tcp_port, make_scene, npulse
from npulse.host.events.dtype import make_events
from npulse.host.events.open import write_events
from npulse.host.sources import LiveBuffer, SourceError, open_source, source_kind
from npulse.host.sources.words import WordDecoder, WordEncoder

TOPIC = "/event_camera/events"


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("live")
    sent, ev, path = make_scene(tmp)
    msgs, _ = decode_json(["decode", path, "--codebook", PAPER90_YAML, "--json"])
    assert sum(m["status"] == "ok" for m in msgs) >= 10  # the recording decodes
    return tmp, ev, path, msgs


def _read_all(spec, **kw) -> np.ndarray:
    with open_source(spec, **kw) as s:
        parts = list(s)
    return np.concatenate(parts)


@pytest.mark.parametrize("encoding,storage", [("evt3", "mcap"), ("evt2", "sqlite3"), ("dvs", "mcap")])
def test_rosbag_round_trip_is_bit_identical_and_decodes_the_same(scene, encoding, storage):
    pytest.importorskip("rosbags", reason="the extra 'live' (rosbags) is not installed")
    tmp, ev, path, msgs = scene
    bag = tmp / f"bag_{encoding}_{storage}"
    rc, so, se = npulse(["export", path, "-o", bag, "--topic", TOPIC, "--encoding", encoding, "--storage", storage,
                         "--json"])
    assert rc == 0, se
    info = json.loads(so)
    assert info["events"] == len(ev) and info["messages"] > 100
    got = _read_all(bag, topic=TOPIC)
    assert got.dtype == ev.dtype and np.array_equal(got, ev)
    # the storage file itself opens too
    ext = ".mcap" if storage == "mcap" else ".db3"
    assert np.array_equal(_read_all(next(bag.glob(f"*{ext}"))), ev)
    got_msgs, summary = decode_json(["decode", bag, "--topic", TOPIC, "--codebook", PAPER90_YAML, "--json"])
    assert got_msgs == msgs
    assert summary["stats"]["events"] == len(ev)


def test_rosbag_wrong_topic_names_the_topics(scene):
    pytest.importorskip("rosbags", reason="the extra 'live' (rosbags) is not installed")
    tmp, ev, path, _ = scene
    bag = tmp / "bag_topics"
    assert npulse(["export", path, "-o", bag, "--topic", TOPIC])[0] == 0
    with pytest.raises(SourceError, match=r"no event topic '/nope'.*/event_camera/events"):
        open_source(bag, topic="/nope")
    rc, _, se = npulse(["decode", bag, "--topic", "/nope", "--codebook", PAPER90_YAML])
    assert rc == 1 and "npulse decode: error:" in se and "/event_camera/events" in se
    rc, _, se = npulse(["export", path, "-o", bag, "--topic", TOPIC])
    assert rc == 1 and "exists" in se


def test_rosbag_unknown_encoding_is_counted_and_skipped(tmp_path):
    pytest.importorskip("rosbags", reason="the extra 'live' (rosbags) is not installed")
    from rosbags.rosbag2 import StoragePlugin, Writer

    from npulse.host.sources.rosbag import EVENT_PACKET, typestore

    ts = typestore()
    Header, Time = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    ev = make_events([1, 2], [3, 4], [10, 20], [1, 0])
    good = np.frombuffer(WordEncoder("evt3").encode(ev), np.uint8)
    bag = tmp_path / "bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection(TOPIC, EVENT_PACKET, typestore=ts)
        for i, (enc, data) in enumerate([("mono", np.zeros(8, np.uint8)), ("evt3", good)]):
            msg = ts.types[EVENT_PACKET](header=Header(stamp=Time(sec=0, nanosec=i), frame_id="c"), height=8,
                                         width=8, seq=i, time_base=0, encoding=enc, is_bigendian=False, events=data)
            w.write(conn, i, ts.serialize_cdr(msg, EVENT_PACKET))
    with open_source(bag) as s:
        got = np.concatenate(list(s))
        assert s.meta["anomalies"]["bad_encoding"] == 1 and s.meta["messages"] == 2
    assert np.array_equal(got, ev)  # the 'mono' packet skipped, the evt3 one decoded


@given(st.lists(st.integers(1, 400), min_size=1, max_size=30), st.sampled_from(["evt3", "evt2"]))
def test_word_stream_cut_anywhere_decodes_the_same(cuts, fmt):
    rng = np.random.default_rng(len(cuts))
    n = 3000
    ev = make_events(rng.integers(0, 1280, n), rng.integers(0, 720, n), np.sort(rng.integers(0, 50_000_000, n)),
                     rng.integers(0, 2, n))
    data = WordEncoder(fmt).encode(ev)
    dec, parts, pos = WordDecoder(fmt), [], 0
    for c in cuts * 50:
        parts.append(dec.feed(data[pos:pos + c]))
        pos += c
    parts.append(dec.feed(data[pos:]))
    assert np.array_equal(np.concatenate(parts), ev)
    assert not any(dec.anomalies.values())


def test_stdin_evt3_pipe_decodes_like_the_file(scene):
    tmp, ev, path, msgs = scene
    raw = tmp / "events.raw"
    write_events(raw, ev)
    with open(raw, "rb") as f:
        p = subprocess.run([sys.executable, "-m", "npulse.host.cli", "decode", "-", "--codebook", str(PAPER90_YAML),
                            "--json"], stdin=f, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    lines = [json.loads(x) for x in p.stdout.splitlines()]
    assert lines[:-1] == msgs and lines[-1]["stats"]["events"] == len(ev)
    # without a header: EVT 3.0 words as they come (here: the file's words after its header)
    head, body = raw.read_bytes().split(b"% end\n", 1)  # our writer always closes its header
    assert head.startswith(b"% evt 3.0")
    p = subprocess.run([sys.executable, "-m", "npulse.host.cli", "decode", "-", "--codebook", str(PAPER90_YAML),
                        "--json"], input=body, capture_output=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert [json.loads(x) for x in p.stdout.splitlines()][:-1] == msgs


def test_source_kinds_and_spec_errors(tmp_path):
    assert source_kind("-") == "stdin" and source_kind("dv://h:1") == "dv"
    assert source_kind("metavision:") == "metavision" and source_kind("x.mcap") == "rosbag"
    assert source_kind("x.raw") == "file"
    with pytest.raises(SourceError, match="dv://HOST:PORT"):
        open_source("dv://nowhere")
    with pytest.raises(SourceError, match="--topic applies to ROS 2 bags only"):
        open_source("x.raw", topic="/t")


def test_live_buffer_drops_oldest_and_counts():
    class Quiet:
        meta: dict = {}

        def __iter__(self):
            return iter(())

        def close(self):
            pass

    buf = LiveBuffer(Quiet(), max_events=10)
    buf.thread.join()
    chunks = [make_events([i] * 4, [0] * 4, [i * 10] * 4, [1] * 4) for i in range(5)]
    for c in chunks:
        buf.put(c)
    got = list(buf)
    # 20 events into a buffer of 10: the three oldest chunks went, the two newest stayed (one read)
    assert len(got) == 1 and got[0]["x"].tolist() == [3] * 4 + [4] * 4 and buf.stats["reads"] == 1
    assert buf.stats["dropped_chunks"] == 3 and buf.stats["dropped_events"] == 12
    assert buf.stats["received_events"] == 20 and buf.stats["max_buffered_events"] == 8


def _replay(path, port, *extra):
    p = subprocess.Popen([sys.executable, "-m", "npulse.host.cli", "replay", str(path), "--to",
                          f"dv://127.0.0.1:{port}", "--json", *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    line = p.stdout.readline()  # readiness line
    assert line.startswith("listening on dv://"), p.stderr.read()
    return p


def test_dv_network_stream_live_decode(scene):
    pytest.importorskip("dv_processing")
    tmp, ev, path, msgs = scene
    port = free_tcp_port()
    # dv-processing's own NetworkWriter sends (npulse's reader reads); 20 ms packets paced at 10x
    p = _replay(path, port, "--batch-us", "20000", "--realtime", "--speed", "10", "--writer", "dv-processing")
    try:
        got, summary = decode_json(["decode", f"dv://127.0.0.1:{port}", "--codebook", PAPER90_YAML, "--json"])
        out, err = p.communicate(timeout=120)
    finally:
        p.kill()
    assert p.returncode == 0, err
    sent = json.loads(out)
    assert sent["events"] == len(ev) and sent["drained"] and sent["finished"]  # every byte acked, then FIN
    assert sent["writer"] == "dv-processing"
    assert summary["stats"]["events"] == len(ev)
    assert got == msgs


def test_metavision_source_needs_openeb():
    try:
        import metavision_core  # noqa: F401
    except ImportError:
        with pytest.raises(SourceError, match="OpenEB"):
            open_source("metavision:")
        pytest.skip("OpenEB's Python bindings (metavision_core) are not installed: not on PyPI")


@given(st.binary(max_size=4000), st.sampled_from(["evt3", "evt2"]), st.integers(1, 64))
def test_word_decoder_random_bytes_never_crash(data, fmt, cut):
    dec = WordDecoder(fmt)
    parts = [dec.feed(data[i:i + cut]) for i in range(0, len(data), cut)]
    ev = np.concatenate(parts) if parts else np.empty(0)
    if len(ev):
        assert int(ev["x"].min()) >= 0 and int(ev["x"].max()) < 2048 and set(np.unique(ev["p"])) <= {0, 1}
    ws = 2 if fmt == "evt3" else 4
    assert dec.words == len(data) // ws and dec.anomalies.get("truncated_tail_bytes", 0) == len(data) % ws
