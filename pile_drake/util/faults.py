"""The faults a run stops with: HardwareFault (``pile-drake`` exits 3) and PileFault (4)."""


class HardwareFault(RuntimeError):
    """The robot or the camera stopped answering, a command was refused, or no push is
    left that the arm can reach: the arm was told to hold, and the run ends."""


class PileFault(RuntimeError):
    """The pile simulation produced a state that is not physical: a non-finite value, or a
    piece through the board, over the rim or flown off. The loops stop, say during which
    push it happened, and keep the pushes finished before it (``pile-drake`` exits 4)."""
