"""The learned LED detector (Sect. II-B of the paper, issue 6): a PointNet-style network that maps
the events of a detection window to up to four LED centres, plus a visibility score per slot.

- ``features``: window events -> a fixed-size, normalised point set (pure numpy);
- ``detector``: ``PointNetDetector`` — numpy inference from an ``.npz`` weights file (no torch);
- ``data``: training/evaluation windows cut from simulated scenarios, with ground truth;
- ``model`` / ``train``: the torch model and its training (optional extra ``learn``: torch);
- ``compare``: centre error, detection rate and time per window of pointnet vs grid vs DBSCAN.
"""

from .errors import LearnError, WeightsError

__all__ = ["LearnError", "WeightsError"]
