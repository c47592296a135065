"""Wrist paths in object frames, resampling, mean and std (the representative trajectory)."""

from __future__ import annotations

import numpy as np
import pytest
from testdata import load

from ingest.semantic.occurrences import extract_occurrences
from ingest.semantic.trajectories import (
    mean_and_std,
    object_frames,
    occurrence_trajectories,
    resample,
    to_object_frame,
)


def test_rectangle_frame_maps_a_known_point():
    # a 2 x 1 rectangle at height 0.5, turned 90 degrees about z: its first edge runs along world y
    corners = np.array([[[1.0, 0, 0.5], [1.0, 2, 0.5], [0.0, 2, 0.5], [0.0, 0, 0.5]]])
    origin, rot = object_frames(corners, "rectangle")
    assert np.allclose(origin, [[0.5, 1.0, 0.5]])
    p = np.array([[0.5, 1.8, 0.7]])  # 0.8 along the first edge, 0.2 above the top
    assert np.allclose(to_object_frame(p, origin, rot), [[0.8, 0.0, 0.2]])


def test_frames_are_rotations():
    rng = np.random.default_rng(3)
    seg = rng.normal(size=(200, 2, 3))
    seg[0] = [[0, 0, 0], [0, 0, 1]]  # vertical: falls back on world y
    for shape, pts in (("segment", seg), ("rectangle", rng.normal(size=(200, 4, 3)))):
        _, rot = object_frames(pts, shape)
        assert np.allclose(rot @ rot.transpose(0, 2, 1), np.eye(3), atol=1e-9)
        assert np.allclose(np.linalg.det(rot), 1.0)
    _, rot = object_frames(seg, "segment")
    assert np.allclose(rot[0, 0], [0, 0, 1]) and np.allclose(rot[0, 2], [0, 1, 0])
    upright = np.abs(rot[:, 0, 2]) <= 0.999
    assert upright.sum() > 150 and np.all(rot[upright, 2, 2] >= -1e-9)  # z is world-up orthogonalised
    with pytest.raises(ValueError):
        object_frames(seg, "sphere")


def test_resample_interpolates_lost_frames_and_normalises_time():
    t = np.linspace(2.0, 3.0, 11)
    xyz = np.column_stack([t, 2 * t, np.zeros_like(t)])
    xyz[4:7] = np.nan
    r = resample(t, xyz, 21)
    assert r.shape == (21, 3)
    assert np.allclose(r[:, 0], np.linspace(2.0, 3.0, 21)) and np.allclose(r[:, 1], 2 * r[:, 0])
    lost = xyz.copy()
    lost[1:] = np.nan
    assert resample(t, lost) is None


def test_mean_and_std():
    a, b = np.zeros((50, 3)), np.ones((50, 3))
    m, s = mean_and_std([a, b])
    assert np.allclose(m, 0.5) and np.allclose(s, 0.5)
    assert mean_and_std([]) is None


def test_occurrence_paths_on_example_tracks(example_pairs):
    tracks_path, truth_path = example_pairs[0]
    tracks, truth = load(tracks_path), load(truth_path)
    occs = extract_occurrences(truth)
    paths = occurrence_trajectories(tracks, occs)
    assert set(paths) == {o.id for o in occs}  # every occurrence acts on a tracked object
    a = tracks.arrays
    for o in occs:
        tr = paths[o.id]
        sel = (a.time >= o.start) & (a.time < o.end)
        assert tr.hand in o.hands and tr.object == o.object and len(tr.t) == sel.sum()
        # a rotation keeps distances: |path| is the wrist's distance from the object's centre
        centre = a.objects[o.object][sel].mean(axis=1)
        wrist = a.hands[tr.hand][sel, 0]
        ok = np.isfinite(wrist).all(axis=1)
        assert np.allclose(np.linalg.norm(tr.xyz[ok], axis=1), np.linalg.norm(wrist[ok] - centre[ok], axis=1))
    # the main operator's screwing hand stays at the leg: within half a leg length plus a hand of its centre
    screw = next(o for o in occs if o.motion == "screw")
    leg = a.objects[screw.object][0]
    reach = np.linalg.norm(leg[1] - leg[0]) / 2 + 0.2
    assert np.nanmax(np.linalg.norm(paths[screw.id].xyz, axis=1)) < reach
