"""The ground station: events in, decoded messages out (issue 5).

``Receiver(codebook, config).feed(events) -> list[Message]`` and ``.flush()``; the result is the
same whether events are fed all at once or in arbitrary chunks, because every stage works on a
fixed grid of event time (steps of ``config.step_us``), never on chunk boundaries.
"""

from .config import ReceiverConfig
from .receiver import Message, Receiver

__all__ = ["Message", "Receiver", "ReceiverConfig"]
