"""Generated code: golden files equal the generator's output, the generated Python codec equals the
YAML codebook, and the C++ tables compile natively and hold the same numbers."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from npulse.protocol import codegen
from npulse.protocol.codebook import load_codebook
from npulse.protocol.generated import CODECS, HelloCodec, Paper90Codec

from protocol_fixtures import HELLO, PAPER90, ROOT

# the Makefile's CODEBOOKS: codebooks/*.yaml codebooks/examples/*.yaml codebooks/fast/*.yaml
CODEBOOK_ARGS = ["codebooks/paper-90.yaml", "codebooks/paper-90-checked.yaml", "codebooks/paper-90-auth.yaml",
                 "codebooks/paper-90-drones.yaml", "codebooks/examples/hello.yaml"] + sorted(
    str(p.relative_to(ROOT)) for p in (ROOT / "codebooks" / "fast").glob("*.yaml"))


def test_committed_files_are_current():
    files = codegen.generate(CODEBOOK_ARGS, "codebooks/paper-90.yaml", ROOT)
    assert codegen.stale(files, ROOT) == []
    for path, text in files.items():
        assert "DO NOT EDIT" in text.splitlines()[0] and ("codebooks/" in text.splitlines()[0])


@pytest.mark.parametrize("codec,path", [(Paper90Codec, PAPER90), (HelloCodec, HELLO)])
def test_generated_codec_equals_yaml(codec, path):
    cb = load_codebook(path)
    assert codec.codebook() == cb
    assert codec.FINGERPRINT == cb.fingerprint
    assert codec.PULSE_PERIOD_US == cb.link.t_p and codec.SYMBOL_OFF_US == cb.link.B
    assert codec.MESSAGE_GAP_US == cb.link.G and codec.REDUNDANCY == cb.link.redundancy
    for i, s in enumerate(cb.symbols):
        assert codec.pulses(s.name) == s.pulses
        assert codec.symbol_for_pulses(s.pulses) == s.name
        assert int(getattr(codec.Symbol, codegen.enum_name(cb, i))) == i
    assert CODECS[cb.name] is codec


def test_generated_codec_round_trip():
    tr = Paper90Codec.mode1_value("gyroscope", "x", 0.258)
    assert tr.per_led[0] == tuple("1142581")  # the paper's example 1142581
    result = Paper90Codec.decode(Paper90Codec.timeline([tr]).edges)
    assert {m.content.value for m in result.messages} == {0.258}


def test_drift_is_detected(tmp_path):
    for rel in CODEBOOK_ARGS:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / rel, tmp_path / rel)
    files = codegen.generate(CODEBOOK_ARGS, "codebooks/paper-90.yaml", tmp_path)
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    assert codegen.stale(files, tmp_path) == []
    yaml_path = tmp_path / "codebooks/paper-90.yaml"
    yaml_path.write_text(yaml_path.read_text().replace("pulses: 90}", "pulses: 91}"))
    again = codegen.generate(CODEBOOK_ARGS, "codebooks/paper-90.yaml", tmp_path)
    bad = codegen.stale(again, tmp_path)
    assert codegen.CPP_DIR / codegen.CPP_SOURCE in bad and codegen.PY_DIR / "paper_90.py" in bad


CPP_PROBE = r"""
#include <cstdio>
#include "npulse_codebook.h"
using namespace npulse::cb;
int main() {
  std::printf("%lu %lu %lu %lu %lu %u %u %u %016llx\n", (unsigned long)kPulsePeriodUs, (unsigned long)kPulseOnUs,
              (unsigned long)kSymbolOffUs, (unsigned long)kMessageGapUs, (unsigned long)kTransmissionGapUs,
              kRedundancy, kLeds, kSymbolCount, (unsigned long long)kFingerprint);
  for (unsigned i = 0; i < kSymbolCount; ++i) std::printf("%u ", NPULSE_READ_U8(&kPulses[i]));
  std::printf("\n%u %u %u %u %u\n", kDigitSymbol[0], kDigitSymbol[9], kLedIdSymbol[0], SYM_MSG_IMU_FAULT,
              SENSOR_GYROSCOPE);
  return 0;
}
"""


@pytest.mark.skipif(shutil.which("g++") is None, reason="g++ not installed")
def test_cpp_tables_compile_and_match(tmp_path, paper90):
    src = tmp_path / "probe.cpp"
    src.write_text(CPP_PROBE)
    gen = ROOT / codegen.CPP_DIR
    exe = tmp_path / "probe"
    subprocess.run(["g++", "-std=c++11", "-Wall", "-Werror", "-I", str(gen), str(src), str(gen / codegen.CPP_SOURCE),
                    "-o", str(exe)], check=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split("\n")
    L = paper90.link
    head = out[0].split()
    assert head == [str(v) for v in (L.t_p, L.t_on, L.B, L.G, L.G_T, L.redundancy, L.leds, paper90.N)] + [paper90.fingerprint]
    assert [int(v) for v in out[1].split()] == [s.pulses for s in paper90.symbols]
    idx = paper90.index_of
    assert [int(v) for v in out[2].split()] == [idx["0"], idx["9"], idx["LED_1"], idx["IMU_FAULT"], 1]
