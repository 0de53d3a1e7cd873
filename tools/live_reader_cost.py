"""The live reader's cost when every batch is dropped (a consumer that never reads, a 1-event
buffer): ``new`` (LiveBuffer queues the raw dv batches, a dropped one is never converted) vs ``old``
(each batch converted on the reader thread, as before). Usage: start
``npulse replay FILE --to dv://127.0.0.1:PORT --realtime --preload --json``, wait for its
``listening on`` line, then ``python tools/live_reader_cost.py PORT new|old [auto|npulse|dv-processing]``
(the third: which dv reader, host/sources/dv.py; default auto); prints one JSON line (events
received and dropped, wall and CPU seconds of this process, load, the reader used)."""
import sys, time, resource, json, os
from npulse.host.sources.dv import DvSource
from npulse.host.sources.live import LiveBuffer
port, mode = int(sys.argv[1]), sys.argv[2]
reader = sys.argv[3] if len(sys.argv) > 3 else "auto"
src = DvSource(f"dv://127.0.0.1:{port}", reader=reader)
class Old:  # iterate __next__ (conversion on the reader thread), as before the change
    def __init__(self, s): self.s, self.meta = s, s.meta
    def __iter__(self): return self
    def __next__(self): return next(self.s)
    def close(self): self.s.close()
r0 = resource.getrusage(resource.RUSAGE_SELF); w0 = time.monotonic()
buf = LiveBuffer(src if mode == "new" else Old(src), max_events=1)
buf.thread.join()
r1 = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"mode": mode, **{k: buf.stats[k] for k in ("received_events", "dropped_events")},
  "wall_s": round(time.monotonic()-w0, 2), "cpu_s": round(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime, 2),
  "load": [round(x, 1) for x in os.getloadavg()], "reader": src.meta.get("dv_reader")}), flush=True)
os._exit(0)
