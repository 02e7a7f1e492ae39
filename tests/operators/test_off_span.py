"""People outside the morphable model's span (data/people: O1, a smooth identity warp and a
smile of modulated gain and direction): the default fit holds the model to its typical people,
takes what they lack along the normals, keeps as much of its layout of the skin as held-out
picks favour, and does better than the model alone or no model;
the landmarks' residual correction on tiny exact fixtures; and a person of the span untouched."""

from dataclasses import replace

import numpy as np
import pytest

from mimic.operators import Landmarks, fit
from mimic.operators.evaluate import fidelity
from mimic.operators.fit import METHODS
from mimic.operators.morphable import TYPICAL_IDENTITY_RMS
from mimic.operators.sparse import residual_correction


def _scanned_median(result, truth):
    return fidelity(result, truth)["scanned"]["correspondence"]["median"]


def test_a_person_of_the_span_is_fitted_once_and_left_uncorrected(fitted):
    r = fitted("S1_neutral")
    mf = r.model_fit
    assert len(mf.span_rounds) == 1 and mf.span_rounds[0][0] == 1.0
    assert mf.in_span and mf.identity_rms <= TYPICAL_IDENTITY_RMS
    assert mf.detail is None and mf.detail_rms_mm == 0.0
    assert not r.correction.applied and not r.off_span
    # The ICP ran the in-span settings: its first stiffness is the plan's.
    assert r.dense.iterations[0]["stiffness"] == r.plan.icp.stiffness[0]


def test_off_the_span_the_model_is_held_back_and_its_share_chosen(fitted, scan_data):
    r = fitted("O1_neutral")
    mf = r.model_fit
    # The first fit stretched the identity beyond the model's people; the rounds brought it back.
    assert mf.span_rounds[0][1] > 1.25 and not mf.in_span
    assert mf.identity_rms <= TYPICAL_IDENTITY_RMS + 0.05
    assert [p for p, _ in mf.span_rounds] == sorted(p for p, _ in mf.span_rounds)
    # What the held-back identity left, the detail field took along the normals.
    assert mf.detail == r.plan.method.off_span_detail and 0.3 < mf.detail_rms_mm < 1.0
    assert r.plan.as_dict()["sparse"]["off_span_detail"] == mf.detail.as_dict()
    assert r.off_span
    # With the field, the model's shape meets the picks to about their noise (per coordinate),
    # so the landmarks' residual correction has little or nothing left to spread; it spreads
    # only what lies beyond the noise.
    c = r.correction
    assert c.residual_rms_mm < 1.2 * np.sqrt(3.0) * c.noise_mm
    assert c.applied == (c.residual_rms_mm**2 / 3.0 > c.noise_mm**2)
    assert c.residual_rms_after_mm <= c.residual_rms_mm
    assert r.dense.iterations[0]["stiffness"] == r.plan.icp_off_span.stiffness[0]
    report = r.plan.as_dict()
    off = report["dense"]["off_span"]
    assert off["landmark_weight"] == r.plan.icp_off_span.landmark_weight
    shares = r.plan.method.off_span_model_shares
    assert off["model_shares_of_rest_shape"] == list(shares) and len(shares) > 1
    assert off["share_folds"] == r.plan.method.off_span_share_folds
    # The share was chosen by the picks held out of the fit: O1 is of the model's family
    # (its people, warped), so the heads that keep more of the model's layout meet them better.
    choice = r.rest_share
    assert choice.shares == shares and len(choice.held_out_mm) == len(shares)
    assert choice.chosen == max(shares) == shares[int(np.argmin(choice.held_out_mm))]
    assert min(choice.held_out_mm) < 0.95 * max(choice.held_out_mm)
    assert r.timings_ms["rest_share"] > 0


def test_the_choice_of_rest_shape_shows_its_progress_and_can_be_stopped(scan_data, template):
    """The choice is most of an off-span fit's time: it reports after each of its ICPs, and a
    progress callback that raises (a user's stop) stops the fit there, the helper thread that
    refines the template joined."""
    import threading

    class Stopped(Exception):
        pass

    s = scan_data("O1_neutral")
    seen = []

    def progress(stage, fraction):
        seen.append((stage, fraction))
        if stage.startswith("choosing the rest shape") and fraction > 0.35:
            raise Stopped

    before = threading.active_count()
    with pytest.raises(Stopped):
        fit(s.mesh, s.landmarks, template, progress=progress)
    assert threading.active_count() == before
    choosing = [f for stage, f in seen if stage.startswith("choosing the rest shape")]
    # Two folds, two shares: a step after each of the four ICPs; the stop came after the third.
    assert choosing == pytest.approx([0.3, 0.325, 0.35, 0.375])
    assert not any(stage == "non-rigid ICP" for stage, _ in seen)


def test_outside_the_span_the_default_beats_no_model(fitted, scan_data):
    truth = scan_data("O1_neutral").truth
    default = _scanned_median(fitted("O1_neutral"), truth)
    nicp = _scanned_median(fitted("O1_neutral", "nicp"), truth)
    # The bounds sit a little above what the default measures here (docs/fidelity.md).
    assert default < 0.95
    assert default < nicp - 0.05


def test_on_the_real_scan_held_out_picks_are_met_as_closely_as_by_no_model(template):
    """Lee Perry-Smith (a real scan, outside any model): every third pick left out of the fit
    in turn, the fitted head's landmark vertices against the picks it did not see."""
    from conftest import ROOT

    from mimic.operators import read_landmarks, read_mesh
    from mimic.operators.evaluate import held_out_landmark_errors

    d = ROOT / "data" / "lee_perry_smith"
    scan = read_mesh(d / "LeePerrySmith.obj.xz")
    lm = read_landmarks(d / "LeePerrySmith_landmarks.json")
    median = {}
    for method in ("model", "nicp"):
        errors, off_span = held_out_landmark_errors(scan, lm, template, method)
        assert len(errors) == len(lm.names) and len(off_span) == 3
        median[method] = float(np.median(errors))
    assert median["model"] < 0.5
    assert median["model"] < median["nicp"] + 0.05
    # With every pick, the real scan is off the span, and its held-out picks chose the rest
    # shape with the least of the model's layout: the model's people are not this person.
    r = fit(scan, lm, template)
    shares = r.plan.method.off_span_model_shares
    assert r.off_span and r.rest_share.chosen == min(shares)
    assert r.rest_share.held_out_mm[0] < 0.9 * r.rest_share.held_out_mm[-1]
    with pytest.raises(ValueError, match="too few to hold out"):
        held_out_landmark_errors(scan, lm.subset(list(lm.names)[:5]), template, "model")


def test_a_method_s_rest_shares_are_checked():
    base = METHODS["model"]
    for changes, match in (
        ({"off_span_model_shares": ()}, "one or more shares"),
        ({"off_span_model_shares": (0.25, 1.5)}, "in \\[0, 1\\]"),
        ({"off_span_share_folds": 1}, "off_span_share_folds of at least 2"),
    ):
        with pytest.raises(ValueError, match=match):
            replace(base, **changes)
    # One share needs no folds: nothing is chosen.
    one = replace(base, off_span_model_shares=(0.5,), off_span_share_folds=0)
    assert one.off_span_model_shares == (0.5,) and one.off_span_share_folds == 0


@pytest.fixture(scope="module")
def head(template):
    names = template.landmark_sets["ibug68"]
    return template, names, template.landmark_positions(names)


def test_residuals_within_the_picking_noise_change_nothing(head):
    t, names, exact = head
    rng = np.random.default_rng(5)
    picks = Landmarks(names, exact + rng.normal(0, 0.5, exact.shape), "mm")
    c = residual_correction(t, t.vertices, picks, noise_mm=1.0, length_mm=40.0)
    assert not c.applied and c.signal_mm == 0.0
    assert np.array_equal(c.vertices, t.vertices)


def test_a_residual_well_above_the_noise_is_followed_and_fades_away_from_the_landmarks(head):
    t, names, exact = head
    rng = np.random.default_rng(6)
    shift = np.array([4.0, 0.0, 0.0])
    picks = Landmarks(names, exact + shift + rng.normal(0, 0.3, exact.shape), "mm")
    c = residual_correction(t, t.vertices, picks, noise_mm=1.0, length_mm=40.0)
    assert c.applied
    # The signal is the shift's share per coordinate beyond the noise: sqrt(16 / 3 - 1) plus
    # what the small noise adds.
    assert c.signal_mm == pytest.approx(np.sqrt(16 / 3 + 0.09 - 1), abs=0.05)
    moved = c.vertices - t.vertices
    at_landmarks = t.landmark_positions(names, c.vertices) - exact
    # Followed at the landmarks, to within the noise's share the regularisation keeps back...
    assert np.median(at_landmarks[:, 0]) > 3.0
    assert np.abs(at_landmarks[:, 1:]).max() < 1.0
    # ...and, beyond the residuals' mean (which moves the whole head), gone far from them.
    centre = exact.mean(axis=0)
    reach = np.linalg.norm(exact - centre, axis=1).max() + 80
    far = np.linalg.norm(t.vertices - centre, axis=1) > reach
    assert far.sum() > 100
    mean = (picks.positions - exact).mean(axis=0)
    assert np.abs(moved[far] - moved[far].mean(axis=0)).max() < 0.01
    assert np.abs(moved[far].mean(axis=0) - mean).max() < 0.3


def test_the_correction_refuses_a_nonpositive_noise(head):
    t, names, exact = head
    with pytest.raises(ValueError, match="noise_mm"):
        residual_correction(
            t, t.vertices, Landmarks(names, exact, "mm"), noise_mm=0.0, length_mm=40.0
        )


def test_the_expression_residual_says_noise_from_an_expression_the_model_cannot_make():
    from mimic.operators.fit import ExpressionResidual

    # Over many landmarks, an RMS at the noise's own level is noise and one well above it is
    # not; a handful of landmarks says nothing either way.
    assert not ExpressionResidual(50, 1.8, 1.0).beyond_noise
    assert ExpressionResidual(50, 2.5, 1.0).beyond_noise
    assert not ExpressionResidual(3, 9.0, 1.0).beyond_noise  # too few to say


def test_from_a_neutral_an_expression_beyond_the_model_lets_the_icp_follow_the_landmarks(
    fitted, scan_data, template
):
    from mimic.operators import FitOptions, fit

    neutral = fitted("S1_neutral").vertices_in("scan")
    # A shipped smile (the model can make it) keeps the model's stiff ICP from the neutral.
    plain = fitted("S1_big_smile", from_neutral=True)
    e = plain.expression_residual
    assert e.moving > 30 and not e.beyond_noise and not plain.off_span
    assert plain.dense.iterations[0]["stiffness"] == plain.plan.icp.stiffness[0]
    # The same smile, its moving landmarks carried further along their motion: a smile
    # wider than any the model has.
    s = scan_data("S1_big_smile")
    n = fitted("S1_neutral")
    lm = s.landmarks
    before = n.registration.to_scan(template.landmark_positions(lm.names, n.vertices))
    motion = lm.positions - before
    length = np.linalg.norm(motion, axis=1, keepdims=True)
    moved = np.where(
        length > 3.0, lm.positions + 5.0 * motion / np.maximum(length, 1e-9), lm.positions
    )
    wide = Landmarks(list(lm.names), moved, lm.units)
    r = fit(s.mesh, wide, template, FitOptions(neutral=neutral))
    assert r.expression_residual.beyond_noise and r.off_span
    assert r.plan.icp_off_span.landmark_weight > r.plan.icp.landmark_weight
    # Against the model's own ICP from the neutral (given as the user's override, kept in or
    # out of the span), the head follows the widened landmarks closer.
    stiff = fit(s.mesh, wide, template, FitOptions(neutral=neutral, icp=r.plan.icp))
    assert stiff.off_span and stiff.plan.icp_off_span.landmark_weight == r.plan.icp.landmark_weight
    far = length[:, 0] > 3.0

    def miss(result):
        at = result.registration.to_scan(template.landmark_positions(lm.names, result.vertices))
        return float(np.median(np.linalg.norm(at - moved, axis=1)[far]))

    assert miss(r) < 0.85 * miss(stiff)  # the widened picks lie off the scan: it follows part
