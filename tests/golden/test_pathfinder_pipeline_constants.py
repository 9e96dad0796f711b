"""The shipped Pathfinder pipeline uses the published mission values (the Pathfinder plugin's STAGE_CONSTANTS,
which cite Christian Tables 2, 3, 6 and Withers 4.2/6.2), and validates against the installed plugins."""

import tomllib
from pathlib import Path

import pytest

from edlpipe.runner import Session
from edlpipe_pathfinder.constants import STAGE_CONSTANTS

PIPELINE = Path(__file__).resolve().parents[2] / "pipelines" / "pathfinder.toml"


def _doc():
    return tomllib.loads(PIPELINE.read_text())


@pytest.mark.parametrize("name", sorted(STAGE_CONSTANTS))
def test_pipeline_values_are_the_published_ones(name):
    doc = _doc()
    value = doc["constants"].get(name)
    if value is None:  # set in the one stage that uses it
        value = next(t[name] for t in doc["stages"].values() if name in t)
    assert value == STAGE_CONSTANTS[name]


def test_pipeline_validates(tmp_path):
    session = Session(PIPELINE, tmp_path / "cache")
    ids = [n.id for n in session.pipeline.nodes]
    assert {"ingest", "despike", "lowpass", "attitude", "trajectory", "nominal_atmosphere", "nominal_trajectory",
            "ekf", "atmosphere", "fit_altimeter", "parachute_cd", "report"} <= set(ids)
    assert session.pipeline.producers["trajectory_deadreckoning"][0] == "trajectory"
