"""Paths shared by the protocol tests (a module of its own: `conftest` names collide across folders)."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAPER90 = ROOT / "codebooks" / "paper-90.yaml"
HELLO = ROOT / "codebooks" / "examples" / "hello.yaml"
