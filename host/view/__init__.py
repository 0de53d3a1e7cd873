"""``npulse view SOURCE``: event frames with the tracked LEDs and the last decoded messages (render.py)."""
