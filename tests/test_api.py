"""The top-level API a notebook user finds: ``ishm.read``, ``ishm.identify``, ... and their examples."""

import doctest
import importlib
import inspect

import pytest

import ishm


def _public_callables() -> dict:
    """Each callable name of ``ishm.__all__`` and what it names."""
    return {name: getattr(ishm, name) for name in ishm.__all__ if callable(getattr(ishm, name))}


def test_every_public_name_resolves_and_is_documented_with_examples():
    for name, value in _public_callables().items():
        doc = inspect.getdoc(value) or ""
        assert len(doc) > 40, name
        assert "\nExamples\n--------\n" in doc and ">>> " in doc.split("\nExamples\n")[1], name


#: The modules that define the public names, whose docstring examples must run.
_DEFINING_MODULES = sorted({"ishm", "ishm.io.inputs", "ishm.speeds", "ishm.identification.pipeline",
                            *(value.__module__ for value in _public_callables().values())})


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'identfy'"):
        ishm.identfy  # noqa: B018


@pytest.mark.parametrize("module", _DEFINING_MODULES)
def test_docstring_examples_run(module, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                       # examples that write files write them here
    failures, tried = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert failures == 0 and tried > 0


def test_read_takes_a_file_a_folder_or_a_list(tmp_path):
    import numpy as np

    from ishm import Channel, Crossing, read, write_crossing

    files = []
    for i, speed in enumerate((100.0, 120.0)):
        c = Crossing(np.zeros((50, 1)) + i, 100.0, [Channel("b2_front", "bogie", 2, "front")], speed_kmh=speed)
        files.append(tmp_path / f"c{i}.csv")
        write_crossing(c, files[-1])
    assert [c.speed_kmh for c in read(files[0])] == [100.0]
    assert [c.speed_kmh for c in read(tmp_path)] == [100.0, 120.0]
    assert [c.speed_kmh for c in read([str(f) for f in files])] == [100.0, 120.0]
