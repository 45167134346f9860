"""pile_drake: linear visual foresight for object-pile manipulation, in Drake.

The rooms of layers 0 to 2 (``util``, ``pile``, ``task``, ``vision``, ``data``, ``foresight``,
``control``) import no Drake; the Drake systems live in ``pile_drake.systems`` and the
diagrams in ``pile_drake.diagrams`` (docs/architecture.md lists every room).
"""

__version__ = "0.1.0"
