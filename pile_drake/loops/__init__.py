"""Running the closed loop: the Drake diagram push by push (``diagram_loop``), the same
loop without Drake for sweep workers (``core_loop``), and what both report (``results``).

Nothing is imported here: a sweep worker imports ``core_loop`` without pulling Drake in
through ``diagram_loop``."""
