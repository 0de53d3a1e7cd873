"""Receiver speed on a file, best of 2 runs after a warm-up: ``python tools/receiver_speed.py FILE N LABEL [WORKERS]``
reads the first N events of FILE and prints LABEL and Mev/s (``Receiver(workers=WORKERS)``, default 1). To compare two trees on a loaded
machine, alternate runs of this script with each (the old one via PYTHONPATH) on the same file."""
import sys, time
from npulse.host.events.open import iter_events
from npulse.host.receiver import Receiver, ReceiverConfig
from npulse.protocol.generated import Paper90Codec
cb = Paper90Codec.codebook()
chunks = []; n = 0
with iter_events(sys.argv[1]) as st:
    for c in st:
        chunks.append(c); n += c.size
        if n > int(sys.argv[2]): break
workers = int(sys.argv[4]) if len(sys.argv) > 4 else 1
rx = Receiver(cb, ReceiverConfig(), workers=workers); [rx.feed(c) for c in chunks[:3]]; rx.flush()  # warm
best = 1e9
for rep in range(2):
    rx = Receiver(cb, ReceiverConfig(), workers=workers)
    a = time.perf_counter()
    for c in chunks: rx.feed(c)
    rx.flush()
    best = min(best, time.perf_counter() - a)
print(sys.argv[3], f"{n / best / 1e6:.2f} Mev/s (best of 2, {n} events, {workers} worker(s))")
