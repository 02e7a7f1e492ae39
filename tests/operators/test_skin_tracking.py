"""The skin followed by its colour: a known slide of a coloured sheet found to a fraction of a
sample, nothing followed where there is no pattern, and on the shipped person off the model's
span (data/people/O1), the motion of a big smile fitted from the neutral, with and without."""

import numpy as np
import pytest
from conftest import OFF_SPAN

from mimic.operators import FitOptions, fit
from mimic.operators.dense import ScanSurface
from mimic.operators.evaluate import scanned_mask
from mimic.operators.expression import motion_vectors
from mimic.operators.mesh_io import Mesh
from mimic.operators.skin_tracking import (
    ColouredSurface,
    SkinTracks,
    TrackingSettings,
    coherent,
    local_stretch,
    tangent_frames,
    track_skin,
)


def _sheet(n=81, spacing=0.5):
    """A flat square sheet (z = 0) of n x n vertices, `spacing` mm apart, centred on 0."""
    k = (np.arange(n) - n // 2) * spacing
    x, y = np.meshgrid(k, k, indexing="ij")
    v = np.stack([x.ravel(), y.ravel(), np.zeros(n * n)], axis=1)
    i = np.arange(n - 1)
    a = (i[:, None] * n + i[None, :]).ravel()
    faces = np.concatenate([np.stack([a, a + n, a + 1], 1), np.stack([a + 1, a + n, a + n + 1], 1)])
    return v, faces.astype(np.int32)


def _pattern(points, seed=1):
    """Skin-like colour: a tone with dark spots of 1-2 mm, a function of the position."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-20, 20, (120, 2))
    radii = rng.uniform(1.0, 2.0, 120)
    d2 = ((points[:, None, :2] - centres[None]) ** 2).sum(-1)
    shade = 1.0 - 0.4 * np.exp(-d2 / (2 * radii**2)).sum(1)
    return np.clip(np.outer(shade, [200.0, 150.0, 120.0]), 0, 255).astype(np.uint8)


@pytest.fixture(scope="module")
def sheets():
    v, f = _sheet()
    slide = np.array([2.3, -1.1, 0.0])
    neutral = ColouredSurface(ScanSurface(v, f), _pattern(v))
    # The expression: the same sheet, its skin slid by `slide` (its colour read where it came from).
    expression = ColouredSurface(ScanSurface(v, f), _pattern(v - slide))
    # A coarse "fitted head" on it: a sparser grid over the middle of the sheet.
    hv, hf = _sheet(9, 2.0)
    return neutral, expression, hv, hf, slide


def test_a_known_slide_is_found_to_a_fraction_of_a_sample(sheets):
    neutral, expression, hv, hf, slide = sheets
    tracks = track_skin(neutral, hv, expression, hv, hf, np.ones(len(hv), bool))
    assert len(tracks.vertices) > 0.5 * len(hv)
    err = np.linalg.norm(tracks.targets - (hv[tracks.vertices] + slide), axis=1)
    assert np.median(err) < 0.06 and err.max() < 0.3
    assert np.median(tracks.slide_mm) == pytest.approx(np.linalg.norm(slide), abs=0.1)
    # A parabola through the coarse peak alone places it several times worse: the peak is
    # found again at a quarter of the spacing.
    coarse = track_skin(
        neutral, hv, expression, hv, hf, np.ones(len(hv), bool), TrackingSettings(refine_steps=0)
    )
    coarse_err = np.linalg.norm(coarse.targets - (hv[coarse.vertices] + slide), axis=1)
    assert np.median(coarse_err) > 3 * np.median(err)


def test_the_local_stretch_of_a_linear_map_is_that_map_in_the_frames():
    v, f = _sheet(9, 2.0)
    turn = np.array([[0.96, -0.28, 0.0], [0.28, 0.96, 0.0], [0.0, 0.0, 1.0]])
    stretched = v @ np.diag([1.4, 0.8, 1.0]) @ turn.T
    _, nu, nv = tangent_frames(v, f)
    _, eu, ev = tangent_frames(stretched, f)
    m = local_stretch(v, nu, nv, stretched, eu, ev, f)
    # The map in world axes, from the frames: world = [eu ev] m [nu nv]^T on the plane.
    for i in (0, 40, 80):
        world = np.stack([eu[i], ev[i]], 1) @ m[i] @ np.stack([nu[i], nv[i]], 0)
        assert np.allclose(world[:2, :2], (turn @ np.diag([1.4, 0.8, 1.0]))[:2, :2], atol=1e-9)
    # A collapse is held to half, and a ring turned inside out is no stretch at all.
    flat = v * [1.0, 0.1, 1.0]
    _, fu, fv = tangent_frames(flat, f)
    sv = np.linalg.svd(local_stretch(v, nu, nv, flat, fu, fv, f), compute_uv=False)
    assert sv.min() == pytest.approx(0.5)
    mirrored = v * [-1.0, 1.0, 1.0]
    _, mu, mv = tangent_frames(mirrored, f[:, ::-1])
    assert np.allclose(local_stretch(v, nu, nv, mirrored, mu, mv, f), np.eye(2))


def test_stretched_skin_is_followed_where_its_fit_has_stretched_too():
    v, f = _sheet()
    grow = np.array([1.3, 1.0, 1.0])
    neutral = ColouredSurface(ScanSurface(v, f), _pattern(v))
    # The skin stretched by 30% along x and slid; the fitted head stretched as the skin but
    # left short of the slide.
    slide = np.array([1.7, 0.9, 0.0])
    expression = ColouredSurface(ScanSurface(v, f), _pattern((v - slide) / grow))
    hv, hf = _sheet(7, 2.0)
    truth = hv * grow + slide
    fitted = hv * grow
    every = np.ones(len(hv), bool)
    kept = track_skin(neutral, hv, expression, fitted, hf, every)
    settings = TrackingSettings(follow_stretch=False)
    rigid = track_skin(neutral, hv, expression, fitted, hf, every, settings)
    err = np.linalg.norm(kept.targets - truth[kept.vertices], axis=1)
    rigid_err = np.linalg.norm(rigid.targets - truth[rigid.vertices], axis=1)
    assert len(kept.vertices) > 0.8 * len(hv) and np.median(err) < 0.08
    # An unstretched patch matches the stretched skin only roughly.
    assert np.median(rigid_err) > 4 * np.median(err)


def test_a_track_that_slides_alone_is_dropped_and_its_neighbours_kept():
    v, f = _sheet(9, 2.0)
    slide = np.tile([1.0, 0.5, 0.0], (len(v), 1))
    # Motion that varies smoothly stays coherent; one match far off its neighbours does not.
    slide[:, 0] += 0.05 * v[:, 0]
    slide[40] += [4.0, 0.0, 0.0]
    ids = np.arange(len(v))
    tracks = SkinTracks(ids, v + slide, np.ones(len(v)), np.linalg.norm(slide, axis=1), len(v))
    keep = coherent(tracks, v, f, 2.0, 3)
    assert not keep[40] and keep[np.arange(len(v)) != 40].all()
    # A track with no other near it is its own mean, and is kept.
    lone = SkinTracks(ids[:1], v[:1] + slide[:1], np.ones(1), np.ones(1), len(v))
    assert coherent(lone, v, f, 2.0, 3).all()


def test_where_the_skin_has_no_pattern_nothing_is_followed(sheets):
    _, expression, hv, hf, _ = sheets
    v, f = _sheet()
    plain = ColouredSurface(ScanSurface(v, f), np.full((len(v), 3), 180, np.uint8))
    tracks = track_skin(plain, hv, expression, hv, hf, np.ones(len(hv), bool))
    assert len(tracks.vertices) == 0 and tracks.candidates == len(hv)


def test_bad_tracking_settings_are_refused(sheets):
    neutral, expression, hv, hf, _ = sheets
    with pytest.raises(ValueError, match="odd number"):
        track_skin(
            neutral, hv, expression, hv, hf, np.ones(len(hv), bool), TrackingSettings(patch=6)
        )
    bad_ones = ({"rounds": 0}, {"coherence_rings": 0}, {"coherence_mm": float("nan")})
    for bad in bad_ones + ({"refine_steps": -1},):
        name = next(iter(bad))
        with pytest.raises(ValueError, match=name):
            track_skin(
                neutral, hv, expression, hv, hf, np.ones(len(hv), bool), TrackingSettings(**bad)
            )
    with pytest.raises(ValueError, match="colours should be one RGB per scan vertex"):
        ColouredSurface(neutral.surface, np.zeros((3, 3)))


def _moving_error(template, neutral, expression, neutral_data, expression_data):
    turn = neutral_data.scan_from_model[:3, :3]
    true = expression_data.expression_offsets @ turn.T
    seen = scanned_mask(neutral_data.mesh, neutral_data.truth) & scanned_mask(
        expression_data.mesh, expression_data.truth
    )
    m = template.regions["face"] & seen
    moving = np.linalg.norm(true, axis=1)[m] > 3.0
    mv = motion_vectors(neutral, expression, template).vectors
    err = np.linalg.norm(mv - true, axis=1)[m]
    return float(np.median(err)), float(np.median(err[moving]))


def test_colour_follows_the_sliding_skin_of_a_smile_off_the_span(fitted, scan_data, template):
    assert (OFF_SPAN / "O1_big_smile.ply.xz").exists()
    n, e = scan_data("O1_neutral"), scan_data("O1_big_smile")
    assert n.mesh.colours is not None and e.mesh.colours is not None
    neutral = fitted("O1_neutral").vertices_in("scan")
    plain = fit(e.mesh, e.landmarks, template, FitOptions(neutral=neutral))
    tracked = fit(e.mesh, e.landmarks, template, FitOptions(neutral=neutral, neutral_scan=n.mesh))
    assert "track" in tracked.stages and "track" not in plain.stages
    assert len(tracked.tracks.vertices) > 2000
    all_plain, moving_plain = _moving_error(template, neutral, plain.vertices_in("scan"), n, e)
    all_tracked, moving_tracked = _moving_error(
        template, neutral, tracked.vertices_in("scan"), n, e
    )
    # Where the face moves, colour takes more than half of the error off (docs/fidelity.md);
    # the still parts stay as they were.
    assert moving_tracked < 0.7 and moving_tracked < 0.5 * moving_plain
    assert all_tracked < all_plain + 0.05


def test_where_no_skin_is_followed_the_smile_stays_as_the_model_made_it(
    fitted, scan_data, template
):
    n, e = scan_data("O1_neutral"), scan_data("O1_big_smile")
    neutral = fitted("O1_neutral").vertices_in("scan")
    plain = fitted("O1_big_smile", from_neutral=True).vertices_in("scan")
    # A neutral scan of one flat tone: nothing to follow, so the ICP after the tracking has only
    # what the ICP before it had.
    tone = np.full_like(n.mesh.colours, 160)
    blank = Mesh(n.mesh.vertices, n.mesh.faces, meta=n.mesh.meta, colours=tone)
    r = fit(e.mesh, e.landmarks, template, FitOptions(neutral=neutral, neutral_scan=blank))
    assert "track" in r.stages and len(r.tracks.vertices) == 0
    apart = np.linalg.norm(
        motion_vectors(neutral, r.vertices_in("scan"), template).vectors
        - motion_vectors(neutral, plain, template).vectors,
        axis=1,
    )[template.regions["face"]]
    # The tracked ICP holds to the model's smile on the neutral, as the ICP before it did: it
    # does not pull the smile back toward the neutral where nothing says where the skin went.
    assert np.median(apart) < 0.12 and np.percentile(apart, 95) < 0.6


def test_a_neutral_scan_without_its_neutral_is_refused(scan_data, template):
    n, e = scan_data("O1_neutral"), scan_data("O1_big_smile")
    with pytest.raises(ValueError, match="neutral scan is given without the neutral"):
        fit(e.mesh, e.landmarks, template, FitOptions(neutral_scan=n.mesh))
    # Following the skin no times at all is refused before anything is fitted.
    with pytest.raises(ValueError, match="tracking rounds"):
        fit(e.mesh, e.landmarks, template, FitOptions(tracking=TrackingSettings(rounds=0)))
