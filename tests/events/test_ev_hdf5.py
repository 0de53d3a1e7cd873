"""Prophesee HDF5: refused with a reason unless h5py can read CD/events."""

import numpy as np
import pytest

from npulse.host.events import EVENT_DTYPE, UnsupportedFormatError, read_events


def test_hdf5_refused_with_reason(tmp_path):
    p = tmp_path / "a.hdf5"
    p.write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(200))
    with pytest.raises(UnsupportedFormatError) as e:
        read_events(p)
    assert "ECF" in str(e.value) or "HDF5" in str(e.value)


def test_hdf5_uncompressed_read_when_h5py_present(tmp_path):
    h5py = pytest.importorskip("h5py")
    p = tmp_path / "b.hdf5"
    cd = np.zeros(3, dtype=[("x", "<u2"), ("y", "<u2"), ("p", "<i2"), ("t", "<i8")])
    cd["x"], cd["t"], cd["p"] = [1, 2, 3], [10, 20, 30], [1, 0, 1]
    with h5py.File(p, "w") as f:
        f.attrs["width"] = 640
        f.attrs["height"] = 480
        f.create_group("CD").create_dataset("events", data=cd)
    ev, meta = read_events(p)
    assert ev.dtype == EVENT_DTYPE and list(ev["t"]) == [10, 20, 30] and list(ev["p"]) == [1, 0, 1]
    assert meta["geometry"] == [640, 480]
