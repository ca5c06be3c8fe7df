"""The command a report prints to regenerate its folder rebuilds the folder's configuration."""

import dataclasses
import shlex

from graspaff.pipeline.cli import build_parser
from graspaff.pipeline.commands.experiment import command_line, config_from_args
from graspaff.pipeline.config import ExperimentConfig
from graspaff.pipeline.report import reproduce_command


def _parsed(argv: list[str]) -> ExperimentConfig:
    assert argv[0] == "graspaff"
    return config_from_args(build_parser("experiment").parse_args(argv[1:]))


def test_every_setting_survives_the_round_trip():
    config = ExperimentConfig(objects=("spoon", "hammer"), algorithms=("fixed", "learned"), runs=4, attempts=7,
                              steps=9, samples_back=11, max_components=3, seed=5, zeta=2.5, draw=(40, 10, 10, 10),
                              n_per_type=70, matching="majority", grasp_protocol="reference")
    assert all(getattr(config, f.name) != getattr(ExperimentConfig(), f.name) for f in dataclasses.fields(config))
    assert _parsed(command_line(config)) == config


def test_the_defaults_are_spelled_out():
    """A later version's defaults must not change what the command runs."""
    argv = command_line(ExperimentConfig())
    flags = {a for a in argv if a.startswith("--")}
    expected = {"--" + f.name.replace("_", "-") for f in dataclasses.fields(ExperimentConfig)
                if getattr(ExperimentConfig(), f.name) is not None} | {"--out"}
    assert flags == expected
    assert _parsed(argv) == ExperimentConfig()


def test_from_a_folders_fingerprint():
    config = ExperimentConfig(objects=("plate",), algorithms=("learned",), runs=3, attempts=2, draw=(24, 8, 8, 12))
    fingerprint = config.fingerprint()  # as config.json holds it: lists, not tuples
    command = reproduce_command(fingerprint, ["plate"], ["learned"], 3)
    assert _parsed(shlex.split(command)) == config
    assert reproduce_command({**fingerprint, "retired_setting": 1}, ["plate"], ["learned"], 3) is None
