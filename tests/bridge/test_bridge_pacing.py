"""The replay pacing rule shared by the tlog and the autopilot-log sources (host/bridge/pacing.py)."""

from npulse.host.bridge.pacing import ReplayPacer


class FakeClock:
    def __init__(self):
        self.now = 100.0
        self.slept = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, s: float) -> None:
        self.slept.append(s)
        self.now += s


def test_items_fall_due_at_log_time_over_speed_from_the_first():
    c = FakeClock()
    p = ReplayPacer(2.0, c, c.sleep)
    assert p.wait(50.0, deadline=c.now + 10)  # the first item is due at once
    assert c.slept == []
    assert p.wait(51.0, deadline=c.now + 10)  # one log second at speed 2: half a wall second
    assert c.slept == [0.5] and c.now == 100.5
    assert p.wait(50.5, deadline=c.now + 10)  # already due: no sleep
    assert c.slept == [0.5]


def test_an_item_due_after_the_deadline_is_held_and_the_wait_stops_at_the_deadline():
    c = FakeClock()
    p = ReplayPacer(1.0, c, c.sleep)
    assert p.wait(0.0, deadline=c.now + 1)
    assert not p.wait(5.0, deadline=c.now + 1)  # due at 105, deadline 101
    assert c.slept == [1.0] and c.now == 101.0
    assert not p.wait(5.0, deadline=c.now + 1)
    assert p.wait(5.0, deadline=c.now + 10)  # due at 105: sleeps the 3 s left
    assert c.slept == [1.0, 1.0, 3.0] and c.now == 105.0
