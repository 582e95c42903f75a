"""``load_diagram(..., overrides=...)`` takes Python values, not only text (issue 14)."""

from __future__ import annotations

import numpy as np
import pytest

from blocks import Members
from blocks.diagram_file import DiagramFileError, load_diagram

FIGURE1 = "diagrams/figure1.yaml"


def test_a_number_a_list_an_array_and_members_are_values():
    loaded = load_diagram(
        FIGURE1,
        overrides={
            "ke": Members([500, 2000.0]),
            "arm.X0": np.array([0.55, 0.0]),
            "arm.be": np.float64(12.5),
            "impedance.K": 30,
        },
    )
    arm = loaded.diagram.blocks["arm"]
    assert arm.ke == Members([500.0, 2000.0])
    assert list(arm.X0) == [0.55, 0.0]
    assert arm.be == 12.5
    assert loaded.diagram.blocks["impedance"].K == 30
    assert loaded.metadata()["overrides"] == {
        "ke": {"members": [500, 2000.0]},
        "arm.X0": [0.55, 0.0],
        "arm.be": 12.5,
        "impedance.K": 30,
    }


def test_text_is_read_as_set_reads_it():
    loaded = load_diagram(FIGURE1, overrides={"ke": "2 * 1000"})
    assert loaded.diagram.blocks["arm"].ke == 2000.0


def test_another_kind_of_value_is_refused_naming_its_type():
    with pytest.raises(DiagramFileError, match="not set"):
        load_diagram(FIGURE1, overrides={"ke": {1, 2}})
