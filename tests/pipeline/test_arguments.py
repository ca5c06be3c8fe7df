"""graspaff.pipeline.arguments: one comma-separated convention for every list flag."""

import argparse

import pytest

from graspaff.pipeline.arguments import csv_floats, csv_ints, csv_list, object_list


def test_lists_are_comma_separated_and_trimmed():
    assert csv_list(" a, b ,,c") == ("a", "b", "c")
    assert csv_ints("1000,250") == (1000, 250)
    assert csv_floats("0, 0.5") == (0.0, 0.5)
    for parse, text in ((csv_list, " , "), (csv_ints, "1,x"), (csv_floats, "1,nan")):
        with pytest.raises(argparse.ArgumentTypeError):
            parse(text)


def test_objects_are_known_names_given_once():
    assert object_list("hammer,spoon") == ("hammer", "spoon")
    with pytest.raises(argparse.ArgumentTypeError, match=r"unknown object\(s\) \['teapot'\]; known objects: .*hammer"):
        object_list("hammer,teapot")
    with pytest.raises(argparse.ArgumentTypeError, match="named twice"):
        object_list("spoon,spoon")
