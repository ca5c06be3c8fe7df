"""The pipeline layer: the command line, the experiment runner, the report, executors, progress.

The one layer that uses both the learning library (the rest of :mod:`graspaff`, numpy/scipy
only) and the MuJoCo testbed :mod:`sim`; nothing imports it. ``docs/architecture.md`` has the
layers and the contracts (``[tool.importlinter]`` in ``pyproject.toml``) that enforce them.
"""
