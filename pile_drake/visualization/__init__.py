"""Meshcat inspection of the closed loop: image panels, the Lyapunov curve, the push
rectangle, interactive action exploration and recording (see ``inspector`` in
``pile_drake.systems``). ``panels`` is Drake-free mesh building."""
