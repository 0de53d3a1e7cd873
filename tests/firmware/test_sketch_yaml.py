"""The sketch's arduino-cli project file (issue 15.11) names the board the firmware is built for."""

import yaml

from fwsim import ROOT


def test_sketch_yaml_names_the_mega():
    doc = yaml.safe_load((ROOT / "firmware" / "arduino" / "npulse_tx" / "sketch.yaml").read_text())
    prof = doc["profiles"][doc["default_profile"]]
    assert prof["fqbn"].startswith("arduino:avr:mega")
    assert "cpu=atmega2560" in prof["fqbn"]  # the 1280 is the other Mega
    assert [p["platform"].split()[0] for p in prof["platforms"]] == ["arduino:avr"]
    assert doc["default_fqbn"] == prof["fqbn"]
    # the Makefile builds for the same MCU
    mk = (ROOT / "firmware" / "firmware.mk").read_text()
    assert "FW_MCU       := atmega2560" in mk and "FW_F_CPU     := 16000000L" in mk
