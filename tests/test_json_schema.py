"""`ishm identify --json` and `ishm speeds --json` follow the schemas shipped in ishm/data."""

from __future__ import annotations

import copy
import json
import re
from importlib import resources
from pathlib import Path

import pytest

from ishm.cli import main

jsonschema = pytest.importorskip("jsonschema")

ROOT = Path(__file__).resolve().parents[1]
EXPORTS = ROOT / "examples" / "exports"


def _validator(name: str):
    schema = json.loads(resources.files("ishm").joinpath("data", name).read_text(encoding="utf-8"))
    return jsonschema.Draft202012Validator(schema, format_checker=jsonschema.FormatChecker())


IDENTIFICATION = _validator("identification.schema.json")
SPEEDS = _validator("speeds.schema.json")


def _errors(validator, document) -> list:
    return [f"{'/'.join(map(str, e.absolute_path))}: {e.message}" for e in validator.iter_errors(document)]


def _json_of(capsys, argv) -> tuple:
    status = main(argv)
    return status, json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("name", ["identification.schema.json", "speeds.schema.json"])
def test_schemas_are_draft_2020_12(name):
    schema = json.loads(resources.files("ishm").joinpath("data", name).read_text(encoding="utf-8"))
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(schema)


def test_the_documented_sample_follows_the_schema():
    text = (ROOT / "docs" / "json.md").read_text(encoding="utf-8")
    m = re.search(r"<!-- json-sample:begin -->.*?```json\n(.*?)```.*?<!-- json-sample:end -->", text, re.S)
    assert m, "docs/json.md has no JSON sample between the json-sample markers"
    sample = json.loads(m.group(1))
    assert _errors(IDENTIFICATION, sample) == []
    assert sample["frequency_hz"] is not None and sample["runs"], "the sample should be an answer with its runs"


@pytest.mark.parametrize("argv", [
    ["--frequency", "4.52", "--span", "33.3", "--spacing", "17.5"],
    ["--frequency", "4.52", "--span", "33.3", "--spacing", "17.5", "--runs", "100,135,142.4,155"],
    ["--frequency", "23.17", "--span", "5", "--spacing", "25", "--max-speed", "200", "--runs", "80"],
])
def test_speeds_json_follows_the_schema(capsys, argv):
    status, doc = _json_of(capsys, ["speeds", *argv, "--json"])
    assert status == 0
    assert _errors(SPEEDS, doc) == []


def test_refusal_of_a_single_crossing_follows_the_schema(capsys):
    status, doc = _json_of(capsys, ["identify", str(EXPORTS / "dewesoft.csv"), "--json"])
    assert _errors(IDENTIFICATION, doc) == []
    assert doc["frequency_hz"] is None and doc["uncertainty_hz"] is None and doc["reason"]


@pytest.mark.parametrize("method", ["spectral-consensus", "aligned-residual"])
def test_run_by_run_methods_follow_the_schema(capsys, method):
    files = [str(EXPORTS / f) for f in ("dewesoft.csv", "catman.txt", "phyphox.csv")]
    status, doc = _json_of(capsys, ["identify", *files, "--method", method, "--json"])
    assert _errors(IDENTIFICATION, doc) == []
    assert doc["method"] == method and len(doc["runs"]) == 3


def test_schema_rejects_what_the_output_never_holds(capsys):
    _, refusal = _json_of(capsys, ["identify", str(EXPORTS / "dewesoft.csv"), "--json"])
    no_reason = dict(refusal, reason=None)                   # a null answer must say why
    assert _errors(IDENTIFICATION, no_reason)
    answer_and_reason = dict(refusal, frequency_hz=4.5, uncertainty_hz=0.1)   # an answer has no reason
    assert _errors(IDENTIFICATION, answer_and_reason)
    unknown = dict(refusal, speed_kmh=135.0)                 # no property the output does not have
    assert _errors(IDENTIFICATION, unknown)
    more_evidence = copy.deepcopy(refusal)
    more_evidence["evidence"]["another_test"] = {"mean": 0.8}   # evidence may grow
    assert _errors(IDENTIFICATION, more_evidence) == []
    bad_coherence = copy.deepcopy(refusal)
    bad_coherence["evidence"]["coherence"] = {"mean": 0.8}      # but the coherence it has is as documented
    assert _errors(IDENTIFICATION, bad_coherence)
    none = copy.deepcopy(refusal)
    none["evidence"]["coherence"] = {"frequency_hz": None, "reason": "no loaded frequency or candidate to examine"}
    assert _errors(IDENTIFICATION, none) == []


def test_old_speed_flags_layout_is_rejected():
    run = {"file": "a.csv", "speed_kmh": 135.0, "peak_hz": 4.43, "peak_to_median": None, "consistent": True,
           "near_excitation_line": False, "note": None, "bogies": [],
           "speed_flags": {"near_resonance": True, "nearest_resonance_kmh": 142.4}}
    schema = IDENTIFICATION.schema["$defs"]["run"]
    validator = jsonschema.Draft202012Validator({**schema, "$defs": IDENTIFICATION.schema["$defs"]})
    assert list(validator.iter_errors(run))
    run["speed_flags"] = {}
    assert not list(validator.iter_errors(run))


# ----------------------------------------------------------------------- a simulated campaign
@pytest.fixture(scope="module")
def campaign(demo_like_folder):
    """The crossing files of the session's demo-like campaign (seven speeds on the 33.3 m bridge)."""
    return sorted(str(p) for p in demo_like_folder.glob("crossing_*.npz"))


@pytest.mark.slow
@pytest.mark.parametrize("options", [
    [],                                                      # the default: unloaded, the bridge weighed
    ["--train-model", "none"],                               # the loaded answer only
    ["--unsprung-mass", "1800", "--bridge-mass", "7188", "--mass-uncertainty", "0.1"],
    ["--max-uncertainty", "0.0001"],                         # refused, with a candidate
    ["--method", "cross-run-spectrum"],
], ids=["default", "no-model", "masses", "refused", "spectrum"])
def test_identification_of_a_campaign_follows_the_schema(capsys, campaign, options):
    status, doc = _json_of(capsys, ["identify", *campaign, "--json", *options])
    assert _errors(IDENTIFICATION, doc) == []
    assert len(doc["runs"]) == len(campaign) == 7
    if options == ["--max-uncertainty", "0.0001"]:
        assert doc["frequency_hz"] is None and doc["candidate"]["frequency_hz"] > 0
