"""The iiwa arm that executes the pushes and the rendered camera that watches them.

``config`` (the scenario's dataclasses) imports no Drake; ``scene`` (the models),
``push_planner`` (IK), ``push_executor`` (its LeafSystems), ``station`` and ``camera`` do.
The closed-loop builder (:func:`pile_drake.diagrams.build_closed_loop`) uses them when
the scenario's pusher is the ``Iiwa`` or its camera the ``RenderedCamera``."""
