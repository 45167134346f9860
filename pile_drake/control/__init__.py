"""Choosing the push (no Drake): the Lyapunov-greedy search, receding-horizon planning, and
the one decision that the controller LeafSystem and the Drake-free loop both make."""
