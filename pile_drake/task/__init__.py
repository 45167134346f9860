"""The task (no Drake): target sets on the board and the image Lyapunov function."""
