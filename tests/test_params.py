"""Every setting has one source: params.yaml holds every default, params.py only types and
ranges."""

from __future__ import annotations

import yaml

from pipeline import paramfile
from pipeline import params as P

MODELS = [getattr(P, name) for name in dir(P) if name.endswith("Params") and name != "read"]


def test_params_py_holds_no_default():
    defaulted = [
        f"{cls.__name__}.{name}"
        for cls in MODELS
        for name, field in cls.model_fields.items()
        if not field.is_required()
    ]
    assert not defaulted, defaulted


def test_params_yaml_holds_every_setting():
    """Each section of params.yaml validates alone, with nothing filled in, and names only
    sections params.py knows."""
    data = yaml.safe_load(paramfile.DEFAULTS.read_text())
    assert set(data) == set(paramfile.SECTIONS)
    for cls in MODELS:
        values = data
        for key in cls.defaults_at:
            values = values[key]
        missing = sorted(set(cls.model_fields) - set(values))
        assert not missing, (cls.__name__, missing)
        assert cls.model_validate(values)  # noqa: the values themselves are valid


def test_a_partial_section_takes_the_rest_from_params_yaml(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("deploy:\n  scenes: 5\n  optimiser:\n    samples: 4\n")
    d = paramfile.read(P.DeployParams, path)
    full = yaml.safe_load(paramfile.DEFAULTS.read_text())["deploy"]
    assert d.scenes == 5 and d.optimiser.samples == 4
    assert d.optimiser.iterations == full["optimiser"]["iterations"]
    assert d.seed == full["seed"] and P.DeployParams().scenes == full["scenes"]
