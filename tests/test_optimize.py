"""Optimized dynamic N-pulse: counts by frequency, unique decodability, corpora, the real log."""

from __future__ import annotations

import pytest

from npulse.host.corpus import CorpusError, load_corpus
from npulse.protocol import messages
from npulse.protocol.codebook import parse_codebook
from npulse.protocol.decoder import decode_edges
from npulse.protocol.errors import EncodeError
from npulse.protocol.optimize import dump_codebook, mean_message_us, optimize
from npulse.protocol.schemes import optimized_counts
from npulse.protocol.timeline import build_timeline

from protocol_fixtures import ROOT

TLOG = ROOT / "tests" / "data" / "mavlink" / "ardusub_rov_real.tlog"


def test_counts_follow_frequency(hello):
    corpus = [tuple("LLLO"), tuple("HE")]
    new = optimize(hello, corpus)
    assert new.symbol("L").pulses == 1
    # ties (E, O, H: once each) keep their original order E (2) < O (7) < H (10)
    assert [new.symbol(c).pulses for c in "EOH"] == [2, 3, 4]
    counts = sorted(s.pulses for s in new.symbols)
    assert counts == list(range(1, hello.N + 1))
    parse_codebook(dump_codebook(new), "opt.yaml")


def test_optimized_scheme_needs_weights(paper90):
    with pytest.raises(EncodeError, match="no symbol weights"):
        optimized_counts(paper90)


def test_optimized_scheme_round_trip(paper90):
    new = optimize(paper90, [tuple("4258111")] * 5)
    tr = messages.mode1_value(new, "gyroscope", "x", 0.258)
    tl = build_timeline(new, [tr], "optimized")
    result = decode_edges(new, tl.edges, "optimized")
    assert all(m.status == "ok" and m.content.value == 0.258 for m in result.messages)
    assert new.symbol("1").pulses == 1  # '1' is the most frequent symbol of that corpus


def test_text_corpus(tmp_path, paper90):
    path = tmp_path / "c.txt"
    path.write_text("# comment\nLow battery\ngyroscope x 0.258\n-12.5\nHELLO\n")
    corpus = load_corpus(paper90, path)
    assert corpus == [("LOW_BATTERY",), tuple("1142581"), tuple("21251"), tuple("HELLO")]


def test_text_corpus_error_names_line(tmp_path, paper90):
    path = tmp_path / "c.txt"
    path.write_text("Low battery\nhello world!\n")
    with pytest.raises(CorpusError, match=r"c.txt:2:"):
        load_corpus(paper90, path)


def test_real_log_corpus_makes_messages_shorter(paper90):
    corpus = load_corpus(paper90, TLOG, limit=3000)
    assert len(corpus) == 3000 and all(len(m) == 7 for m in corpus)
    new = optimize(paper90, corpus)
    before, after = mean_message_us(paper90, corpus), mean_message_us(new, corpus)
    assert after < before
    assert {s.kind for s in new.symbols[:10]} == {"digit"}  # telemetry is digits: they get 1..10 pulses
