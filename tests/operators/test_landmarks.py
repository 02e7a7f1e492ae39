import json

import numpy as np
import pytest

from mimic.operators import Landmarks, read_landmarks, write_landmarks
from mimic.operators.landmarks import canonical_units, held_out_folds, nearest_units


def test_shipped_landmarks_read(scan_data):
    lm = scan_data("S2_big_smile").landmarks
    assert len(lm) == 68 and lm.units == "mm"
    assert lm.names[0] == "ibug68_00" and lm.names[-1] == "ibug68_67"
    assert lm.positions.shape == (68, 3)


def test_round_trip(tmp_path):
    lm = Landmarks(["a", "b"], [[1.5, 2, 3], [4, 5, 6.25]], "cm", {"source": "x.ply"})
    write_landmarks(tmp_path / "l.json", lm)
    back = read_landmarks(tmp_path / "l.json")
    assert back.names == ["a", "b"] and back.units == "cm" and back.meta["source"] == "x.ply"
    assert np.array_equal(back.positions, lm.positions)


def test_units():
    assert canonical_units("Metres") == "m"
    assert canonical_units(None) == "unknown"
    assert canonical_units("arbitrary") == "unknown"
    with pytest.raises(ValueError, match="unknown units 'furlongs'; use one of um, mm, cm"):
        canonical_units("furlongs")
    assert nearest_units(980.0)[0] == "m"
    assert nearest_units(0.97)[0] == "mm"
    assert nearest_units(26.0)[0] == "in"


@pytest.mark.parametrize(
    "doc, message",
    [
        ({"units": "mm"}, "expected an object with a 'landmarks' list"),
        ({"landmarks": [{"name": "a"}]}, "landmark 0 needs a 'name' and a 'position'"),
        (
            {"landmarks": [{"name": "a", "position": [1, 2]}]},
            r"'a': position should be \[x, y, z\]",
        ),
        ({"landmarks": [{"name": "a", "position": [1, "x", 2]}]}, "is not numeric"),
        ({"landmarks": [{"name": "a", "position": [1, float("nan"), 2]}]}, "NaN or infinity"),
        (
            {
                "landmarks": [
                    {"name": "a", "position": [1, 2, 3]},
                    {"name": "a", "position": [1, 2, 3]},
                ]
            },
            "repeats a",
        ),
        ({"units": "parsecs", "landmarks": []}, "unknown units 'parsecs'"),
    ],
)
def test_bad_files(tmp_path, doc, message):
    p = tmp_path / "l.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=message):
        read_landmarks(p)


def test_not_json(tmp_path):
    (tmp_path / "l.json").write_text("{nope")
    with pytest.raises(ValueError, match="l.json: not valid JSON"):
        read_landmarks(tmp_path / "l.json")


def test_landmarks_are_held_out_in_folds_of_every_folds_th_name():
    names = [f"p{i}" for i in range(7)]
    assert held_out_folds(names, 2) == [["p0", "p2", "p4", "p6"], ["p1", "p3", "p5"]]
    assert held_out_folds(names, 3) == [["p0", "p3", "p6"], ["p1", "p4"], ["p2", "p5"]]
    # Each fit keeps at least as many as it leaves out: 2 * folds names at least.
    assert held_out_folds(names[:6], 3) == [["p0", "p3"], ["p1", "p4"], ["p2", "p5"]]
    assert held_out_folds(names[:5], 3) is None
