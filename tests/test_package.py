import importlib
import subprocess
import sys

import pytest

import optgrasp


@pytest.mark.parametrize("name", sorted(optgrasp._EXPORTS))
def test_every_public_name_resolves(name):
    obj = getattr(optgrasp, name)
    assert obj is getattr(importlib.import_module(optgrasp._EXPORTS[name]), name)
    assert getattr(obj, "__name__", name) == name
    assert name in dir(optgrasp)


def test_unknown_attribute_is_an_attribute_error():
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        optgrasp.nope  # noqa: B018


def test_import_is_light():
    code = "import sys, optgrasp; print('pinocchio' in sys.modules, 'casadi' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
