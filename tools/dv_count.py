"""Count the events of a dv-processing network stream until the server ends it (a receiver that
does nothing else: measures ``npulse replay`` alone). Usage: python tools/dv_count.py HOST PORT
Prints one JSON line: events, packets, wall seconds from the first packet to the end."""

import json
import os
import sys
import time

import dv_processing as dv


def main(host: str, port: int) -> None:
    end = time.monotonic() + 30
    while True:  # the server may not be listening yet
        try:
            r = dv.io.NetworkReader(host, port)
            break
        except Exception:
            if time.monotonic() > end:
                raise
            time.sleep(0.05)
    n = b = 0
    t0 = None
    while True:
        s = r.getNextEventBatch()
        if s is None:
            if not r.isRunning():  # ended, and nothing left queued
                break
            time.sleep(0.0002)
            continue
        t0 = time.monotonic() if t0 is None else t0
        n += s.size()
        b += 1
    print(json.dumps({"events": n, "packets": b, "wall_s": round(time.monotonic() - (t0 or time.monotonic()), 3)}),
          flush=True)
    os._exit(0)  # never destroy the reader mid-teardown


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]))
