"""MJCF models of the hand and the objects, installed as the package data of ``sim.models``.

``pyproject.toml`` maps this folder to the ``sim.models`` package so that the models keep
their place at the top of the checkout and still travel inside a wheel; code finds them with
``importlib.resources.files("sim.models")`` (see :data:`sim.hand_contract.MODELS_DIR`).
"""
