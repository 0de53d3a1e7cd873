"""What the receiver emits: one decoded message of one track, or a mode-1 vote across tracks."""

from __future__ import annotations

from dataclasses import dataclass, field

from npulse.protocol.decoder import DecodedMessage
from npulse.protocol.messages import Content


@dataclass
class Message:
    """One decoded message of one track (``kind='led'``), or a mode-1 vote across tracks (``'voted'``).

    ``decoded`` is the decoder's own form of it (``leds`` = the track ids), carried so that the
    vote across LEDs needs no rebuilding; it is not part of ``to_dict``."""

    t_us: int  # stream time at which the receiver emitted it
    start_us: int
    end_us: int
    track: int | None
    tracks: tuple[int, ...]
    led_id: int | None
    symbols: tuple[str | None, ...]
    content: Content
    status: str
    copies: int
    agree: int
    copy_symbols: tuple[tuple[str | None, ...], ...] = ()
    copy_starts: tuple[int, ...] = ()
    position: tuple[float, float] | None = None  # the track's image position (px) at ``position_us``:
    # the start of the last copy that carries the message (the track's history entry at or before it)
    kind: str = "led"
    reason: str | None = None
    position_us: int | None = None
    decoded: DecodedMessage | None = field(default=None, repr=False, compare=False)
    drone: int | None = None  # the transmitter ID it names (codebooks with link.drone_ids; None: none)

    @property
    def text(self) -> str:
        """The decoded content in words, as in the JSON's ``text`` (``gyroscope x +2.58e-01``,
        ``"Low battery"``); the same for ok and not-ok messages (see ``status``)."""
        return self.content.describe()

    def to_dict(self) -> dict:
        c = self.content
        d = {"t_us": self.t_us, "start_us": self.start_us, "end_us": self.end_us, "kind": self.kind,
             "track": self.track, "tracks": list(self.tracks), "led_id": self.led_id, "status": self.status,
             "symbols": list(self.symbols), "copies": self.copies, "agree": self.agree, "drone": self.drone,
             "content": {k: v for k, v in vars(c).items() if v is not None}, "text": c.describe()}
        if self.position is not None:
            d["position"] = [round(self.position[0], 2), round(self.position[1], 2)]
            d["position_us"] = self.position_us
        if self.reason:
            d["reason"] = self.reason
        if self.decoded is not None and self.decoded.counter is not None:  # authenticated framing
            d["counter"] = self.decoded.counter
        return d
