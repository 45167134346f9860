"""Looking at the loop: everything drawn in Meshcat (``inspector``: image panels, the
Lyapunov curve, the push rectangle; ``pile_recorder``: sparse replays; ``explorer``:
interactive action sliders), the Drake-free pieces they are made of (``panels``) and the
matplotlib figures (``figures``), all with the colour maps of ``colormaps``."""
