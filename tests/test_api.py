"""The top-level API a notebook user finds: ``ishm.read``, ``ishm.identify``, ... and their examples."""

import doctest

import pytest

import ishm


def test_every_public_name_resolves_and_is_documented():
    for name in ishm.__all__:
        value = getattr(ishm, name)
        if callable(value):
            assert value.__doc__ and len(value.__doc__.strip()) > 40, name


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'identfy'"):
        ishm.identfy  # noqa: B018


@pytest.mark.parametrize("module", ["ishm", "ishm.speeds", "ishm.io.inputs", "ishm.identification.pipeline"])
def test_docstring_examples_run(module):
    import importlib

    failures, _ = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert failures == 0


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
