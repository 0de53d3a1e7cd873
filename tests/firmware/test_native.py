"""The firmware's pure C++ logic (scheduler, timeline edges, Float5, script, telemetry, IMU, host link) under g++ with
AddressSanitizer and UBSan: `make firmware-test-native`."""

import re
import shutil
import subprocess

import pytest

from fwsim import NATIVE_RUNNER, ROOT, make


@pytest.mark.skipif(shutil.which("g++") is None or shutil.which("make") is None,
                    reason="g++ or make not found: native firmware tests need a host C++ compiler")
def test_native_unit_tests():
    make(NATIVE_RUNNER)  # built under fwsim's lock (pytest-xdist workers share build/firmware-native); run unlocked
    r = subprocess.run(["make", "-s", "firmware-test-native"], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    out = r.stdout + r.stderr
    m = re.search(r"^(\d+) passed, (\d+) failed$", out, re.M)
    assert m, f"no summary line from the native runner:\n{out}"
    assert r.returncode == 0 and m.group(2) == "0", out
    assert int(m.group(1)) >= 20, out


def test_mavlink_headers_up_to_date():
    """src/mavlink/ is what firmware/tools/gen_mavlink.py makes from pymavlink's common dialect."""
    import sys

    pytest.importorskip("pymavlink", reason="pymavlink not installed")
    r = subprocess.run([sys.executable, str(ROOT / "firmware" / "tools" / "gen_mavlink.py"), "--check"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
