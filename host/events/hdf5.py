"""Prophesee HDF5 event files (``CD/events`` compressed with the ECF codec): refused with a reason.

Prophesee's HDF5 event files store CD events in the dataset ``CD/events`` (fields x, y, p, t)
compressed with ECF, a Prophesee codec registered as HDF5 filter 0x8ECF. The filter is shipped only
with the Metavision SDK or built from Prophesee's ``hdf5_ecf`` sources; it is neither on PyPI
(``hdf5plugin`` does not carry it) nor in Debian, so it cannot be installed here without
hand-built binaries. See README.md, "Prophesee HDF5".

Policy: when ``h5py`` is importable and the file's ``CD/events`` can be read (an uncompressed file,
or an ECF filter the user registered through ``HDF5_PLUGIN_PATH``), the events are returned;
otherwise UnsupportedFormatError says why.
"""

from __future__ import annotations

import os

import numpy as np

from .dtype import ConversionError, as_events
from .errors import UnsupportedFormatError
from .meta import new_meta
from .stream import DEFAULT_CHUNK_EVENTS, EventStream, check_chunk_events, finish_whole

MAGIC = b"\x89HDF\r\n\x1a\n"
ECF_FILTER_ID = 0x8ECF
WHY = ("Prophesee HDF5 needs the ECF codec (HDF5 filter 0x8ECF), which is not on PyPI or in Debian; "
       "install Metavision's hdf5_ecf plugin and set HDF5_PLUGIN_PATH, or convert the file to RAW "
       "with Metavision (metavision_file_to_raw)")


def _open(path):
    path = os.fspath(path)
    try:
        import h5py
    except ImportError:
        raise UnsupportedFormatError(path, 0, WHY + " (and h5py is not installed)") from None
    try:
        f = h5py.File(path, "r")
    except (OSError, ValueError) as e:
        raise UnsupportedFormatError(path, 0, f"cannot open HDF5: {e}") from None
    try:
        if "CD" not in f or "events" not in f["CD"]:
            raise UnsupportedFormatError(path, 0, "HDF5 file has no CD/events dataset")
        ds = f["CD"]["events"]
        meta = new_meta(path, "hdf5", "Prophesee HDF5", (), ())
        meta["header"] = {k: str(v) for k, v in f.attrs.items()}
        w, h = f.attrs.get("width"), f.attrs.get("height")
        if w is not None and h is not None:
            meta["geometry"] = [int(w), int(h)]
            meta["geometry_source"] = "header"
        plist = ds.id.get_create_plist()
        filters = [plist.get_filter(i)[0] for i in range(plist.get_nfilters())]
        meta["header"]["filters"] = ",".join(hex(k) for k in filters)
        if ECF_FILTER_ID in filters and not h5py.h5z.filter_avail(ECF_FILTER_ID):
            raise UnsupportedFormatError(path, 0, WHY)
    except BaseException:
        f.close()
        raise
    return f, ds, meta


def _block(ds, s, e, meta):
    try:
        arr = ds[s:e]
    except OSError as err:
        raise UnsupportedFormatError(meta["path"], 0, f"{WHY} ({err})") from None
    try:
        return as_events(arr)
    except ConversionError as err:
        raise UnsupportedFormatError(meta["path"], 0, f"CD/events: {err}") from None


def read_hdf5(path, strict: bool = False):
    f, ds, meta = _open(path)
    with f:
        ev = _block(ds, 0, ds.shape[0], meta)
    return finish_whole(meta, np.array(ev), strict)


def iter_hdf5(path, chunk_events: int = DEFAULT_CHUNK_EVENTS, strict: bool = False):
    chunk_events = check_chunk_events(chunk_events)
    f, ds, meta = _open(path)

    def gen():
        for s in range(0, ds.shape[0], chunk_events):
            yield np.array(_block(ds, s, s + chunk_events, meta))

    return EventStream(meta, gen(), strict=strict, on_close=f.close)
