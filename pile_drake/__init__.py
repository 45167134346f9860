"""pile_drake: linear visual foresight for object-pile manipulation, in Drake.

Cores (``pile_drake.core``, ``pile_drake.foresight``) import no Drake; the Drake systems
live in ``pile_drake.systems`` and the diagrams in ``pile_drake.diagrams``.
"""

__version__ = "0.1.0"
