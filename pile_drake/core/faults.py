"""HardwareFault: what a run against hardware stops with (``pile-drake`` exits 3)."""


class HardwareFault(RuntimeError):
    """The robot or the camera stopped answering, a command was refused, or no push is
    left that the arm can reach: the arm was told to hold, and the run ends."""
