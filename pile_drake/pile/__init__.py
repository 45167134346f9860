"""The pile and the push (no Drake): the board, the pile's parameters, state and shapes,
the engine interface and pymunk's engine, push actions and the scripted push cycle."""
