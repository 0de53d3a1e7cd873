"""The % header: fields, end line, geometry sources."""

import io

import pytest

from npulse.host.events.rawheader import encoding, geometry, read_header


def hdr(text: bytes):
    f = io.BytesIO(text + b"\x00\x00")
    return read_header(f, "mem")


@pytest.mark.parametrize("text,geo,src", [
    (b"% format EVT3;height=720;width=1280\n", (1280, 720), "header"),
    (b"% geometry 640x480\n", (640, 480), "header"),
    (b"% Width 304\n% Height 240\n", (304, 240), "header"),
    (b"% plugin_name hal_plugin_gen3_fx3\n", (640, 480), "sensor"),
    (b"% plugin_name hal_plugin_imx636_evk4\n", (1280, 720), "sensor"),
    (b"% sensor_generation 4.2\n", (1280, 720), "sensor"),
    (b"% sensor_name GenX320\n", (320, 320), "sensor"),
    (b"% format EVT3;height=abc\n% geometry 0x5\n", None, None),
])
def test_geometry_sources(text, geo, src):
    assert geometry(hdr(text)) == (geo, src)


def test_fields_end_and_offset():
    h = hdr(b"% evt 3.0\n% a b c\n% end\n% not header\n")
    assert h.fields == {"evt": "3.0", "a": "b c"} and h.ended
    assert h.data_offset == len(b"% evt 3.0\n% a b c\n% end\n")
    assert encoding(h) == "evt3"
    assert encoding(hdr(b"% format EVT2;width=1\n")) == "evt2"
    assert encoding(hdr(b"% evt 2.1\n")) == "evt21"
    assert encoding(hdr(b"% date now\n")) is None
