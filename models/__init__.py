"""The shipped models, as package data of ``pile_drake.models`` (this folder is mapped to
that package by ``pyproject.toml``): the arm scene (``package://pile_drake/...``: the
iiwa14 with primitive geometry, the pusher tool, the table, the cutting board) and, under
``foresight/``, the trained foresight models with their metadata sidecars.

Found with :mod:`importlib.resources` (:func:`pile_drake.core.files.shipped_models_dir`),
the same way in a source checkout, an editable install and a wheel install.
"""
