"""Drake-free cores: pile physics, rasterising, targets, Lyapunov function, actions."""
