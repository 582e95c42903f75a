"""A record period that does not fit the base step is reported at the record's ``dt``."""

from __future__ import annotations

import pytest

from blocks.diagram_file import DiagramFileError, load_text

FILE = """\
base_step: 0.001
duration: 0.01
blocks:
  src: {type: constant, value: 1.0}
record:
  signals: [src.y]
  dt: 0.0015
"""


def test_a_record_period_off_the_base_step_points_at_its_dt():
    with pytest.raises(DiagramFileError) as info:
        load_text(FILE, "d.yaml")
    assert str(info.value) == (
        "d.yaml:7:7: record: sample period 0.0015 s is not a whole multiple "
        "of the base step 0.001 s"
    )


def test_a_record_period_on_the_base_step_loads():
    loaded = load_text(FILE.replace("0.0015", "0.002"), "d.yaml")
    assert loaded.recorded == ["src.y"]
