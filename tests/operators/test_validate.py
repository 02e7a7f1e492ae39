"""The validators must refuse what is wrong and pass what is right (both directions are tested:
an inverted check would pass half of these)."""

import numpy as np
import pytest

from mimic.operators import validate


def test_points_accepts_and_converts_once():
    a = validate.points("p", np.arange(12, dtype=np.float32).reshape(4, 3))
    assert a.dtype == np.float64 and a.flags.c_contiguous and a.shape == (4, 3)
    b = np.zeros((5, 3))
    assert validate.points("p", b) is b  # already right: no copy


@pytest.mark.parametrize(
    "value, message",
    [
        (np.zeros((10, 4)), r"`p` should have shape \(N,3\), shape is \(10, 4\)"),
        (np.zeros(3), r"shape is \(3,\)"),
        (np.zeros((0, 3)), r"`p` is empty"),
        (
            np.array([[0, 0, 0], [1, np.nan, 0]]),
            r"`p` contains NaN or infinity \(1 values, first at row 1\)",
        ),
        (np.array([[0, 0, np.inf]]), r"NaN or infinity"),
        ([["a", "b", "c"]], r"could not be read as float64"),
        (None, r"`p` is missing"),
    ],
)
def test_points_refuses(value, message):
    with pytest.raises(ValueError, match=message):
        validate.points("p", value)


def test_points_row_count():
    with pytest.raises(ValueError, match="should have 4 rows, it has 3"):
        validate.points("p", np.zeros((3, 3)), rows=4)
    assert validate.points("p", np.zeros((0, 3)), min_rows=0).shape == (0, 3)


def test_triangles():
    f = validate.triangles("faces", np.array([[0, 1, 2], [2, 1, 3]], np.int64), 4)
    assert f.dtype == np.int32
    with pytest.raises(ValueError, match=r"`faces` should have shape \(F,3\), shape is \(1, 4\)"):
        validate.triangles("faces", np.array([[0, 1, 2, 3]]), 4)
    with pytest.raises(ValueError, match=r"refers to vertex 4, outside \[0, 4\)"):
        validate.triangles("faces", np.array([[0, 1, 4]]), 4)
    with pytest.raises(ValueError, match="refers to vertex -1"):
        validate.triangles("faces", np.array([[0, -1, 2]]), 4)
    with pytest.raises(ValueError, match="integer vertex indices"):
        validate.triangles("faces", np.array([[0, 1.5, 2]]), 4)
    with pytest.raises(ValueError, match="no triangles"):
        validate.triangles("faces", np.zeros((0, 3), int), 4)


def test_scalars_and_choices():
    assert validate.scalar("x", "2.5", positive=True) == 2.5
    assert validate.scalar("x", 0, nonnegative=True) == 0.0
    for bad, kw, msg in [
        (0, {"positive": True}, "should be positive"),
        (-1, {"nonnegative": True}, "non-negative"),
        (float("nan"), {}, "should be finite"),
        ("abc", {}, "should be a number"),
        (5, {"low": 0, "high": 3}, r"should lie in \[0, 3\], got 5"),
    ]:
        with pytest.raises(ValueError, match=msg):
            validate.scalar("x", bad, **kw)
    assert validate.integer("n", 2, low=0, high=3) == 2
    with pytest.raises(ValueError, match="should be an integer"):
        validate.integer("n", 2.0)
    with pytest.raises(ValueError, match="should be an integer"):
        validate.integer("n", True)
    with pytest.raises(ValueError, match=r"should lie in \[0, 3\], got 4"):
        validate.integer("n", 4, low=0, high=3)
    assert validate.choice("m", "a", ["a", "b"]) == "a"
    with pytest.raises(ValueError, match="`m` should be one of a, b; got 'c'"):
        validate.choice("m", "c", ["a", "b"])


def test_names_and_masks():
    assert validate.names("n", ["a", "b"]) == ["a", "b"]
    with pytest.raises(ValueError, match="`n` repeats a"):
        validate.names("n", ["a", "b", "a"])
    assert validate.mask("m", np.ones(3, bool), 3).all()
    with pytest.raises(ValueError, match="boolean mask"):
        validate.mask("m", np.ones(3), 3)
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        validate.mask("m", np.ones(3, bool), 4)
    with pytest.raises(ValueError, match=r"non-negative, its minimum is -1"):
        validate.vector("w", [1, -1, 2], 3, nonnegative=True)
