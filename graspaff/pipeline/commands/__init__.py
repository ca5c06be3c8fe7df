"""Subcommands of the ``graspaff`` console script (wired into :mod:`graspaff.pipeline.cli`).

Every module here has ``NAME`` and ``HELP`` (its one-line help), ``add_parser(subparsers)``,
which adds its subcommand through :func:`graspaff.pipeline.commands._args.add_command`, and
``run(args) -> int``. Defaults come from one place: the estimator's signature
(:func:`graspaff.pipeline.defaults.estimator_default`) and the experiment configuration
(:class:`graspaff.pipeline.config.ExperimentConfig`); object, algorithm and closing-strategy
names from their registries. Bad arguments and bad input files raise
:class:`graspaff.exceptions.InputError` (the message names the flag, or the file and its field)
before anything is written; the CLI turns that into one line ``error: ...`` and exit status 2.
A module imports ``sim`` only inside ``add_parser`` and ``run``, so building the parser of one
command never imports what another needs.
"""

from __future__ import annotations

from graspaff.pipeline.commands import (demo, demonstrate, evaluate, experiment, fit, import_object, report,
                                       tworings)

MODULES = (demo, demonstrate, fit, evaluate, experiment, report, tworings, import_object)
