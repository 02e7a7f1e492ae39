"""Bad calls of the Python API raise ValueError (Mimic's InputError, or the core's InvalidInput)
that names the argument or the problem, never TypeError or AttributeError from deep inside."""

import numpy as np
import pytest
from conftest import SCANS

from mimic.operators import (
    Cloner,
    FitOptions,
    Landmarks,
    Mesh,
    clone,
    fit,
    load_template,
    motion_vectors,
    read_landmarks,
    read_mesh,
    register,
    sparse_fit,
    write_landmarks,
    write_mesh,
)
from mimic.operators.quality import error_colours, measure

t = load_template()
lm = read_landmarks(SCANS / "S1_neutral_landmarks.json")
V = t.vertices

calls = {
    "fit scan None": lambda: fit(None, lm, t),
    "fit scan array": lambda: fit(V, lm, t),
    "fit landmarks None": lambda: fit(Mesh(V, t.faces), None, t),
    "fit template 5": lambda: fit(Mesh(V, t.faces), lm, 5),
    "fit options dict": lambda: fit(Mesh(V, t.faces), lm, t, {"method": "nicp"}),
    "FitOptions method bad": lambda: fit(Mesh(V, t.faces), lm, t, FitOptions(method="x")),
    "FitOptions subdivisions str": lambda: fit(
        Mesh(V, t.faces), lm, t, FitOptions(subdivisions="2")
    ),
    "FitOptions neutral wrong": lambda: fit(
        Mesh(V, t.faces), lm, t, FitOptions(neutral=np.zeros((5, 3)))
    ),
    "FitOptions landmarks_used str": lambda: fit(
        Mesh(V, t.faces), lm, t, FitOptions(landmarks_used="ibug68")
    ),
    "register None": lambda: register(None, t),
    "register template None": lambda: register(lm, None),
    "register names str": lambda: register(lm, t, names="ibug68_30"),
    "register weights": lambda: register(lm, t, weights=[1, 2]),
    "Mesh faces 4": lambda: Mesh(V, np.zeros((3, 4), int)),
    "Mesh vertices str": lambda: Mesh("abc", []),
    "Mesh faces None": lambda: Mesh(V, None),
    "Mesh vertices None": lambda: Mesh(None, []),
    "read_mesh None": lambda: read_mesh(None),
    "read_mesh 5": lambda: read_mesh(5),
    "read_landmarks None": lambda: read_landmarks(None),
    "Landmarks mismatch": lambda: Landmarks(["a", "b"], np.zeros((3, 3)), "mm"),
    "Landmarks units bad": lambda: Landmarks(["a"], np.zeros((1, 3)), "leagues"),
    "Landmarks names not list": lambda: Landmarks(5, np.zeros((1, 3)), "mm"),
    "motion_vectors shape": lambda: motion_vectors(V, V[:10], t),
    "motion_vectors None": lambda: motion_vectors(None, V, t),
    "clone method bad": lambda: clone(V, V, V, t, method="x"),
    "clone intensity str": lambda: clone(V, V, V, t, intensity="a"),
    "clone intensity nan": lambda: clone(V, V, V, t, intensity=float("nan")),
    "clone target wrong": lambda: clone(V, V, V[:5], t),
    "Cloner None": lambda: Cloner(None, t),
    "load_template bad": lambda: load_template("nope"),
    "load_template 5": lambda: load_template(5),
    "load_template path missing": lambda: load_template("/no/such/template.json"),
    "sparse_fit None": lambda: sparse_fit(t, None),
    "sparse_fit kernel bad": lambda: sparse_fit(t, lm, kernel="x"),
    "write_mesh bad suffix": lambda: write_mesh("/tmp/x.stl", Mesh(V, t.faces)),
    "write_mesh None mesh": lambda: write_mesh("/tmp/x.ply", None),
    "write_landmarks None": lambda: write_landmarks("/tmp/x.json", None),
    "template region bad": lambda: t.at(0).region("nope"),
    "template landmark bad": lambda: t.landmark_positions(["nope"]),
    "template subdivision 9": lambda: t.at(9).subdivision,
    "Mesh NaN": lambda: Mesh(np.full((3, 3), np.nan), [[0, 1, 2]]),
    "Mesh index": lambda: Mesh(np.zeros((3, 3)), [[0, 1, 5]]),
    "Mesh 1e300": lambda: Mesh(np.full((3, 3), 1e300), [[0, 1, 2]]),
    "lm subset bad": lambda: lm.subset(["nope"]),
    "lm transformed bad": lambda: lm.transformed(np.eye(3), "mm"),
    "measure None": lambda: measure(None),
    "error_colours bad": lambda: error_colours("a"),
    "fit options until bad": lambda: fit(Mesh(V, t.faces), lm, t, FitOptions(until="x")),
    "fit wrong mesh type": lambda: fit(Mesh(V, t.faces), lm, t, FitOptions(neutral="abc")),
}


@pytest.mark.parametrize("name", sorted(calls))
def test_a_bad_call_is_a_value_error(name):
    with pytest.raises((ValueError, FileNotFoundError)) as e:
        calls[name]()
    assert str(e.value)


@pytest.mark.parametrize(
    "call, words",
    [
        (lambda: fit(Mesh(V, t.faces), lm, 5), "`template` should be a Template"),
        (
            lambda: fit(Mesh(V, t.faces), lm, t, {"method": "nicp"}),
            "`options` should be a FitOptions",
        ),
        (lambda: read_mesh(None), "`path` should be a file path"),
        (lambda: register(lm, None), "`template` should be a Template"),
        (lambda: write_mesh("/tmp/x.ply", None), "`mesh` should be a Mesh"),
        (lambda: Mesh(np.full((3, 3), 1e300), [[0, 1, 2]]), "beyond the +-1e+09"),
    ],
)
def test_the_message_names_the_argument(call, words):
    with pytest.raises(ValueError, match=words.replace("+", "\\+").replace("(", "\\(")):
        call()


def test_a_template_can_be_named():
    assert fit(Mesh(V, t.faces), lm, "ict_skin", FitOptions(until="register")).level == 0
