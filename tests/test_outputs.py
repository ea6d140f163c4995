"""ishm.outputs: an output path of the wrong kind is refused before any work, missing folders are made."""

import pytest

from ishm.errors import IshmError
from ishm.outputs import FILE, FOLDER, check_output, make_output


def test_check_output_refuses_the_wrong_kind_and_creates_nothing(tmp_path):
    a_file = tmp_path / "a_file"
    a_file.write_text("keep")
    with pytest.raises(IshmError, match=r"^--out .*a_file is a file; expected a folder"):
        check_output(a_file, FOLDER, option="--out")
    with pytest.raises(IshmError, match=r"^--out .*: .*a_file is a file, so a folder cannot be made under it"):
        check_output(a_file / "sub" / "deeper", FOLDER, option="--out")
    with pytest.raises(IshmError, match=r"^--out .*m\.png is a folder; expected a file"):
        check_output(_folder(tmp_path, "m.png"), FILE, option="--out")
    assert check_output(tmp_path / "new" / "sub", FOLDER) == tmp_path / "new" / "sub"
    assert not (tmp_path / "new").exists() and a_file.read_text() == "keep"


def _folder(parent, name):
    (parent / name).mkdir()
    return parent / name


def test_make_output_creates_the_missing_folders(tmp_path):
    assert make_output(tmp_path / "a" / "b" / "map.png", FILE).parent.is_dir()
    assert not (tmp_path / "a" / "b" / "map.png").exists()
    assert make_output(tmp_path / "c" / "d", FOLDER).is_dir()
    assert make_output(tmp_path / "c" / "d", FOLDER).is_dir()          # an existing folder is fine
